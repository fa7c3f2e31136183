schema_version: 1
name: pick
description: >-
  Pick with regrasp (listing 4.3): translational approach with a fixed grasp orientation, the
  trigger closes the hand; lifting 10 cm ends the skill, another trigger reopens it to retry.
entities:
  target: {class: _graspable}
parameters:
  k_trans: 0.1
  k_rot: 0.5
start: approach
states:
  approach:
    parameters:
      EE_config: {entity: target, config_name: pre_grasp}
    input_mapping:
      - mapping: [tx, ty, tz, 0, 0, 0]
    active_constraints:
      - mapping: [x, x, x, 0, 0, 0]          # orientation of the grasp frame, position free
        reference: target.grasp_frame
    transitions:
      - to: close_gripper
        predicates: [{trigger: true}]
  close_gripper:
    parameters:
      EE_config: {entity: target, config_name: grasp}
    transitions:
      - to: grasp_tried
        predicates: [{timeout: 0.5}]
  grasp_tried:
    parameters:
      EE_config: {entity: target, config_name: grasp}
    input_mapping:
      - mapping: [tx, ty, tz, 0, 0, 0]
    transitions:
      - to: exit                             # lifted 10 cm above where the grasp closed
        predicates:
          - aux_fct: {frame: EE, reference: {origin_frame: EE.START_OF_STATE, orientation: world},
                      function: EuclideanDistance, mapping: [0, 0, 1, 0, 0, 0], range: [-.inf, 0.1]}
      - to: reposition
        predicates: [{trigger: true}]
  reposition:
    parameters:
      EE_config: {entity: target, config_name: pre_grasp}
    input_mapping:
      - mapping: [.5tx, .5ty, .5tz, 0, 0, 0]
    active_constraints:
      - mapping: [x, x, x, 0, 0, 0]
        reference: target.grasp_frame
    transitions:
      - to: close_gripper
        predicates: [{trigger: true}]
