; Bottleneck: store blocks in bins.  Bin "near" is open but almost completely filled by fixed
; clutter (placement samples nearly always collide with it); bin "far" is free but closed
; by a lid that must be opened first.  The shortest skeleton (pick, place into the near bin)
; almost never refines; the one that opens the far bin does.  Feedback (Φ) is what makes
; the search give up on the near bin.
(define (domain bottleneck)
  (:requirements :strips :equality :negative-preconditions :disjunctive-preconditions
                 :universal-preconditions)
  (:predicates
    (Block ?b) (Bin ?r) (Lid ?r)
    (Pose ?b ?p) (Grasp ?b ?g) (Conf ?q)
    (Contained ?b ?p ?r) (Kin ?b ?p ?g ?q) (PoseFree ?b ?p ?o ?p2)
    (AtPose ?b ?p) (Holding ?b ?g) (HandEmpty) (Open ?r) (Stored ?b))

  (:action open-lid
    :parameters (?r)
    :precondition (and (Lid ?r) (HandEmpty) (not (Open ?r)))
    :effect (Open ?r))

  (:action pick
    :parameters (?b ?p ?g ?q)
    :precondition (and (Block ?b) (AtPose ?b ?p) (HandEmpty) (not (Stored ?b))
                       (Grasp ?b ?g) (Kin ?b ?p ?g ?q))
    :effect (and (Holding ?b ?g) (not (AtPose ?b ?p)) (not (HandEmpty))))

  (:action place
    :parameters (?b ?r ?p ?g ?q)
    :precondition (and (Bin ?r) (Open ?r) (Holding ?b ?g)
                       (Contained ?b ?p ?r) (Kin ?b ?p ?g ?q)
                       (forall (?o ?p2) (imply (and (AtPose ?o ?p2) (not (= ?o ?b)))
                                               (PoseFree ?b ?p ?o ?p2))))
    :effect (and (AtPose ?b ?p) (Stored ?b) (HandEmpty) (not (Holding ?b ?g)))))
