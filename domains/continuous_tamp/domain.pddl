; Blocks on a line, robots that carry them one at a time, and a stove that cooks a block
; standing on it.  Poses, grasps, configurations and trajectories are continuous values that
; the streams of stream.pddl certify; a robot alternates between moving and manipulating.
(define (domain continuous-tamp)
  (:requirements :strips :equality)
  (:predicates
    ; types and the facts the streams certify
    (Robot ?r) (Block ?b) (Region ?s) (Stove ?s)
    (Placeable ?b ?s)
    (Pose ?b ?p) (Grasp ?b ?g) (Conf ?q) (Traj ?t)
    (Contain ?b ?p ?s)
    (Kin ?b ?q ?p ?g)
    (Motion ?q1 ?t ?q2)
    (CFree ?b1 ?p1 ?b2 ?p2)
    ; the state
    (AtConf ?r ?q) (AtPose ?b ?p) (AtGrasp ?r ?b ?g)
    (HandEmpty ?r) (CanMove ?r) (CanManipulate ?r)
    (Cooked ?b)
    ; defined by the axioms below
    (In ?b ?s) (Holding ?r ?b))
  (:functions (Cost) (Dist ?q1 ?q2))

  ; travel from ?q1 to ?q2 along ?t; the next action must be a pick or a place
  (:action move
    :parameters (?r ?q1 ?t ?q2)
    :precondition (and (Robot ?r) (CanMove ?r) (AtConf ?r ?q1) (Motion ?q1 ?t ?q2))
    :effect (and (not (AtConf ?r ?q1)) (AtConf ?r ?q2)
                 (not (CanMove ?r)) (CanManipulate ?r)
                 (increase (total-cost) (Dist ?q1 ?q2))))

  ; take ?b from its pose ?p with grasp ?g, the robot standing at the kinematic solution ?q
  (:action pick
    :parameters (?r ?b ?p ?g ?q)
    :precondition (and (Robot ?r) (HandEmpty ?r) (AtConf ?r ?q) (AtPose ?b ?p)
                       (Kin ?b ?q ?p ?g))
    :effect (and (not (HandEmpty ?r)) (not (AtPose ?b ?p)) (AtGrasp ?r ?b ?g)
                 (not (CanManipulate ?r)) (CanMove ?r)
                 (increase (total-cost) (Cost))))

  ; put the held ?b down at ?p, which must be clear of every block standing anywhere
  (:action place
    :parameters (?r ?b ?p ?g ?q)
    :precondition (and (Robot ?r) (AtGrasp ?r ?b ?g) (AtConf ?r ?q) (Kin ?b ?q ?p ?g)
                       (forall (?b2 ?p2)
                         (imply (and (Pose ?b2 ?p2) (AtPose ?b2 ?p2))
                                (CFree ?b ?p ?b2 ?p2))))
    :effect (and (not (AtGrasp ?r ?b ?g)) (AtPose ?b ?p) (HandEmpty ?r)
                 (not (CanManipulate ?r)) (CanMove ?r)
                 (increase (total-cost) (Cost))))

  ; a block standing in a stove region becomes cooked
  (:action cook
    :parameters (?b ?s)
    :precondition (and (Stove ?s) (Placeable ?b ?s) (In ?b ?s))
    :effect (and (Cooked ?b) (increase (total-cost) (Cost))))

  ; ?b stands at a pose contained in region ?s
  (:derived (In ?b ?s)
    (exists (?p) (and (AtPose ?b ?p) (Contain ?b ?p ?s))))

  ; ?r holds ?b with some grasp
  (:derived (Holding ?r ?b)
    (exists (?g) (and (Robot ?r) (Grasp ?b ?g) (AtGrasp ?r ?b ?g))))
)
