; A small PDDLStream pick-and-place domain for the LAZY skeleton-search tests.
; Streams certify grasps, placements, kinematics and per-object collision tests.
(define (domain pickplace)
  (:requirements :strips :equality :negative-preconditions :derived-predicates
                 :universal-preconditions :existential-preconditions)
  (:predicates
    (Block ?b) (Region ?r) (Weldable ?b)
    (Pose ?b ?p) (Grasp ?b ?g) (Conf ?q) (Kin ?b ?p ?g ?q) (Supported ?b ?p ?r)
    (CFree ?q ?b ?p) (WeldSpot ?b ?w)
    (AtPose ?b ?p) (Holding ?b ?g) (HandEmpty) (Locked ?b) (Welded ?b)
    (On ?b ?r) (Busy ?r) (Swept ?r))
  (:derived (On ?b ?r) (exists (?p) (and (Supported ?b ?p ?r) (AtPose ?b ?p))))
  (:derived (Busy ?r) (exists (?b) (On ?b ?r)))
  (:action pick
    :parameters (?b ?p ?g ?q)
    :precondition (and (Block ?b) (AtPose ?b ?p) (HandEmpty) (not (Locked ?b))
                       (Kin ?b ?p ?g ?q)
                       (forall (?b2 ?p2) (imply (and (AtPose ?b2 ?p2) (not (= ?b2 ?b)))
                                                (CFree ?q ?b2 ?p2))))
    :effect (and (Holding ?b ?g) (not (AtPose ?b ?p)) (not (HandEmpty))))
  (:action place
    :parameters (?b ?p ?g ?q ?r)
    :precondition (and (Holding ?b ?g) (Region ?r) (Kin ?b ?p ?g ?q) (Supported ?b ?p ?r)
                       (forall (?b2 ?p2) (imply (and (AtPose ?b2 ?p2) (not (= ?b2 ?b)))
                                                (CFree ?q ?b2 ?p2))))
    :effect (and (AtPose ?b ?p) (HandEmpty) (not (Holding ?b ?g))))
  (:action unlock
    :parameters (?b)
    :precondition (and (Locked ?b) (HandEmpty))
    :effect (not (Locked ?b)))
  (:action weld
    :parameters (?b ?w ?r)
    :precondition (and (On ?b ?r) (WeldSpot ?b ?w) (not (Welded ?b)))
    :effect (Welded ?b))
  (:action sweep
    :parameters (?r)
    :precondition (and (Region ?r) (not (Busy ?r)) (HandEmpty))
    :effect (Swept ?r))
)
