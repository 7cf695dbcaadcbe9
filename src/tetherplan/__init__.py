"""tetherplan: manipulation planning of balancer-suspended tethered tools on a dual-arm UR3."""

from .cable import AccumulationRegion, accumulation, bending_angle
from .collision import CollisionQuery
from .config import load_scene
from .errors import ConfigError, TetherplanError
from .held_tool import CableConstraints, HeldToolEvaluator
from .transfer import TransferFailure, TransferPath, plan_transfer
from .workcell import WorkCell

__all__ = [
    "AccumulationRegion",
    "CableConstraints",
    "CollisionQuery",
    "ConfigError",
    "HeldToolEvaluator",
    "TetherplanError",
    "TransferFailure",
    "TransferPath",
    "WorkCell",
    "accumulation",
    "bending_angle",
    "load_scene",
    "plan_transfer",
]
__version__ = "0.1.0"
