schema_version: 1
name: open_door
description: >-
  Open a room door: approach the handle (sub-skill), press the lever down, then push the door
  open about its hinge with whole-body control; the trigger ends the skill.
entities:
  target: {class: _door_handle}
parameters:
  k_trans: 0.08
  k_rot: 0.4
start: reach
states:
  reach:
    import_skill: approach
    transitions:
      - to: press_lever
        from: exit
        predicates: [{timeout: 0.0}]
  press_lever:
    parameters:
      EE_config: {entity: target, config_name: grasp}
    input_mapping:
      - mapping: [0, 0, .3tz, 0, 0, 0]
    active_constraints:
      - mapping: [x, x, x, 0, 0, 0]
        reference: target.grasp_frame
    transitions:
      - to: push_open                        # lever pressed: it pushes back up with > 10 N
        predicates:
          - aux_fct: {wrench: EE, relative: start_of_state, mapping: [0, 0, 1, 0, 0, 0], range: [-.inf, 10.0]}
  push_open:
    parameters:
      EE_config: {entity: target, config_name: grasp}
      torque_safety_level: high
      whole_body: {mode: translation, reach: [0.35, 0.85]}
      max_force: {x: [-50, 50], y: [-50, 50], z: [-20, 20]}
    input_mapping:
      - mapping: [tx, ty, 0, 0, 0, 0]
    active_constraints:
      - explicit_model:
          name: AxialRotation
          frame: EE
          kwargs:
            axis_point: {origin_frame: target.hinge_frame, axis: position}
            axis_direction: {origin_frame: target.hinge_frame, axis: Z}
            radius: {attribute: target.handle_radius}
            orientation: {origin_frame: EE.START_OF_STATE}
    transitions:
      - to: exit
        predicates: [{trigger: true}]
