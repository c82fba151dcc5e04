"""planar_biped: energy-optimal walking and running of planar five-link bipeds.

Hybrid zero dynamics (Westervelt et al. 2007) of Bézier virtual constraints on a Pinocchio
model, minimum electric cost of transport (Römer, Bauer, Fidlin), and the walk-to-run
transition speed. See README.md and docs/.
"""

from importlib import import_module
from typing import Any

from planar_biped.defaults import DEFAULT_C_P
from planar_biped.errors import (
    BadInput,
    ComputationFailed,
    GaitFileError,
    OptimizationFailed,
    PlanarBipedError,
    RobotModelError,
)

# the public API, imported on first use (``import planar_biped`` stays fast for the CLI)
_LAZY = {
    "Gait": "planar_biped.gait",
    "load_gait": "planar_biped.gait",
    "save_gait": "planar_biped.gait",
    "optimize_gait": "planar_biped.gaits.optimize",
    "Robot": "planar_biped.model.robot",
    "RobotSpec": "planar_biped.model.robot",
    "load_robot": "planar_biped.model.robot",
    "shipped_robots": "planar_biped.model.shipped",
    "Leg": "planar_biped.model.topology",
    "simulate": "planar_biped.sim.closed_loop",
    "run_sweep": "planar_biped.study.sweep",
    "optimize_transition": "planar_biped.gaits.transition",
    "Sequence": "planar_biped.sequence",
    "load_sequence": "planar_biped.sequence",
    "save_sequence": "planar_biped.sequence",
    "simulate_sequence": "planar_biped.sim.sequence_loop",
    "viz": "planar_biped.viz",
    "plots": "planar_biped.viz.plots",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module = import_module(_LAZY[name])
        value = module if name in ("viz", "plots") else getattr(module, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'planar_biped' has no attribute {name!r}")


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
    "RobotSpec",
    "Sequence",
    "__version__",
    "load_gait",
    "load_robot",
    "load_sequence",
    "optimize_gait",
    "optimize_transition",
    "plots",
    "run_sweep",
    "save_gait",
    "save_sequence",
    "shipped_robots",
    "simulate",
    "simulate_sequence",
    "viz",
]
