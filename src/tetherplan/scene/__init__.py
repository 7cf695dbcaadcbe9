"""The work cell: scene file, Pinocchio model of the dual UR3, IK (closed form for UR arms, numeric for others), Coal collision."""
