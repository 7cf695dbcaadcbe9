# Baxter's benchmark poses (a Figure 7 analogue in its reach). Metres, degrees (URDF rpy).
# The tool frame's origin is the cable connection point; z_t is its normal (the cable side).
start:                                   # upright in a holder in front of the left arm
  {xyz: [0.70, 0.25, 0.04], rpy_deg: [0, 0, -90]}
goals:                                   # fixtures in the right arm's reach
  - {xyz: [0.70, -0.25, 0.04], rpy_deg: [0, 0, 0]}
  - {xyz: [0.75, -0.20, 0.09], rpy_deg: [0, 90, 0]}
  - {xyz: [0.65, -0.30, 0.09], rpy_deg: [90, 0, 0]}
  - {xyz: [0.65, -0.30, 0.09], rpy_deg: [0, 0, 90]}
  - {xyz: [0.70, -0.25, 0.04], rpy_deg: [0, -90, 0]}
handovers:                               # candidate tool poses between the arms
  - {xyz: [0.70, 0.0, 0.15], rpy_deg: [0, 0, 0]}
  - {xyz: [0.70, 0.0, 0.15], rpy_deg: [0, 0, 90]}
  - {xyz: [0.70, 0.0, 0.15], rpy_deg: [0, 0, 180]}
  - {xyz: [0.70, 0.0, 0.15], rpy_deg: [0, 0, -90]}
  - {xyz: [0.70, 0.0, 0.15], rpy_deg: [0, 90, 0]}
  - {xyz: [0.75, 0.0, 0.10], rpy_deg: [0, 0, 90]}
  - {xyz: [0.75, 0.0, 0.10], rpy_deg: [0, 90, 0]}
  - {xyz: [0.75, 0.0, 0.10], rpy_deg: [90, 0, 0]}
