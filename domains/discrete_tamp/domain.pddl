; Blocks on the cells of a grid row, one robot hand above them.  A pose is a cell, a
; configuration the point above it; a block may be put down only where it collides with no
; block standing elsewhere (the Unsafe axiom over the stream-certified CFree).
(define (domain discrete-tamp)
  (:requirements :strips :equality)
  (:constants q100)
  (:predicates
    ; types and the facts the streams certify
    (Block ?b) (Pose ?p) (Conf ?q)
    (Kin ?q ?p) (CFree ?p1 ?p2)
    ; the state
    (AtConf ?q) (AtPose ?b ?p) (Holding ?b) (HandEmpty) (CanMove)
    ; defined by the axiom below
    (Unsafe ?p))
  (:functions (Distance ?q1 ?q2))

  ; travel between two configurations; the next action must be a pick or a place
  (:action move
    :parameters (?q1 ?q2)
    :precondition (and (CanMove) (AtConf ?q1) (Conf ?q1) (Conf ?q2))
    :effect (and (not (AtConf ?q1)) (AtConf ?q2) (not (CanMove))
                 (increase (total-cost) (Distance ?q1 ?q2))))

  ; take ?b from ?p, the hand at the configuration ?q above it
  (:action pick
    :parameters (?b ?p ?q)
    :precondition (and (Block ?b) (HandEmpty) (AtConf ?q) (AtPose ?b ?p) (Kin ?q ?p))
    :effect (and (not (HandEmpty)) (not (AtPose ?b ?p)) (Holding ?b) (CanMove)
                 (increase (total-cost) 1)))

  ; put the held ?b down at ?p, from ?q above it, where no other block is in the way
  (:action place
    :parameters (?b ?p ?q)
    :precondition (and (Block ?b) (Holding ?b) (AtConf ?q) (Kin ?q ?p) (not (Unsafe ?p)))
    :effect (and (not (Holding ?b)) (AtPose ?b ?p) (HandEmpty) (CanMove)
                 (increase (total-cost) 1)))

  ; some block ?b2 stands at a pose ?p2 that ?p collides with
  (:derived (Unsafe ?p)
    (exists (?b2 ?p2)
      (and (Pose ?p) (Block ?b2) (Pose ?p2) (AtPose ?b2 ?p2) (not (CFree ?p ?p2)))))
)
