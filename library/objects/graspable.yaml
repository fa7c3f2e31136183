# Object database: abstract base classes.
# Conventions (docs/skills.md): object frames are relative to the object origin, {xyz: [m], rpy:
# [rad, extrinsic XYZ]}. `grasp_frame` and `pre_grasp_frame` are end-effector poses: the EE Z axis
# is the approach direction (out of the palm), so a skill can fix the EE orientation to them.
_graspable:
  description: Anything the hand can grasp; concrete classes give the frames.
  attributes:
    mass: 0.2                    # kg (simulator)
    grip_friction: 1.0           # finger-object friction coefficient (MuJoCo backend)
    physics: {kind: graspable}   # a free body with a liquid model (docs/sim.md)
  frames:
    grasp_frame: {xyz: [-0.05, 0.0, 0.05], rpy: [-1.5708, 0.0, -1.5708]}
    pre_grasp_frame: {xyz: [-0.15, 0.0, 0.05], rpy: [-1.5708, 0.0, -1.5708]}
  configs:
    pre_grasp: {fingers: open}
    grasp: {fingers: power, force: 10}
