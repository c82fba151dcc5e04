"""The URDFs shipped with the package, found by name (``human_five_link``) or by path.

In a wheel they live in ``planar_biped/_models/urdf``; in a source checkout in ``models/urdf``
at the top of the repository (:data:`SOURCE_MODELS_DIR`, where the generators of
:mod:`planar_biped.model.anthropometry` and :mod:`planar_biped.model.reduce` write them).
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from planar_biped.errors import RobotModelError
from planar_biped.files import check_input

SOURCE_MODELS_DIR = Path(__file__).resolve().parents[2] / "models" / "urdf"


def shipped_urdf_dir() -> Path:
    """The folder of the URDFs shipped with the package (wheel) or the source checkout."""
    packaged = resources.files("planar_biped").joinpath("_models").joinpath("urdf")
    if packaged.is_dir():
        return Path(str(packaged))
    return SOURCE_MODELS_DIR


def shipped_robots() -> list[str]:
    """Names of the shipped URDFs (file stems), e.g. ``human_five_link``."""
    return sorted(p.stem for p in shipped_urdf_dir().glob("*.urdf"))


def resolve_urdf(name_or_path: str | os.PathLike) -> Path:
    """A URDF path from a path or a shipped robot's name (``human_five_link``, ``human``)."""
    path = Path(name_or_path)
    if path.suffix.lower() == ".urdf" or path.exists() or os.sep in str(name_or_path):
        if not path.exists():
            raise RobotModelError(
                f"URDF file not found: {path} (give a path or one of {', '.join(shipped_robots())})"
            )
        check_input(path, "URDF", error=RobotModelError)  # a folder, FIFO or device refused
        return path
    names = shipped_robots()
    matches = [n for n in names if n == str(name_or_path)] or [
        n for n in names if n.startswith(str(name_or_path))
    ]
    if len(matches) != 1:
        raise RobotModelError(
            f"unknown robot {str(name_or_path)!r}: give a URDF path or one of {', '.join(names)}"
        )
    return shipped_urdf_dir() / f"{matches[0]}.urdf"
