"""tetherplan: manipulation planning of balancer-suspended tethered tools on a dual-arm UR3."""

from .collision import CollisionQuery
from .config import load_scene
from .errors import ConfigError, TetherplanError
from .workcell import WorkCell

__all__ = ["CollisionQuery", "ConfigError", "TetherplanError", "WorkCell", "load_scene"]
__version__ = "0.1.0"
