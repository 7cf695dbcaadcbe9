# The default benchmark poses (the paper's Figure 7 analogue). Metres, degrees (URDF rpy).
# The tool frame's origin is the cable connection point; z_t is its normal (the cable side).
start:                                   # upright in a holder in front of the left arm
  {xyz: [0.30, 0.15, 1.25], rpy_deg: [0, 0, -90]}
goals:                                   # goal N is the N-th entry; fixtures in the right arm's reach
  - {xyz: [0.30, -0.15, 1.25], rpy_deg: [0, 0, 0]}       # upright, turned 90 deg about z
  - {xyz: [0.35, -0.10, 1.30], rpy_deg: [0, 90, 0]}      # lying, cable side towards +x
  - {xyz: [0.25, -0.20, 1.30], rpy_deg: [90, 0, 0]}      # lying on its side, cable side away from the arms
  - {xyz: [0.25, -0.20, 1.30], rpy_deg: [0, 0, 90]}      # upright, turned 180 deg about z
  - {xyz: [0.30, -0.15, 1.25], rpy_deg: [0, -90, 0]}     # lying, cable side towards the robot
handovers:                               # candidate tool poses between the arms
  - {xyz: [0.30, 0.0, 1.30], rpy_deg: [0, 0, 0]}
  - {xyz: [0.30, 0.0, 1.30], rpy_deg: [0, 0, 90]}
  - {xyz: [0.30, 0.0, 1.30], rpy_deg: [0, 0, 180]}
  - {xyz: [0.30, 0.0, 1.30], rpy_deg: [0, 0, -90]}
  - {xyz: [0.30, 0.0, 1.30], rpy_deg: [0, 90, 0]}
  - {xyz: [0.35, 0.0, 1.25], rpy_deg: [0, 0, 90]}
  - {xyz: [0.35, 0.0, 1.25], rpy_deg: [0, 90, 0]}
  - {xyz: [0.35, 0.0, 1.25], rpy_deg: [90, 0, 0]}
