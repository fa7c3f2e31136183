schema_version: 1
name: approach
description: >-
  Sub-skill of listing 4.5. 'orient' keeps the EE inside a cone whose tip is the pre-grasp
  frame, with the pre-grasp orientation; 'go_closer' moves along the line to the grasp frame.
  Import it with `import_skill: approach`; its exit continues with the importing state's
  transitions.
entities:
  target: {class: _graspable}
parameters:
  k_trans: 0.1
  k_rot: 0.5
start: orient
states:
  orient:
    parameters:
      EE_config: {entity: target, config_name: pre_grasp}
    input_mapping:
      - mapping: [tx, ty, tz, 0, 0, 0]
    active_constraints:
      - mapping: [x, x, x, 0, 0, 0]
        reference: target.pre_grasp_frame
      - explicit_model:
          name: Cone
          frame: EE
          projection: inside
          kwargs:
            apex: {origin_frame: target.pre_grasp_frame, axis: position}
            direction: {origin_frame: target.pre_grasp_frame, axis: -Z}
            aperture_angle: 0.4
            length: 0.4
    transitions:
      - to: go_closer
        predicates:
          - aux_fct: {frame: EE, reference: target.pre_grasp_frame, function: EuclideanDistance,
                      mapping: [1, 1, 1, 0, 0, 0], range: [0.003, .inf]}
  go_closer:
    input_mapping:
      - mapping: [tx, ty, tz, 0, 0, 0]
    active_constraints:
      - mapping: [x, x, x, 0, 0, 0]
        reference: target.grasp_frame
      - explicit_model:
          name: Line
          frame: EE
          kwargs:
            point: {origin_frame: target.pre_grasp_frame, axis: position}
            direction: {origin_frame: target.pre_grasp_frame, orientation_to_frame: target.grasp_frame, axis: X}
    transitions:
      - to: exit
        predicates:
          - aux_fct: {frame: EE, reference: target.grasp_frame, function: EuclideanDistance,
                      mapping: [1, 1, 1, 0, 0, 0], range: [0.003, .inf]}
