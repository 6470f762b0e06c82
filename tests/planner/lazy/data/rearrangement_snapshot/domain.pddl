; The 7-DoF rearrangement domain (paper, Section "Experimental Results", "Problem Types").
; pick / place / stack / unstack; every continuous parameter (pose, grasp, confs, trajectory) is left
; to the streams of stream.pddl.  The arm's current configuration is a fluent (atconf ?q0), and each
; action's trajectory ?t goes from it to the action's pre-grasp conf, approaches the grasp conf and
; retreats, so LAZY can instantiate it lazily.  Per-object tests in universal preconditions check
; every trajectory and every placement against every other object at its pose at that step.
(define (domain rearrangement)
  (:requirements :strips :equality :negative-preconditions :universal-preconditions
                 :disjunctive-preconditions)
  (:predicates
    ; static / stream-certified
    (block ?b) (table ?t)
    (pose ?b ?p) (grasp ?b ?g) (conf ?q) (traj ?t)
    (kin ?b ?p ?g ?pre ?q)
    (supported ?b ?p ?t)
    (stackable ?b ?p ?l ?lp)
    (pickmotion ?q0 ?b ?p ?g ?pre ?q ?t)
    (placemotion ?q0 ?b ?p ?g ?pre ?q ?t)
    (cfreetraj ?t ?o ?po)
    (cfreepose ?b ?p ?o ?po)
    ; fluent
    (atpose ?b ?p) (atconf ?q) (holding ?b ?g) (handempty) (on ?b ?s) (clear ?b))

  (:action pick
    :parameters (?b ?p ?s ?g ?q0 ?pre ?q ?t)
    :precondition (and (block ?b) (table ?s) (atpose ?b ?p) (on ?b ?s) (clear ?b)
                       (handempty) (atconf ?q0)
                       (kin ?b ?p ?g ?pre ?q) (pickmotion ?q0 ?b ?p ?g ?pre ?q ?t)
                       (forall (?o ?po) (imply (and (atpose ?o ?po) (not (= ?o ?b)))
                                               (cfreetraj ?t ?o ?po))))
    :effect (and (holding ?b ?g) (atconf ?pre) (not (atconf ?q0))
                 (not (atpose ?b ?p)) (not (on ?b ?s)) (not (handempty))))

  (:action unstack
    :parameters (?b ?p ?s ?g ?q0 ?pre ?q ?t)
    :precondition (and (block ?b) (block ?s) (atpose ?b ?p) (on ?b ?s) (clear ?b)
                       (handempty) (atconf ?q0)
                       (kin ?b ?p ?g ?pre ?q) (pickmotion ?q0 ?b ?p ?g ?pre ?q ?t)
                       (forall (?o ?po) (imply (and (atpose ?o ?po) (not (= ?o ?b)))
                                               (cfreetraj ?t ?o ?po))))
    :effect (and (holding ?b ?g) (atconf ?pre) (not (atconf ?q0)) (clear ?s)
                 (not (atpose ?b ?p)) (not (on ?b ?s)) (not (handempty))))

  (:action place
    :parameters (?b ?p ?s ?g ?q0 ?pre ?q ?t)
    :precondition (and (table ?s) (holding ?b ?g) (atconf ?q0)
                       (supported ?b ?p ?s)
                       (kin ?b ?p ?g ?pre ?q) (placemotion ?q0 ?b ?p ?g ?pre ?q ?t)
                       (forall (?o ?po) (imply (atpose ?o ?po) (cfreepose ?b ?p ?o ?po)))
                       (forall (?o ?po) (imply (atpose ?o ?po) (cfreetraj ?t ?o ?po))))
    :effect (and (atpose ?b ?p) (on ?b ?s) (handempty) (atconf ?pre)
                 (not (atconf ?q0)) (not (holding ?b ?g))))

  (:action stack
    :parameters (?b ?p ?s ?ps ?g ?q0 ?pre ?q ?t)
    :precondition (and (block ?s) (not (= ?b ?s)) (holding ?b ?g) (atconf ?q0)
                       (atpose ?s ?ps) (clear ?s)
                       (stackable ?b ?p ?s ?ps)
                       (kin ?b ?p ?g ?pre ?q) (placemotion ?q0 ?b ?p ?g ?pre ?q ?t)
                       (forall (?o ?po) (imply (and (atpose ?o ?po) (not (= ?o ?s)))
                                               (cfreepose ?b ?p ?o ?po)))
                       (forall (?o ?po) (imply (atpose ?o ?po) (cfreetraj ?t ?o ?po))))
    :effect (and (atpose ?b ?p) (on ?b ?s) (handempty) (atconf ?pre)
                 (not (atconf ?q0)) (not (holding ?b ?g)) (not (clear ?s))))
)
