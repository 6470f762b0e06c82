(define (stream pickplace)
  (:stream sample-grasp
    :inputs (?b) :domain (Block ?b)
    :outputs (?g) :certified (Grasp ?b ?g))
  (:stream sample-pose
    :inputs (?b ?r) :domain (and (Block ?b) (Region ?r))
    :outputs (?p) :certified (and (Pose ?b ?p) (Supported ?b ?p ?r)))
  (:stream ik
    :inputs (?b ?p ?g) :domain (and (Pose ?b ?p) (Grasp ?b ?g))
    :outputs (?q) :certified (and (Conf ?q) (Kin ?b ?p ?g ?q)))
  (:stream test-cfree
    :inputs (?q ?b ?p) :domain (and (Conf ?q) (Pose ?b ?p))
    :certified (CFree ?q ?b ?p))
  (:stream weld-spot
    :inputs (?b) :domain (Weldable ?b)
    :outputs (?w) :certified (WeldSpot ?b ?w))
)
