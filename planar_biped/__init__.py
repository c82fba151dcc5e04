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
from planar_biped.gait import Gait, load_gait, save_gait
from planar_biped.optimize import DEFAULT_C_P, optimize_gait
from planar_biped.robot import Leg, Robot, load_robot, shipped_robots
from planar_biped.simulate import simulate
from planar_biped.sweep import run_sweep

__version__ = "0.1.0"

__all__ = [
    "DEFAULT_C_P",
    "BadInput",
    "ComputationFailed",
    "Gait",
    "GaitFileError",
    "Leg",
    "OptimizationFailed",
    "PlanarBipedError",
    "Robot",
    "RobotModelError",
    "__version__",
    "load_gait",
    "load_robot",
    "optimize_gait",
    "run_sweep",
    "save_gait",
    "shipped_robots",
    "simulate",
]
