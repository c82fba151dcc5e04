"""A 3D humanoid reduced to its sagittal five-link equivalent, written as a planar URDF.

Recipe (``notes/pinocchio-4.md`` §2b, verified there to 5e-13 and 4e-16):

1. load the humanoid's URDF with a fixed base (its root link's inertia sits on the universe);
2. attach it to a planar base (PX, PZ, RY joints) through a mount rotation ``R_mount`` that
   makes it z-up and facing +x (identity for Talos; a rotation about x by pi/2 for
   example-robot-data's y-up ``human``); ``appendModel`` moves the root inertia onto the pitch;
3. ``pin.buildReducedModel`` locking every joint but the base and the two sagittal hips and
   knees at the neutral configuration: the upper body (arms, head) is lumped into the trunk,
   the ankles and feet into the shanks, exactly;
4. a point foot per leg: a given frame at the sole, or else the lowest point of the foot's
   geometry at neutral, straight under the ankle (the first joint below the knee), or if no
   geometry can be loaded the lowest frame on the shank;
5. a *truly planar* five-link URDF written from the reduced model at neutral: per body its
   mass, (x, z) COM and the diagonal of its inertia about the COM in world axes (the iyy that
   the sagittal dynamics use; products of inertia and the lateral COM offset dropped), (x, z)
   joint offsets (the hips' lateral y offset kept for display; it does not enter the planar
   dynamics), axes +-y as in the model (so the joint coordinates and their signs are kept),
   and simple visuals (a box trunk, cylinder segments, sphere feet).

The written URDF is checked against the reduced model before it is returned (M, h and the
foot Jacobians at seeded random states). The same inputs always give the same text.

Modules: the sources :mod:`planar_biped.model.humanoids`; steps 1-3
:mod:`planar_biped.model.reduction` (:class:`ReducedHumanoid`); step 4
:mod:`planar_biped.model.humanoid_feet`; step 5 and the check
:mod:`planar_biped.model.reduced_urdf`.

``python -m planar_biped.model.reduce`` regenerates the shipped ``models/urdf/talos_planar.urdf``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from planar_biped.errors import BadInput, RobotModelError
from planar_biped.files import atomic_write_text
from planar_biped.model.humanoids import SHIPPED, example_robot_data_dir
from planar_biped.model.reduced_urdf import check_planar_urdf, planar_urdf
from planar_biped.model.reduction import (
    AXIS_TOLERANCE,
    ReducedHumanoid,
    mount,
    mounted_model,
    reduce_source,
    reduced_model,
)
from planar_biped.model.shipped import SOURCE_MODELS_DIR

__all__ = [
    "AXIS_TOLERANCE",
    "ReducedHumanoid",
    "example_robot_data_dir",
    "main",
    "mount",
    "mounted_model",
    "reduce_humanoid",
    "reduced_model",
    "shipped_text",
]

CHECK_TOLERANCE = 1e-8  # written URDF vs reduced model, M and h (12 significant digits)


def reduce_humanoid(
    urdf_or_robot_name: str | os.PathLike,
    hips: Sequence[str] | None = None,
    knees: Sequence[str] | None = None,
    feet: Sequence[str] | None = None,
    mount_rotation: np.ndarray | float | None = None,
    out: str | os.PathLike | None = None,
    *,
    name: str | None = None,
) -> str:
    """The planar five-link URDF (text) of a 3D humanoid's sagittal dynamics.

    Args:
        urdf_or_robot_name: A URDF path, or ``erd:human`` / ``erd:talos`` (which bring their
            joint names, feet and mount rotation) / ``erd:<path under robots/>``.
        hips: The two sagittal hip joints (leg 0, leg 1); a sequence or ``"J1,J2"``.
        knees: The two knee joints, same order.
        feet: Two sole frames (links) on the shanks, or None for the lowest point of each
            foot's geometry straight under its ankle at neutral.
        mount_rotation: The rotation of the humanoid's root link in the planar base frame
            (3x3), or an angle about x [rad]; None: identity (or the preset's).
        out: Write the text there too (atomically).
        name: The robot name in the URDF (default: the stem of ``out``, else
            ``<source stem>_planar``).

    Returns:
        The URDF text; the same inputs always give the same text.

    Raises:
        RobotModelError / BadInput: One line, for a missing file or joint, a joint that is not
            sagittal after mounting, a foot frame off the shank.
    """
    reduced = reduce_source(urdf_or_robot_name, hips, knees, feet, mount_rotation)
    name = name or (Path(out).stem if out is not None else f"{reduced.source.stem}_planar")
    if not name or any(ch.isspace() for ch in name):
        raise BadInput(f"robot name must be non-empty without whitespace, got {name!r}")
    text = planar_urdf(reduced, name)
    error = check_planar_urdf(reduced, text)
    scale = max(1.0, float(pin.computeTotalMass(reduced.model)))
    if error > CHECK_TOLERANCE * scale:
        raise RobotModelError(
            f"{reduced.label}: the planar URDF differs from the reduced model by {error:.3g}"
        )
    if out is not None:
        target = Path(out)
        if not target.parent.is_dir():
            raise BadInput(f"cannot write {target}: directory {target.parent} does not exist")
        atomic_write_text(target, text)
    return text


# ---- command line ----------------------------------------------------------------------


def shipped_text(stem: str) -> str:
    """The text a shipped reduction (``talos_planar``) is regenerated to."""
    return reduce_humanoid(SHIPPED[stem], name=stem)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m planar_biped.model.reduce``: regenerate the shipped reduced humanoids."""
    parser = argparse.ArgumentParser(
        prog="python -m planar_biped.model.reduce",
        description="Regenerate models/urdf/talos_planar.urdf (see planar-biped reduce).",
    )
    parser.parse_args(sys.argv[1:] if argv is None else list(argv))
    try:
        for stem in SHIPPED:
            path = atomic_write_text(SOURCE_MODELS_DIR / f"{stem}.urdf", shipped_text(stem))
            print(f"wrote {path}", file=sys.stderr)
    except BadInput as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
