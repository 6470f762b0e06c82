; 2-D pick-and-place (side view): a parallel gripper moves blocks between regions on a line.
; Continuous values (block poses, grasp depths, gripper configurations, trajectories) come
; from the streams in stream.pddl.  Each pick / place includes the transit motion ?t from the
; current configuration ?q1 to the grasp configuration ?q2, and tests, per other block, that
; the gripper at ?q2 (and, for place, the placed block) does not collide with it.
(define (domain pickplace2d)
  (:requirements :strips :equality :disjunctive-preconditions :universal-preconditions)
  (:predicates
    (Block ?b) (Region ?r)
    (Pose ?b ?p) (Grasp ?b ?g) (Conf ?q) (Traj ?t)
    (Contained ?b ?p ?r) (Kin ?b ?p ?g ?q) (Motion ?q1 ?t ?q2)
    (ConfFree ?q ?o ?p) (PoseFree ?b ?p ?o ?p2)
    (AtPose ?b ?p) (On ?b ?r) (Holding ?b ?g) (AtConf ?q) (HandEmpty))

  (:action pick
    :parameters (?b ?p ?r ?g ?q1 ?t ?q2)
    :precondition (and (Block ?b) (AtPose ?b ?p) (On ?b ?r) (HandEmpty) (AtConf ?q1)
                       (Grasp ?b ?g) (Kin ?b ?p ?g ?q2) (Motion ?q1 ?t ?q2)
                       (forall (?o ?p2) (imply (and (AtPose ?o ?p2) (not (= ?o ?b)))
                                               (ConfFree ?q2 ?o ?p2))))
    :effect (and (Holding ?b ?g) (AtConf ?q2)
                 (not (AtPose ?b ?p)) (not (On ?b ?r)) (not (HandEmpty)) (not (AtConf ?q1))))

  (:action place
    :parameters (?b ?p ?r ?g ?q1 ?t ?q2)
    :precondition (and (Region ?r) (Holding ?b ?g) (AtConf ?q1)
                       (Contained ?b ?p ?r) (Kin ?b ?p ?g ?q2) (Motion ?q1 ?t ?q2)
                       (forall (?o ?p2) (imply (and (AtPose ?o ?p2) (not (= ?o ?b)))
                                               (PoseFree ?b ?p ?o ?p2)))
                       (forall (?o ?p2) (imply (and (AtPose ?o ?p2) (not (= ?o ?b)))
                                               (ConfFree ?q2 ?o ?p2))))
    :effect (and (AtPose ?b ?p) (On ?b ?r) (HandEmpty) (AtConf ?q2)
                 (not (Holding ?b ?g)) (not (AtConf ?q1)))))
