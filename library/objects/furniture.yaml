# Furniture and articulated objects. Handles: object origin at the handle centre, X out of the
# front (towards the user), Z up; the EE approaches along -X with the fingers pointing down to
# hook the handle (grasp frames are EE poses, Z = approach).
#
# Simulator physics (sctlearn.sim, docs/sim.md) lives here too, the one place for object
# attributes: `physics.kind` is fixed | prismatic | revolute | graspable | none; `friction` is
# the Coulomb friction of the joint (N for a drawer, N*m for a door), `damping` its viscous
# damping (N*s/m, N*m*s/rad; MuJoCo backend), `travel` / `max_angle` the end stop (m, rad);
# `physics.boxes` are obstacles for the end-effector in the object frame, [lo, hi, exit face],
# and `physics.footprint` the object's box for overlap checks. A world entry's `joint:` keys
# override these per instance.
table:
  attributes:
    height: 0.75                 # m, top of the slab
    size: [0.8, 1.2, 0.75]       # m, footprint x, y and height
    physics: {kind: fixed}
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
  attributes:
    travel: 0.35                 # m, end stop
    friction: 8.0                # N
    damping: 20.0                # N*s/m
    mass: 2.0                    # kg, the moving drawer (MuJoCo backend)
    physics:
      kind: prismatic
      boxes:
        - [[-0.5, -0.25, -0.12], [0.02, 0.25, 0.12], "+x"]   # drawer front + handle (palm)
        - [[0.0, -0.08, -0.06], [0.06, 0.08, 0.012], "+z"]   # top of the handle (fingers)
      footprint: [[-0.5, -0.25, -0.12], [0.0, 0.25, 0.12]]
_door_handle:
  inherits: _handle
  attributes: {handle_radius: 0.35}          # distance hinge axis -> grasp_frame, m
  frames:
    hinge_frame: {xyz: [0.03, -0.35, 0.02], rpy: [0.0, 0.0, 0.0]}   # Z = hinge axis
cabinet_door:
  inherits: _door_handle
  attributes:
    handle_radius: 0.35
    width: 0.35                  # m
    max_angle: 1.75              # rad, end stop
    friction: 1.0                # N*m
    damping: 0.5                 # N*m*s/rad
    mass: 1.5                    # kg, the door leaf (MuJoCo backend)
    physics:
      kind: revolute
      boxes: [[[-0.3, -0.36, -0.25], [0.02, 0.03, 0.25], "+x"]]
      footprint: [[-0.3, -0.35, -0.25], [0.0, 0.02, 0.25]]
  skills: [open_cabinet]
room_door:
  inherits: _door_handle
  attributes:
    handle_radius: 0.8
    width: 0.8                   # m
    max_angle: 1.6               # rad, end stop
    friction: 4.0                # N*m
    damping: 2.0                 # N*m*s/rad
    mass: 15.0                   # kg, the door leaf (MuJoCo backend)
    physics:
      kind: revolute
      boxes: [[[-0.3, -0.81, -1.0], [0.02, 0.05, 1.0], "+x"]]
      footprint: [[-0.1, -0.8, -1.0], [0.0, 0.05, 1.0]]
  frames:
    hinge_frame: {xyz: [0.03, -0.8, 0.02], rpy: [0.0, 0.0, 0.0]}
  configs:
    pre_grasp: {fingers: hook_open}
    grasp: {fingers: hook, force: 25}
  skills: [open_door]
