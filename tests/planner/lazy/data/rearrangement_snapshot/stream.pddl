; Streams of the rearrangement domain (top grasps, IK, table / block placements), plus motion
; streams producing joint trajectories and per-object collision tests.  Samplers: streams.py.
(define (stream rearrangement)
  ; top-down grasps, four yaws (k * 90 degrees)
  (:stream sample-grasp
    :inputs (?b)
    :domain (block ?b)
    :outputs (?g)
    :certified (grasp ?b ?g))
  ; IK to the grasp with the nominal rest posture; pre-grasp backs off 0.07 m (shrinking by 0.01)
  (:stream inverse-kinematics
    :inputs (?b ?p ?g)
    :domain (and (pose ?b ?p) (grasp ?b ?g))
    :outputs (?pre ?q)
    :certified (and (conf ?pre) (conf ?q) (kin ?b ?p ?g ?pre ?q)))
  ; uniform x, y on the table top (inset, within reach), z just above the surface, random yaw
  (:stream sample-table-place
    :inputs (?b ?t)
    :domain (and (block ?b) (table ?t))
    :outputs (?p)
    :certified (and (pose ?b ?p) (supported ?b ?p ?t)))
  ; centred on the lower block, random yaw
  (:stream sample-block-place
    :inputs (?b ?l ?lp)
    :domain (and (block ?b) (block ?l) (pose ?l ?lp))
    :outputs (?p)
    :certified (and (pose ?b ?p) (stackable ?b ?p ?l ?lp)))
  ; transit (empty hand) q0 -> pre-grasp, approach, retreat holding ?b
  (:stream plan-pick-motion
    :inputs (?q0 ?b ?p ?g ?pre ?q)
    :domain (and (conf ?q0) (kin ?b ?p ?g ?pre ?q))
    :outputs (?t)
    :certified (and (traj ?t) (pickmotion ?q0 ?b ?p ?g ?pre ?q ?t)))
  ; transfer (holding ?b) q0 -> pre-grasp, approach holding, retreat with an empty hand
  (:stream plan-place-motion
    :inputs (?q0 ?b ?p ?g ?pre ?q)
    :domain (and (conf ?q0) (kin ?b ?p ?g ?pre ?q))
    :outputs (?t)
    :certified (and (traj ?t) (placemotion ?q0 ?b ?p ?g ?pre ?q ?t)))
  ; the trajectory (arm and held block) keeps clear of object ?o at pose ?po
  (:stream test-cfree-traj
    :inputs (?t ?o ?po)
    :domain (and (traj ?t) (pose ?o ?po))
    :certified (cfreetraj ?t ?o ?po))
  ; block ?b at ?p does not overlap object ?o at ?po
  (:stream test-cfree-pose
    :inputs (?b ?p ?o ?po)
    :domain (and (pose ?b ?p) (pose ?o ?po))
    :certified (cfreepose ?b ?p ?o ?po))
)
