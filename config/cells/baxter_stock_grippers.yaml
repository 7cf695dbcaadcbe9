# Baxter with its stock electric grippers as the URDF has them: the fingers are the URDF's links, opened and
# closed by their prismatic joints (gripper.finger_joints). The same cell as baxter.yaml otherwise (its
# poses and benchmarks); that one assumes wider finger mounts. Metres, degrees. docs/config.md describes every key.
robot:
  urdf: package://example-robot-data/robots/baxter_description/urdf/baxter.urdf
  srdf: package://example-robot-data/robots/baxter_description/srdf/baxter_manipulation.srdf   # MoveIt's disabled pairs
  arms:
    left:
      joints: [left_s0, left_s1, left_e0, left_e1, left_w0, left_w1, left_w2]
      flange: left_hand_link            # the wrist's end: the gripper hangs here
      ik: numeric
      home_deg: [40, -50, -60, 110, 30, 60, 0]
    right:
      joints: [right_s0, right_s1, right_e0, right_e1, right_w0, right_w1, right_w2]
      flange: right_hand_link
      ik: numeric
      home_deg: [-40, -50, 60, 110, -30, 60, 0]
  fixed_joints: {head_pan: 0}      # the head looks ahead; it is an obstacle, like the torso and pedestal
poses: baxter/poses.yaml                # start, goals and handovers of --goal N in this cell
gripper:
  # The finger joints move each finger 0-20.8 mm outwards (l_ along +y, r_ along -y). The URDF's stock narrow
  # fingers carry paddle tips on the left (boxes, 16 mm apart with the joints at 0) and half-round tips on the
  # right (cylinders, 6.5 mm apart): one range for both, 16-48 mm between the jaws, holds the tool's 16 mm and
  # 33 mm features, not its 56 mm ones (the jaws open 5 mm beyond a feature each side before closing on it).
  stroke_m: 0.048
  min_opening_m: 0.016
  finger_joints:                        # the jaws' gap grows by this much per metre of each joint
    left: {l_gripper_l_finger_joint: 1, l_gripper_r_finger_joint: -1}
    right: {r_gripper_l_finger_joint: 1, r_gripper_r_finger_joint: -1}
  zero_opening_m: {left: 0.016, right: 0.0065}   # the tips' gap with both joints at 0
  close_s: 0.5
  open_s: 0.5
  # The grasps are sampled for these boxes (the URDF's links are what collides): the gripper's body with the
  # fingers' feet, and a finger from its foot to the paddle tip's end, as thin as the tip.
  palm: {size_m: [0.058, 0.1, 0.066], xyz_m: [0.0, 0.0, 0.029]}
  finger: {size_m: [0.042, 0.0065, 0.111], z_m: 0.1055}
  tcp_z_m: 0.1577                       # the URDF's left_gripper / right_gripper frame
motion:                                 # Baxter's URDF: shoulders and elbows 1.5 rad/s, wrists 4 rad/s
  velocity_deg_s: [85.9, 85.9, 85.9, 85.9, 229.2, 229.2, 229.2]
  acceleration_deg_s2: [80.214, 80.214, 80.214, 80.214, 80.214, 80.214, 80.214]
  speed_scale: 0.5
  controller_period_s: 0.01             # Baxter's joint trajectory action: 100 Hz
table:
  top_z_m: -0.18
  x_m: [0.45, 1.05]
  y_m: [-0.6, 0.6]
  thickness_m: 0.05
tool:
  mesh: package://tetherplan/data/tool.stl
  collision_parts: [package://tetherplan/data/tool_body.stl, package://tetherplan/data/tool_handle.stl]
  mass_kg: 0.8
balancer:
  anchor_m: [0.75, 0.0, 0.92]           # 1.1 m above the table centre
  min_extension_m: 0.3
  max_extension_m: 1.3
  tension_n: 10.0
cable:
  radius_m: 0.004
  clearance_m: 0.02
  exempt_m: 0.03
  mass_per_m_kg: 0.09
  bending_stiffness_nm2: 0.005
