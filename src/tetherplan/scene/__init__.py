"""The work cell: scene file, Pinocchio model of the dual UR3, analytic IK, Coal collision."""
