"""Validate a gait in MuJoCo: :func:`validate_gait` and the contact-stiffness :func:`converge`.

A gait file is rebuilt in MuJoCo from its own URDF text (:mod:`.model`), checked against
Pinocchio (:mod:`.check`), and run in closed loop with the paper's controller on MuJoCo's
nominal dynamics (:mod:`.control`, :mod:`.run`) from the file's post-impact state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from planar_biped.errors import BadInput
from planar_biped.gait import Gait, robot_of
from planar_biped.model.robot import Robot
from planar_biped.sim.controller import PDGains
from planar_biped.validate.check import check_model
from planar_biped.validate.control import NominalController
from planar_biped.validate.model import ContactSettings, build_biped, root_link
from planar_biped.validate.report import ValidationReport
from planar_biped.validate.run import MujocoLoop, Push

DEFAULT_EPSILON = 0.05  # [s] the PD's time constant (K_p = 1/eps^2, K_d = 2/eps)
MAX_STEPS = 10_000  # a stated bound on --steps
STIFF = ContactSettings(timestep=5e-5, solref=1.25e-4)  # 4x finer and stiffer: --converge


def _urdf_text(gait: Gait, robot: Robot) -> str:
    text = gait.robot.get("urdf_text")
    return text if text else robot.urdf_path.read_text(encoding="utf-8")


def _check_options(
    steps: int, contact: ContactSettings, delay: float, epsilon: float, noise: tuple
) -> None:
    if not 1 <= steps <= MAX_STEPS:
        raise BadInput(f"--steps must be between 1 and {MAX_STEPS}, got {steps}")
    if not contact.timestep > 0 or not contact.solref >= 2 * contact.timestep:
        raise BadInput(
            f"contact: timestep {contact.timestep:g} s must be > 0 and solref "
            f"{contact.solref:g} s at least twice it (MuJoCo's stability rule)"
        )
    if not delay >= 0:
        raise BadInput(f"--delay must be >= 0 s, got {delay:g}")
    if not epsilon > 0:
        raise BadInput(f"--epsilon must be > 0 s, got {epsilon:g}")
    if len(noise) != 2 or not all(0 <= x < math.inf for x in noise):
        raise BadInput(f"--noise must be two standard deviations >= 0, got {noise}")
    imp = tuple(contact.solimp)
    if len(imp) != 5 or not (0 < imp[0] < 1 and 0 < imp[1] < 1 and 0 < imp[2] < math.inf):
        raise BadInput(
            f"--solimp must be 5 numbers d0,d_width,width,midpoint,power with d0 and d_width "
            f"in (0, 1) and width > 0 [m], got {','.join(f'{x:g}' for x in imp)}"
        )


def validate_gait(
    gait: Gait,
    *,
    steps: int = 20,
    contact: ContactSettings | None = None,
    delay: float = 0.0,
    compensate: bool = False,
    push: Push | None = None,
    mass_scale: float = 1.0,
    segment_mass: dict[str, float] | None = None,
    noise: tuple[float, float] = (0.0, 0.0),
    epsilon: float = DEFAULT_EPSILON,
    robot: Robot | None = None,
    trace: bool = False,
    seed: int = 0,
) -> ValidationReport:
    """Run ``gait`` in MuJoCo for ``steps`` steps and report against the file.

    ``contact``: timestep [s], solref (contact time constant [s], damping ratio), solimp
    (default :class:`ContactSettings`: 2e-4 s, solref 5e-4 s, which put the 2 m/s gaits'
    period within 1 % of the file's); mu is the gait's. Plant errors:
    ``delay`` [s] on the torques (``compensate``: the controller predicts the state one
    delay ahead on its nominal model and computes the torque there), ``push`` (impulse at
    mid-stance of a step),
    ``mass_scale`` on the URDF's root link (trunk) mass and inertia, ``segment_mass`` other
    links' factors by name, ``noise`` the standard deviations of Gaussian sensor noise on
    q [m, rad] and v [m/s, rad/s] (seeded by ``seed``). ``epsilon`` [s] the controller's
    time constant. Raises
    :class:`~planar_biped.validate.engine.MujocoMissing` without mujoco and
    :class:`~planar_biped.validate.engine.ModelMismatch` if the nominal model disagrees with
    Pinocchio.
    """
    contact = contact or ContactSettings()
    contact = replace(contact, mu=gait.mu if contact.mu is None else contact.mu)
    _check_options(steps, contact, delay, epsilon, tuple(noise))
    robot = robot or robot_of(gait)
    text = _urdf_text(gait, robot)
    nominal = build_biped(text, robot, contact)
    checked = check_model(nominal, robot, gait)
    scales = dict(segment_mass or {})
    if mass_scale != 1.0:
        trunk = root_link(text)
        scales[trunk] = scales.get(trunk, 1.0) * mass_scale
    plant = build_biped(text, robot, contact, mass_scale=scales)
    controller = NominalController(nominal, gait, robot, PDGains.critically_damped(epsilon))
    loop = MujocoLoop(
        plant,
        controller,
        running=gait.gait == "running",
        nominal_duration=float(gait.metrics["step_duration"]),
        c_P=gait.c_P,
        delay=delay,
        push=push,
        noise=noise,
        seed=seed,
        compensate=compensate,
        trace_every=max(1, round(1e-3 / contact.timestep)) if trace else 0,
    )
    q0, v0 = np.array(gait.trajectory.q[0]), np.array(gait.trajectory.v[0])
    q0[0] -= robot.foot_position(q0, 0)[0]  # the stance foot at x = 0
    results, failure = loop.run(q0, v0, steps)
    return ValidationReport(
        gait=gait.gait,
        requested=steps,
        steps=results,
        failure=failure,
        file=_file_figures(gait, robot),
        settings={
            "contact": contact.to_dict(),
            "delay": delay,
            "compensate": compensate,
            "push": None if push is None else vars(push),
            "mass_scale": scales,
            "noise": list(noise),
            "epsilon": epsilon,
        },
        model_check=checked.to_dict(),
        trace=loop.trace,
    )


def _file_figures(gait: Gait, robot: Robot) -> dict[str, float]:
    m = gait.metrics
    return {
        "speed": float(m["step_length"] / m["step_duration"]),
        "period": float(m["step_duration"]),
        "cot": float(m["cot"]),
        "mu": float(gait.mu),
        "u_max": float(m["u_max"]),
        "flight_duration": float(m["flight_duration"]),
        "effort_limit": float(np.min(robot.effort_limits)),
    }


@dataclass(frozen=True)
class ConvergenceReport:
    """The same gait at the default and at a stiffer contact: each report and the change
    of mean speed, period and cot between them (relative, stiff - default)."""

    default: ValidationReport
    stiff: ValidationReport

    def change(self) -> dict[str, float]:
        a, b = self.default.deviations(), self.stiff.deviations()
        return {k: (1 + b[k]) / (1 + a[k]) - 1 for k in a}

    def summary(self) -> str:
        c = self.change()
        d, s = self.default.settings["contact"], self.stiff.settings["contact"]
        return (
            f"contact convergence ({d['timestep']:g} s, solref {d['solref'][0]:g} s) -> "
            f"({s['timestep']:g} s, solref {s['solref'][0]:g} s): speed "
            f"{100 * c['speed']:+.2f} %, period {100 * c['period']:+.2f} %, cot "
            f"{100 * c['cot']:+.2f} %"
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "default": self.default.to_dict(),
            "stiff": self.stiff.to_dict(),
            "change": self.change(),
        }


def converge(
    gait: Gait,
    *,
    steps: int = 20,
    default: ContactSettings | None = None,
    stiff: ContactSettings = STIFF,
    **options: Any,
) -> ConvergenceReport:
    """:func:`validate_gait` at ``default`` (2e-4 s, solref 5e-4 s) and at ``stiff``
    (5e-5 s, solref 1.25e-4 s), with the same other ``options``."""
    default = default or ContactSettings()
    a = validate_gait(gait, steps=steps, contact=default, **options)
    b = validate_gait(gait, steps=steps, contact=stiff, **options)
    return ConvergenceReport(default=a, stiff=b)
