schema_version: 1
name: release
description: >-
  Place a grasped object (listing 4.4): lower it upright; release when it presses 8 N on the
  surface, or when the user triggers after 2 s; then move away.
entities:
  grasped: {class: _graspable, attached: true}
parameters:
  k_trans: 0.08
  k_rot: 0.5
start: lower
states:
  lower:
    input_mapping:
      - mapping: [tx, ty, tz, 0, 0, 0]
    active_constraints:
      - mapping: [x, x, x, 0, 0, x]          # keep the object upright, yaw free
        frame: grasped
    transitions:
      - to: released_object                  # A) the surface pushes back with more than 8 N
        predicates:
          - aux_fct: {wrench: EE, mapping: [0, 0, 1, 0, 0, 0], range: [-.inf, 8]}
      - to: released_object                  # B) user trigger, at least 2 s in the state
        predicates:
          - trigger: true
          - timeout: 2
  released_object:
    parameters:
      EE_config: {entity: grasped, config_name: pre_grasp}
    transitions:
      - to: retreat
        predicates: [{timeout: 0.5}]
  retreat:
    parameters:
      EE_config: {entity: grasped, config_name: pre_grasp}
    input_mapping:
      - mapping: [tx, ty, tz, 0, 0, 0]
    transitions:
      - to: exit
        predicates:
          - aux_fct: {frame: EE, reference: EE.START_OF_STATE, function: EuclideanDistance,
                      mapping: [1, 1, 1, 0, 0, 0], range: [-.inf, 0.08]}
