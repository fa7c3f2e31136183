schema_version: 1
name: open_drawer
description: >-
  Approach the handle inside a cone, push onto it, press down, pull the drawer open (Fig. 6.4,
  6.6; SPEC example with the object-database frames as EE poses, Z = approach).
entities:
  target: {class: _drawer_handle}
parameters:
  k_trans: 0.08
  k_rot: 0.4
  interpolator_transition_threshold: 0.01
start: approach
states:
  approach:
    parameters:
      EE_config: {entity: target, config_name: pre_grasp}
    input_mapping:
      - mapping: [tx, ty, tz, 0, 0, 0]
    active_constraints:
      - mapping: [x, x, x, 0, 0, 0]          # EE orientation = grasp frame, position free
        reference: target.grasp_frame
      - explicit_model:
          name: Cone
          frame: EE
          projection: inside
          kwargs:
            apex: {origin_frame: target.pre_grasp_frame, axis: position}
            direction: {origin_frame: target.pre_grasp_frame, axis: -Z}   # from the apex towards the user
            aperture_angle: 0.4
            length: 0.4
    transitions:
      - to: push_forward
        predicates:
          - aux_fct: {frame: EE, reference: target.pre_grasp_frame, function: EuclideanDistance,
                      mapping: [1, 1, 1, 0, 0, 0], range: [0.005, .inf]}   # within 5 mm
  push_forward:
    input_mapping:
      - mapping: [.5tx, .2ty, .2tz, 0, 0, 0]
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
      - to: push_down                        # the handle pushes back (−Z of the grasp frame) > 5 N
        predicates:
          - aux_fct: {wrench: EE, frame: target.grasp_frame, relative: start_of_state,
                      mapping: [0, 0, -1, 0, 0, 0], range: [-.inf, 5.0]}
      - to: approach                         # backtracking: the user pulls 3 cm back out
        predicates:
          - aux_fct: {frame: EE, reference: target.pre_grasp_frame, function: Displacement,
                      mapping: [0, 0, 1, 0, 0, 0], range: [-0.03, .inf]}
  push_down:
    parameters:
      EE_config: {entity: target, config_name: grasp}
    input_mapping:
      - mapping: [0, 0, .3tz, 0, 0, 0]
    transitions:
      - to: pull_open                        # pressing down: the handle pushes up with > 8 N
        predicates:
          - aux_fct: {wrench: EE, mapping: [0, 0, 1, 0, 0, 0], range: [-.inf, 8.0]}
  pull_open:
    parameters:
      EE_config: {entity: target, config_name: grasp}
      torque_safety_level: high
      max_force: {x: [-40, 40], y: [-15, 15], z: [-15, 15]}   # N, virtual walls (§4.4.1)
    input_mapping:
      - mapping: [tx, .2ty, 0, 0, 0, 0]
    active_constraints:
      - explicit_model:
          name: Prismatic
          frame: EE
          kwargs:
            origin: {origin_frame: EE.START_OF_STATE}   # the line through the hooked hand
            axis: -Z                                      # out of the drawer
            range: [0.0, 0.35]
    transitions:
      - to: exit
        predicates: [{trigger: true}]        # the user releases the handle when satisfied
