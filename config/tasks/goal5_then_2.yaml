# Benchmark 5+2 (the one the paper could not solve): goal 5, then goal 2.
name: goal5+2
cell: ../cells/dual_ur3.yaml
start: {xyz: [0.30, 0.15, 1.25], rpy_deg: [0, 0, -90]}
goals:
  - {xyz: [0.30, -0.15, 1.25], rpy_deg: [0, -90, 0]}
  - {xyz: [0.35, -0.10, 1.30], rpy_deg: [0, 90, 0]}
pick_arm: left
planner: {time_limit_s: 60, seed: 0}
