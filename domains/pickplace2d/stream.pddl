; Streams of the 2-D pick-and-place domain (PDDLStream syntax); samplers in samplers.py.
(define (stream pickplace2d)
  ; a grasp depth of the fingers below the block's top face
  (:stream sample-grasp
    :inputs (?b)
    :domain (Block ?b)
    :outputs (?g)
    :certified (Grasp ?b ?g))
  ; a placement pose (x of the block's centre) inside a region
  (:stream sample-place
    :inputs (?b ?r)
    :domain (and (Block ?b) (Region ?r))
    :outputs (?p)
    :certified (and (Pose ?b ?p) (Contained ?b ?p ?r)))
  ; kinematics: the gripper configuration holding ?b at pose ?p with grasp ?g
  (:stream inverse-kinematics
    :inputs (?b ?p ?g)
    :domain (and (Pose ?b ?p) (Grasp ?b ?g))
    :outputs (?q)
    :certified (and (Conf ?q) (Kin ?b ?p ?g ?q)))
  ; a transit trajectory: lift to the travel height, cross, descend
  (:stream plan-motion
    :inputs (?q1 ?q2)
    :domain (and (Conf ?q1) (Conf ?q2))
    :outputs (?t)
    :certified (and (Traj ?t) (Motion ?q1 ?t ?q2)))
  ; the gripper at ?q does not collide with block ?o at pose ?p
  (:stream test-cfree-conf
    :inputs (?q ?o ?p)
    :domain (and (Conf ?q) (Pose ?o ?p))
    :certified (ConfFree ?q ?o ?p))
  ; block ?b at ?p does not overlap block ?o at ?p2
  (:stream test-cfree-pose
    :inputs (?b ?p ?o ?p2)
    :domain (and (Pose ?b ?p) (Pose ?o ?p2))
    :certified (PoseFree ?b ?p ?o ?p2)))
