# The user's mouth, the target of the drink skill. A world file's `user: {mouth: {xyz}}` entry
# becomes the instance `mouth$0` (Z up, X pointing away from the user's face).
mouth:
  attributes:
    physics: {kind: none}        # a frame of the user, not a simulated body
  frames:
    drink_frame: {xyz: [0.05, 0.0, -0.03], rpy: [0.0, 0.0, 0.0]}   # where the mug's tip goes
