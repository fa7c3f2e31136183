# The bundled kitchen with the red mug moved 15 cm from (0.6, 0.1) towards the table centre
# (0.9, 0.4): the cup-closer-to-the-centre setting of thesis §7.4.2 (tests/kmp/test_kmp_sim.py).
# Poses: xyz (m) and yaw (rad) in the world; the wheelchair starts at the origin facing +x.
schema_version: 1
name: kitchen_cup_centre
wheelchair: {pose: {xyz: [0, 0, 0], yaw: 0}}
user:
  mouth: {xyz: [0.22, 0.0, 1.15]}   # X points away from the face (+x)
boundaries:                  # restricted zones around the user (§3.4.2)
  - {type: cylinder, center: [0.0, 0.0], radius: 0.32, z: [0, 1.0]}   # body
  - {type: sphere, center: [0.08, 0, 1.22], radius: 0.12}            # head
objects:
  - {id: "table$0", class: table, xyz: [0.9, 0.4, 0.0], yaw: 0}   # top 0.8 x 1.2 m at 0.75 m
  # drawer handle (closed); the drawer opens along its +x axis (towards the user)
  - {id: "drawer_handle$0", class: kitchen_drawer, xyz: [0.7, -0.3, 0.55], yaw: 3.1416,
     joint: {travel: 0.35, friction: 8.0}}
  # cabinet door handle (closed); hinge (object database hinge_frame) 0.35 m to its side
  - {id: "cabinet_door$0", class: cabinet_door, xyz: [0.8, -0.85, 0.95], yaw: 3.1416,
     joint: {max_angle: 1.75, friction: 1.0}}
  - {id: "room_door$0", class: room_door, xyz: [2.2, 0.6, 1.0], yaw: 3.1416,
     joint: {max_angle: 1.6, friction: 4.0}}
  - {id: "red_mug$0", class: red_mug, xyz: [0.7061, 0.2061, 0.75], yaw: 1.5708, fill_ml: 0}
  - {id: "bottle$0", class: bottle, xyz: [0.62, -0.12, 0.75], yaw: 1.5708, fill_ml: 400}
  - {id: "thermos$0", class: thermos, xyz: [0.75, 0.35, 0.75], yaw: 0, fill_ml: 400}
