"""The work cell: the cell file, the URDF it composes, the Pinocchio model of its two arms, IK (closed form for UR arms,
numeric for any chain), the balancer, Coal collision."""
