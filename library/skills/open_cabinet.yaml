schema_version: 1
name: open_cabinet
description: >-
  Grasp the cabinet door handle with the approach sub-skill (cone, then line), hook it, then
  swing the door open on a circle about the hinge (axial rotation, Fig. 6.2 B).
entities:
  target: {class: _door_handle}
parameters:
  k_trans: 0.08
  k_rot: 0.4
start: reach
states:
  reach:
    import_skill: approach                   # reach.orient, reach.go_closer, reach.exit
    transitions:
      - to: hook
        from: exit                           # only once the sub-skill has finished
        predicates: [{timeout: 0.0}]
  hook:
    parameters:
      EE_config: {entity: target, config_name: grasp}
    transitions:
      - to: pull_open
        predicates: [{timeout: 0.5}]
  pull_open:
    parameters:
      EE_config: {entity: target, config_name: grasp}
      torque_safety_level: high
      max_force: {x: [-40, 40], y: [-40, 40], z: [-15, 15]}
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
            orientation: {origin_frame: EE.START_OF_STATE}   # the hand turns with the door
    transitions:
      - to: exit
        predicates: [{trigger: true}]
