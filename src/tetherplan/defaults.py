"""Every default a user can override, in one place (configs and the CLI read them from here)."""

from __future__ import annotations

# Cable constraints (the paper's Section 4.1 thresholds), degrees.
BENDING_MAX_DEG = 120.0
ACCUMULATION_MAX_DEG = 90.0
REGION_HALF_WIDTH_DEG = 45.0  # w_Theta: azimuthal half-width of the accumulation region
REGION_POLAR_MARGIN_DEG = 45.0  # w_phi: polar margin of the accumulation region
# The tool's net turn about its own axis while carried (the twist it puts into its cable): a real cable throws a
# loop at about half a turn; 150 deg keeps the replay's reading (it lags the planned poses) under it.
TWIST_MAX_DEG = 150.0

# Planning budgets.  The edge budget (motion-validator calls per motion search) is what ends
# a search, so results do not depend on the machine's speed; the time limits are hard caps.
PLANNER = "RRTConnect"
EDGE_BUDGET = 2500
TASK_TIME_LIMIT_S = 60.0
MOTION_TIME_LIMIT_S = 30.0  # a cap for pathological searches only: it must not bind under load
SEED = 0
MAX_SEED = 4_000_000  # OMPL takes 32-bit seeds; motion k of a plan is seeded with seed * 1000 + k

# Inverse kinematics per arm (scene ``robot.ik``): a Universal Robots model, solved in closed form by
# ur-analytic-ik, or ``numeric`` (damped least squares on the URDF chain, seeded restarts) for any arm.
UR_MODELS = ("ur3", "ur3e", "ur5", "ur5e", "ur7e", "ur8long", "ur10", "ur10e", "ur12e", "ur15", "ur16e", "ur18", "ur20", "ur30")
NUMERIC_IK = "numeric"
MAX_JOINTS = 32  # of one arm (the kernels' chains take up to 64 joints, both arms)
IK_SOLVERS = (*UR_MODELS, NUMERIC_IK)
IK_SOLVER = NUMERIC_IK  # an arm whose cell file names no solver: the one that works for any chain
IK_RESTARTS = 8  # numeric IK: starts besides the seed, fixed per arm and spread over the joint box

# Arms of the benchmarks: pick with the left, place with the right (the paper's Figure 7).
PICK_ARM = "left"
PLACE_ARM = "right"
ENDS = ("home", "hold")  # how a plan ends: the placing arm releases the tool and goes home, or holds it at the last goal
END = "home"
END_AT_ARMS = "arms"  # a task's ``end: {arms_deg: …}``: the tool released at the last goal, the arms sent to the joints given

# The planner with the cable constraints (the paper's proposed planner) and without them.
MODES = ("proposed", "unconstrained")

# How the regrasp graph chooses among the chains with the fewest key poses: at random
# (``shortest``, the paper's planner) or by the lowest static wrist load (``low_torque``).
SHORTEST, LOW_TORQUE = "shortest", "low_torque"
# ``low_torque`` may plan several of the cheapest chains of a leg in full and keep the one whose trajectories load
# the wrists least (``planner.objective_candidates``): the static estimate of a transfer the planner must search
# around is its straight motion's, and the path it finds can load the wrist half as much again.  One by default:
# three lowered the dual UR3's giver's mean load on benchmarks 3, 4 and 4+3 by 0.06-0.07 N·m for 2-3x the
# planning time (docs/results.md, the Discussion's first bullet).
LOW_TORQUE_CANDIDATES = 1
OBJECTIVES = (SHORTEST, LOW_TORQUE)

# What a trajectory may ask of each arm's joints (the scene file's ``motion`` section): the
# UR3 datasheet's joint speeds, URScript movej's default acceleration, the UR's 125 Hz.
VELOCITY_DEG_S = (180.0, 180.0, 180.0, 360.0, 360.0, 360.0)
ACCELERATION_RAD_S2 = 1.4
SPEED_SCALE = 0.5  # applied to the velocity and acceleration limits (not to the jerk limit)
CONTROLLER_PERIOD_S = 0.008
GRIPPER_CLOSE_S = 0.5
GRIPPER_OPEN_S = 0.5

# The cable's physics (the scene's ``cable`` section; used by ``tetherplan simulate``): a
# three-core 1 mm² rubber power-tool cable (H05RR-F 3G1.0, about 8 mm across and 90 g/m in
# manufacturers' data sheets); bending stiffness EI of the order measured for rubber-sheathed
# cables of that size (1e-3 to 1e-2 N·m²).
CABLE_MASS_PER_M_KG = 0.09
CABLE_BENDING_STIFFNESS_NM2 = 0.005
# The bending's damping (MuJoCo's stiffness-proportional flex damping, in seconds): enough to calm
# the rod's fastest bending modes at the 1 ms step, far below the cable's swing period (~1 s).
CABLE_DAMPING_S = 0.002
GRAVITY_MS2 = 9.81  # standard gravity, for the cable's weight and the tool's
# The physics replay reports contacts along the whole cable, and apart those from this far along it on:
# release 0.8's replay simulated only the cable's last 0.3 m and drew the rest as a straight tendon.
UPPER_CABLE_FROM_M = 0.3
CABLE_PROBE_M = 0.1  # the physics replay measures the cable's distance to each robot link out to this
# The straight cable model's obstacle is the cable widened by this much.  With 1 cm, a benchmark-3
# plan's cable brushed the holding arm's upper arm mid-transfer in the MuJoCo replay (it swings off
# its line while the tool is carried); with 2 cm none of 160 replayed plans touches the robot.  The
# replay's `cable_gap_m` reports how far the cable strays (up to ~3 cm at large θ: docs/method.md).
CABLE_CLEARANCE_M = 0.02
MAX_CABLE_CLEARANCE_M = 0.1
# A link whose convex hull stands further than this off its mesh meets the cable as a convex decomposition
# (cell/decomposition.py), where the pieces halve that: half the default clearance.
HULL_STANDOFF_M = 0.01

# The balancer's body (``balancer.housing``): a cylinder standing on the eyelet, the size of a spring
# balancer for 1.5-3 kg tools (Ø 140 mm, 250 mm tall); the arms and the tool keep out of it.
HOUSING_RADIUS_M = 0.07
HOUSING_HEIGHT_M = 0.25
# The eyelet's guide lets the cable leave this far from straight down (``balancer.max_exit_angle_deg``);
# further out it rubs the guide's rim and the housing's underside.
MAX_EXIT_ANGLE_DEG = 60.0
# The planner keeps the hanging cable's pay-out this far inside the reel's stops (``balancer.stop_margin_m``):
# the replay's cable strays ~1 cm from the planner's pay-out at a large bend (docs/method.md).
STOP_MARGIN_M = 0.02
# The physics check rejects a replay whose cable tension at the tool passes this multiple of the balancer's:
# a cable pulled onto a stop, snagged or squeezed (the proposed plans' replays stay within 1.1x).
MAX_TENSION_RATIO = 1.5
# A replay ends in an accident where a real arm would have stopped itself (physics/accidents.py): a UR's
# protective stop trips at 150 N of sensed force by default (its safety settings' normal-mode force limit),
# and the UR3's wrist joints give 12 N·m at most.
PROTECTIVE_STOP_FORCE_N = 150.0
PROTECTIVE_STOP_TORQUE_NM = 12.0
