; Streams of the bottleneck domain (PDDLStream syntax); samplers in samplers.py.
(define (stream bottleneck)
  (:stream sample-grasp
    :inputs (?b)
    :domain (Block ?b)
    :outputs (?g)
    :certified (Grasp ?b ?g))
  ; a placement pose inside bin ?r clear of the bin's fixed clutter
  (:stream sample-place
    :inputs (?b ?r)
    :domain (and (Block ?b) (Bin ?r))
    :outputs (?p)
    :certified (and (Pose ?b ?p) (Contained ?b ?p ?r)))
  (:stream inverse-kinematics
    :inputs (?b ?p ?g)
    :domain (and (Pose ?b ?p) (Grasp ?b ?g))
    :outputs (?q)
    :certified (and (Conf ?q) (Kin ?b ?p ?g ?q)))
  (:stream test-cfree-pose
    :inputs (?b ?p ?o ?p2)
    :domain (and (Pose ?b ?p) (Pose ?o ?p2))
    :certified (PoseFree ?b ?p ?o ?p2)))
