# Baxter's benchmark 5+2: two goals in turn; the handovers are the cell's (baxter/poses.yaml).
name: baxter_goal5_then_2
cell: ../../baxter.yaml
start: {xyz: [0.70, 0.25, 0.04], rpy_deg: [0, 0, -90]}
goals:
  - {xyz: [0.70, -0.25, 0.04], rpy_deg: [0, -90, 0]}
  - {xyz: [0.75, -0.20, 0.09], rpy_deg: [0, 90, 0]}
pick_arm: left
place_arm: right
