; The samplers and tests of the continuous-tamp domain (their Python side: world.py).
(define (stream continuous-tamp)
  ; a pose of ?b inside region ?r
  (:stream s-region
    :inputs (?b ?r)
    :domain (Placeable ?b ?r)
    :outputs (?p)
    :certified (and (Pose ?b ?p) (Contain ?b ?p ?r)))

  ; a grasp of ?b
  (:stream s-grasp
    :inputs (?b)
    :domain (Block ?b)
    :outputs (?g)
    :certified (Grasp ?b ?g))

  ; the configuration that holds ?b at ?p with grasp ?g
  (:stream s-ik
    :inputs (?b ?p ?g)
    :domain (and (Pose ?b ?p) (Grasp ?b ?g))
    :outputs (?q)
    :certified (and (Conf ?q) (Kin ?b ?q ?p ?g)))

  ; a trajectory from ?q1 to ?q2
  (:stream s-motion
    :inputs (?q1 ?q2)
    :domain (and (Conf ?q1) (Conf ?q2))
    :outputs (?t)
    :certified (and (Traj ?t) (Motion ?q1 ?t ?q2)))

  ; ?b1 at ?p1 and ?b2 at ?p2 do not overlap
  (:stream t-cfree
    :inputs (?b1 ?p1 ?b2 ?p2)
    :domain (and (Pose ?b1 ?p1) (Pose ?b2 ?p2))
    :certified (CFree ?b1 ?p1 ?b2 ?p2))

  ; ?b at ?p lies within region ?r
  (:stream t-region
    :inputs (?b ?p ?r)
    :domain (and (Pose ?b ?p) (Placeable ?b ?r))
    :certified (Contain ?b ?p ?r))

  ; the cost of a motion between two configurations
  (:function (Dist ?q1 ?q2)
    (and (Conf ?q1) (Conf ?q2)))
)
