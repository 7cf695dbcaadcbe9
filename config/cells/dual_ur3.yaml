# The dual-UR3 work cell of the paper's Figure 2: two example-robot-data UR3 arms composed on a
# frame over one table. Metres, degrees. docs/config.md describes every key.
robot:
  arms:                                # world frame: z up, x towards the table
    left:
      urdf: package://example-robot-data/robots/ur_description/urdf/ur3_robot.urdf
      mount: {xyz: [0.0, 0.2585, 1.6105], rpy_deg: [-135, 0, 0]}
      joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
      flange: tool0                    # the gripper hangs here
      base: base                       # the frame ur-analytic-ik solves in
      ik: ur3
      # Shoulder pans span one turn around home, so an arm never winds around its own base.
      joint_limits_deg: {lower: [-335, -270, -170, -360, -360, -360], upper: [25, 90, 170, 360, 360, 360]}
      home_deg: [-155, -146, -140, -7, -130, -123]   # gripper pointing down, 35 cm above the table
    right:
      urdf: package://example-robot-data/robots/ur_description/urdf/ur3_robot.urdf
      mount: {xyz: [0.0, -0.2585, 1.6105], rpy_deg: [-135, 0, 180]}   # Rx(135) Rz(180)
      joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
      flange: tool0
      base: base
      ik: ur3
      joint_limits_deg: {lower: [-25, -270, -170, -360, -360, -360], upper: [335, 90, 170, 360, 360, 360]}
      home_deg: [155, -34, 140, -173, 130, -87]   # wrist 3 at -87 (was -57): the open fingers clear goal 3's stiff cable by > 2 cm
  srdf: ../../urdf/dual_ur3.srdf       # disabled link pairs (scripts/gen_srdf.py); leave out to have them sampled
gripper:                               # Robotiq-85-like boxes in the flange frame: z along the approach, y along closing
  stroke_m: 0.085                      # jaw opening 0-85 mm
  close_s: 0.5                         # a grasp: the arm waits this long, still
  open_s: 0.5                          # a release
  palm: {size_m: [0.065, 0.095, 0.10], xyz_m: [0.0, 0.0, 0.05]}
  finger: {size_m: [0.022, 0.012, 0.06], z_m: 0.13}
  tcp_z_m: 0.15
obstacles:                             # the robot's metal frame: a torso between the shoulders and a post to the floor
  - {name: frame_torso, type: box, size_m: [0.14, 0.24, 0.55], pose: {xyz: [-0.07, 0.0, 1.45]}}
  - {name: frame_post, type: box, size_m: [0.14, 0.14, 1.18], pose: {xyz: [-0.07, 0.0, 0.59]}}
motion:                                # what a trajectory may ask of each joint (both arms)
  velocity_deg_s: [180, 180, 180, 360, 360, 360]    # UR3 datasheet: base, shoulder, elbow; wrists
  acceleration_deg_s2: [80.214, 80.214, 80.214, 80.214, 80.214, 80.214]   # 1.4 rad/s², URScript movej's default
  jerk_deg_s3: null                    # a list of six adds a jerk-limited (Ruckig) pass; not scaled
  speed_scale: 0.5                     # applied to the velocity and acceleration limits
  controller_period_s: 0.008           # the UR's 125 Hz: one trajectory sample per period
table:
  top_z_m: 1.03
  x_m: [0.05, 0.85]
  y_m: [-0.53, 0.53]
  thickness_m: 0.05
tool:
  mesh: package://tetherplan/data/tool.stl
  collision_parts: [package://tetherplan/data/tool_body.stl, package://tetherplan/data/tool_handle.stl]
  mass_kg: 0.8
balancer:
  anchor_m: [0.45, 0.0, 1.93]          # 0.9 m above the table centre
  min_extension_m: 0.3                 # cable fully retracted
  max_extension_m: 1.3
  tension_n: 10.0
cable:
  radius_m: 0.004
  clearance_m: 0.02                    # the planner keeps the arms this much further off the straight cable (the real one strays off it: tetherplan simulate's 'off line')
  exempt_m: 0.03                       # first few cm from the connection point touch the tool
  mass_per_m_kg: 0.09                  # tetherplan simulate: H05RR-F 3G1.0 power-tool cable, ~90 g/m
  bending_stiffness_nm2: 0.005         # EI; rubber-sheathed cables of this size: 1e-3 to 1e-2 N·m²
