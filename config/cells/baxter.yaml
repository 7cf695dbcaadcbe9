# A Rethink Baxter (two 7-joint arms) from example-robot-data's baxter_description, at a table in
# front of it, the balancer above the table. Baxter's base frame is the world: z up, x forwards.
# Metres, degrees. docs/config.md describes every key.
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
  # The stock electric grippers' links; the gripper section below models each as boxes.
  remove_links: [left_gripper_base_link, right_gripper_base_link]
poses: baxter/poses.yaml                # start, goals and handovers of --goal N in this cell
gripper:
  # Rethink's electric parallel gripper moves its fingers 2 x 20.8 mm (the URDF's finger joints). The
  # URDF's stock narrow fingers then span 16-57.6 mm (left, paddle tips) and 6.5-48 mm (right, half-round
  # tips), which holds the tool's 16 mm and 33 mm features (baxter_stock_grippers.yaml plans with them).
  # Assumed here: the finger holders set one slot further out, so the same travel spans 30-72 mm between
  # the jaws; that holds the 56 mm features too (the jaws open 5 mm beyond a feature each side before
  # closing on it).
  stroke_m: 0.072
  min_opening_m: 0.030
  close_s: 0.5
  open_s: 0.5
  palm: {size_m: [0.08, 0.08, 0.07], xyz_m: [0.0, 0.0, 0.06]}          # the gripper body (a 4 cm radius cylinder in the URDF)
  finger: {size_m: [0.01, 0.0135, 0.06], z_m: 0.127}                     # the fingers' last 6 cm
  tcp_z_m: 0.1577                                                       # the URDF's left_gripper / right_gripper frame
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
