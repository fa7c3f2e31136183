# Containers (thesis §4.4.2: _container <- _mug <- red_mug). Object origin at the bottom centre,
# Z up; the side grasp approaches along +X of the object (from the user when yaw = 0).
_container:
  inherits: _graspable
  attributes: {capacity_ml: 0, opening_radius: 0.03, height: 0.1}
  frames:
    tip_frame: {xyz: [0.0, 0.0, 0.1], rpy: [0.0, 0.0, 0.0]}      # centre of the opening, Z up
  skills: [pick, release]
_mug:
  inherits: _container
  attributes: {capacity_ml: 300, opening_radius: 0.04, height: 0.1, mass: 0.3}
  frames:
    grasp_frame: {xyz: [-0.05, 0.0, 0.05], rpy: [-1.5708, 0.0, -1.5708]}
    pre_grasp_frame: {xyz: [-0.15, 0.0, 0.05], rpy: [-1.5708, 0.0, -1.5708]}
    tip_frame: {xyz: [0.0, 0.0, 0.1], rpy: [0.0, 0.0, 0.0]}
  configs:
    pre_grasp: {fingers: open}
    grasp: {fingers: power, force: 10}
  skills: [pick, release, drink]
red_mug: {inherits: _mug}
bottle:
  inherits: _container
  attributes: {capacity_ml: 500, opening_radius: 0.012, height: 0.25, mass: 0.1}
  frames:
    grasp_frame: {xyz: [-0.045, 0.0, 0.1], rpy: [-1.5708, 0.0, -1.5708]}
    pre_grasp_frame: {xyz: [-0.15, 0.0, 0.1], rpy: [-1.5708, 0.0, -1.5708]}
    tip_frame: {xyz: [0.0, 0.0, 0.25], rpy: [0.0, 0.0, 0.0]}
  configs:
    pre_grasp: {fingers: open}
    grasp: {fingers: power, force: 12}
  skills: [pour]
thermos:
  inherits: _container
  attributes: {capacity_ml: 750, opening_radius: 0.02, height: 0.3, mass: 0.45}
  frames:
    grasp_frame: {xyz: [-0.055, 0.0, 0.15], rpy: [-1.5708, 0.0, -1.5708]}
    pre_grasp_frame: {xyz: [-0.16, 0.0, 0.15], rpy: [-1.5708, 0.0, -1.5708]}
    tip_frame: {xyz: [0.0, 0.0, 0.3], rpy: [0.0, 0.0, 0.0]}
  configs:
    pre_grasp: {fingers: open}
    grasp: {fingers: power, force: 15}
  skills: [pour]
