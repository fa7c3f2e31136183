# Furniture and articulated objects. Handles: object origin at the handle centre, X out of the
# front (towards the user), Z up; the EE approaches along -X with the fingers pointing down to
# hook the handle (grasp frames are EE poses, Z = approach).
table:
  attributes: {height: 0.75, size: [0.8, 1.2, 0.75]}
  frames:
    top_frame: {xyz: [0.0, 0.0, 0.75], rpy: [0.0, 0.0, 0.0]}
_handle:
  inherits: _graspable
  attributes: {handle_length: 0.12, handle_diameter: 0.012}
  frames:
    grasp_frame: {xyz: [0.03, 0.0, 0.02], rpy: [-1.5708, 0.0, 1.5708]}
    pre_grasp_frame: {xyz: [0.13, 0.0, 0.02], rpy: [-1.5708, 0.0, 1.5708]}
  configs:
    pre_grasp: {fingers: hook_open}
    grasp: {fingers: hook, force: 15}
_drawer_handle:
  inherits: _handle
  skills: [open_drawer]
kitchen_drawer:
  inherits: _drawer_handle
  attributes: {travel: 0.35}
_door_handle:
  inherits: _handle
  attributes: {handle_radius: 0.35}          # distance hinge axis -> grasp_frame, m
  frames:
    hinge_frame: {xyz: [0.03, -0.35, 0.02], rpy: [0.0, 0.0, 0.0]}   # Z = hinge axis
cabinet_door:
  inherits: _door_handle
  attributes: {handle_radius: 0.35, max_angle: 1.75}
  skills: [open_cabinet]
room_door:
  inherits: _door_handle
  attributes: {handle_radius: 0.8, max_angle: 1.6}
  frames:
    hinge_frame: {xyz: [0.03, -0.8, 0.02], rpy: [0.0, 0.0, 0.0]}
  configs:
    pre_grasp: {fingers: hook_open}
    grasp: {fingers: hook, force: 25}
  skills: [open_door]
