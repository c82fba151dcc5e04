"""The gait in an engine nobody here wrote: MuJoCo, with soft contact and plant errors.

``mujoco`` is an optional extra (``pip install ".[mujoco]"``): this package imports without it,
and a validation without it raises :class:`MujocoMissing` (one line, naming the extra).

- :func:`validate_gait` runs a gait file in MuJoCo (model from its own URDF text, checked
  against Pinocchio) and returns a :class:`ValidationReport`;
- :func:`converge` reruns it at a stiffer contact and reports the change;
- :func:`run_robustness` sweeps torque delay, pushes, trunk-mass error, sensor noise and
  epsilon (resumable, on worker processes or Dask).
"""

from planar_biped.validate.api import ConvergenceReport, converge, validate_gait
from planar_biped.validate.campaign import RobustnessReport, run_robustness
from planar_biped.validate.engine import ModelMismatch, MujocoMissing, require_mujoco
from planar_biped.validate.model import ContactSettings
from planar_biped.validate.report import ValidationReport
from planar_biped.validate.run import Push

__all__ = [
    "ContactSettings",
    "ConvergenceReport",
    "ModelMismatch",
    "MujocoMissing",
    "Push",
    "RobustnessReport",
    "ValidationReport",
    "converge",
    "require_mujoco",
    "run_robustness",
    "validate_gait",
]
