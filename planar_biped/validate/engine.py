"""MuJoCo as an optional dependency, and the errors of a validation.

MuJoCo is imported only when a validation runs (``pip install ".[mujoco]"``); without it the
one-line :class:`MujocoMissing` names the extra to install, which the command line turns into
exit status 2 like any other bad input.
"""

from __future__ import annotations

import functools
import importlib
from types import ModuleType

from planar_biped.errors import BadInput

EXTRA = 'pip install ".[mujoco]"'
MIN_VERSION = (3, 2)


class MujocoMissing(BadInput):
    """MuJoCo is not installed (or too old): the validation needs the ``mujoco`` extra."""


class ModelMismatch(BadInput):
    """The MuJoCo model built from the gait's URDF does not reproduce Pinocchio's dynamics."""


def require_mujoco() -> ModuleType:
    """The ``mujoco`` module, or :class:`MujocoMissing` with the extra to install."""
    return _mujoco()


@functools.cache
def _mujoco() -> ModuleType:
    try:
        mujoco = importlib.import_module("mujoco")
    except ImportError:
        raise MujocoMissing(
            f"validation in MuJoCo needs the mujoco extra: {EXTRA} (or pip install mujoco)"
        ) from None
    version = tuple(int(p) for p in mujoco.__version__.split(".")[:2] if p.isdigit())
    if version < MIN_VERSION:
        raise MujocoMissing(
            f"mujoco {mujoco.__version__} is too old (>= {MIN_VERSION[0]}.{MIN_VERSION[1]} "
            f"needed): {EXTRA}"
        )
    return mujoco
