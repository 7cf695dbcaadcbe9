# Benchmark 3 as a task file: pick with the left arm, hand over, place at goal 3 with the right.
name: goal3
cell: ../cells/dual_ur3.yaml
start: {xyz: [0.30, 0.15, 1.25], rpy_deg: [0, 0, -90]}
goals:
  - {xyz: [0.25, -0.20, 1.30], rpy_deg: [90, 0, 0]}
pick_arm: left
place_arm: right
constraints:
  bending: {enabled: true, max_deg: 120}
  accumulation: {enabled: true, max_deg: 90, region_half_width_deg: 45, region_polar_margin_deg: 45}
planner: {name: RRTConnect, time_limit_s: 60, motion_time_limit_s: 30.0, motion_edge_budget: 2500, seed: 0}
