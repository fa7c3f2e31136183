schema_version: 1
name: drink
description: >-
  Bring a grasped mug to the user's mouth upright, then let the user tilt it towards the mouth
  with the pour mapping while its tip stays within 3 cm of the drinking point; tilting back
  upright and moving away ends the skill.
entities:
  grasped: {class: _mug, attached: true}
  mouth: {class: mouth}
parameters:
  k_trans: 0.06
  k_rot: 0.3
start: bring
states:
  bring:
    input_mapping:
      - mapping: [tx, ty, tz, 0, 0, 0]
        distance_scaling: {reference: mouth.drink_frame, distance: [0.05, 0.3], scale: [0.4, 1.0]}
    active_constraints:
      - mapping: [x, x, x, 0, 0, x]          # upright on the way (never tilted)
        frame: grasped.tip_frame
    transitions:
      - to: sip
        predicates:
          - aux_fct: {frame: grasped.tip_frame, reference: mouth.drink_frame, function: EuclideanDistance,
                      mapping: [1, 1, 1, 0, 0, 0], range: [0.03, .inf]}
      - to: exit
        predicates: [{trigger: true}]
  sip:
    input_mapping:
      - function: pour
        frame: grasped.tip_frame
        target: mouth
        gain: 0.5
    active_constraints:
      - explicit_model:
          name: Sphere
          frame: grasped.tip_frame
          projection: inside
          kwargs:
            center: {origin_frame: mouth.drink_frame, axis: position}
            radius: 0.03
    transitions:
      - to: away
        predicates: [{trigger: true}]
  away:
    input_mapping:
      - mapping: [tx, ty, tz, 0, 0, 0]
    active_constraints:
      - mapping: [x, x, x, 0, 0, x]
        frame: grasped.tip_frame
    transitions:
      - to: exit
        predicates:
          - aux_fct: {frame: grasped.tip_frame, reference: mouth.drink_frame, function: EuclideanDistance,
                      mapping: [1, 1, 1, 0, 0, 0], range: [-.inf, 0.15]}
