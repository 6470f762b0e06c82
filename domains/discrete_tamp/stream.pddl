; The streams of the discrete-tamp domain (their Python side: world.py).
(define (stream discrete-tamp)
  ; a kinematic pair names a configuration and a pose: no sampler needed
  (:rule
    :inputs (?q ?p)
    :domain (Kin ?q ?p)
    :certified (and (Conf ?q) (Pose ?p)))

  ; the cost of travelling between two configurations
  (:function (Distance ?q1 ?q2)
    (and (Conf ?q1) (Conf ?q2)))

  ; a free cell
  (:stream sample-pose
    :outputs (?p)
    :certified (Pose ?p))

  ; the configuration above pose ?p
  (:stream inverse-kinematics
    :inputs (?p)
    :domain (Pose ?p)
    :outputs (?q)
    :certified (Kin ?q ?p))

  ; poses ?p1 and ?p2 do not collide
  (:stream test-cfree
    :inputs (?p1 ?p2)
    :domain (and (Pose ?p1) (Pose ?p2))
    :certified (CFree ?p1 ?p2))
)
