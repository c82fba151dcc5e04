"""planar_biped: energy-optimal walking and running of planar five-link bipeds.

Hybrid zero dynamics (Westervelt et al. 2007) of Bézier virtual constraints on a Pinocchio
model, minimum electric cost of transport (Römer, Bauer, Fidlin), and the walk-to-run
transition speed. See README.md and DESIGN.md.
"""

from planar_biped.errors import (
    BadInput,
    ComputationFailed,
    GaitFileError,
    OptimizationFailed,
    PlanarBipedError,
    RobotModelError,
)
from planar_biped.robot import Leg, Robot, load_robot, shipped_robots

__version__ = "0.1.0"

__all__ = [
    "BadInput",
    "ComputationFailed",
    "GaitFileError",
    "Leg",
    "OptimizationFailed",
    "PlanarBipedError",
    "Robot",
    "RobotModelError",
    "__version__",
    "load_robot",
    "shipped_robots",
]
