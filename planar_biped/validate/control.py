"""The paper's controller (eqs. 1, 3) computed from MuJoCo's own dynamics of a nominal model.

The virtual constraints are the gait file's (h_d(alpha, s), :mod:`planar_biped.sim.controller`);
the dynamics they are linearized with are MuJoCo's: M(q), bias forces C v + g, the foot
Jacobian J and J-dot v of a *nominal* :class:`~planar_biped.validate.model.MujocoBiped` kept
apart from the plant, so that a plant error (mass, delay, push) is not known to the controller.
Stance pins the stance foot (the KKT system ``[M -J^T; J 0] [a; F] = [S u - h; -J-dot v]``,
F the ground force on the foot [N], world x and z); flight is ``M a + h = S u``. Then

    u = (H A)^-1 (v_cmd - H a0 - b),    v_cmd = -K_p y - K_d y_dot,

exactly as :func:`planar_biped.sim.controller.stance_control` does on Pinocchio. The file's
constraints are written for leg 0 on the ground; with leg 1 on the ground the state is
relabelled (the leg-swap matrix P, an involution) and the torques mapped back.

Delay compensation (a variant, not the paper's): when the plant gets each torque ``delay``
seconds after it is computed, :meth:`NominalController.predict` runs the nominal model
forward over the delay under the torques already sent, and the torque is computed at that
predicted state, the state the plant will be in when it applies it.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from planar_biped.errors import BadInput, GaitFileError
from planar_biped.gait import Gait
from planar_biped.hzd.orbits import RunningOrbit, orbit_from_parameters
from planar_biped.hzd.phase import phase_weights
from planar_biped.model.robot import Robot
from planar_biped.sim.controller import FlightConstraints, PDGains, StanceConstraints
from planar_biped.validate.model import MujocoBiped

ACTUATION = np.vstack([np.zeros((3, 4)), np.eye(4)])  # S (7x4): joint torques -> forces
PREDICTION_STEP = 2e-3  # [s] the longest substep of the delay compensation's prediction


def kkt_affine(
    M: np.ndarray, h: np.ndarray, J: np.ndarray, drift: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pinned-foot dynamics as affine maps of u: a = a0 + A u, F = F0 + B u [N]."""
    kkt = np.zeros((9, 9))
    kkt[:7, :7] = M
    kkt[:7, 7:] = -J.T
    kkt[7:, :7] = J
    rhs = np.zeros((9, 5))
    rhs[:7, 0] = -h
    rhs[7:, 0] = -drift
    rhs[:7, 1:] = ACTUATION
    sol = np.linalg.solve(kkt, rhs)
    return sol[:7, 0], sol[:7, 1:], sol[7:, 0], sol[7:, 1:]


class NominalController:
    """Input-output linearizing control of the gait's virtual constraints on MuJoCo's
    nominal model. Torques u (4,) [N m] in the joint order of ``robot.joint_names``."""

    def __init__(
        self, nominal: MujocoBiped, gait: Gait, robot: Robot, gains: PDGains | None = None
    ) -> None:
        try:
            orbit = orbit_from_parameters(gait.gait, gait.parameters)
        except GaitFileError as exc:
            raise BadInput(f"gait parameters incomplete for validation: {exc}") from None
        c = np.zeros(7)
        c[2] = 1.0
        c[3:] = phase_weights(robot)
        self.stance_constraints = StanceConstraints(
            alpha=orbit.alpha, theta_plus=orbit.theta_plus, theta_minus=orbit.theta_minus, c=c
        )
        self.flight_constraints = None
        if isinstance(orbit, RunningOrbit):
            self.flight_constraints = FlightConstraints(orbit.alpha_flight, orbit.flight_duration)
        self.nominal = nominal
        self.gains = gains or PDGains.critically_damped()
        self._swap = (np.eye(7), robot.swap_matrix)

    def relabel(self, x: np.ndarray, leg: int) -> np.ndarray:
        """q or v with ``leg`` playing leg 0 (the stance leg of the file's constraints)."""
        return self._swap[leg] @ x

    def phase(self, q: np.ndarray, leg: int) -> float:
        """Stance phase s (0 after touchdown, 1 at theta-) with ``leg`` on the ground."""
        return self.stance_constraints.phase(self.relabel(q, leg))

    def _torque(self, y, y_dot, H, b, a0, A) -> np.ndarray:
        v_cmd = -self.gains.kp * y - self.gains.kd * y_dot
        return np.linalg.solve(H @ A, v_cmd - H @ a0 - b)

    def stance(
        self, q: np.ndarray, v: np.ndarray, leg: int
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """(u (4,) [N m], predicted ground force F (2,) [N] on ``leg``'s foot, max |y| [rad])
        with ``leg``'s foot pinned."""
        P = self._swap[leg]
        nom = self.nominal
        nom.update(q, v)
        M = P @ nom.mass_matrix() @ P
        h = P @ nom.bias()
        J = nom.foot_jacobian(leg) @ P
        a0, A, F0, B = kkt_affine(M, h, J, nom.foot_drift(leg))
        y, y_dot, H, b = self.stance_constraints.output_terms(P @ q, P @ v)
        u_relabelled = self._torque(y, y_dot, H, b, a0, A)
        return P[3:, 3:] @ u_relabelled, F0 + B @ u_relabelled, float(np.abs(y).max())

    def flight(self, q: np.ndarray, v: np.ndarray, leg: int, t: float) -> tuple[np.ndarray, float]:
        """(u (4,) [N m], max |y| [rad]) in flight, t [s] since lift-off of ``leg``."""
        P = self._swap[leg]
        nom = self.nominal
        nom.update(q, v)
        M = P @ nom.mass_matrix() @ P
        h = P @ nom.bias()
        sol = np.linalg.solve(M, np.column_stack([-h, ACTUATION]))
        y, y_dot, H, b = self.flight_constraints.output_terms(P @ q, P @ v, t)
        u_relabelled = self._torque(y, y_dot, H, b, sol[:, 0], sol[:, 1:])
        return P[3:, 3:] @ u_relabelled, float(np.abs(y).max())

    # ---- delay compensation --------------------------------------------------------------
    def acceleration(
        self, q: np.ndarray, v: np.ndarray, leg: int, u: np.ndarray, flight: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """(a (7,) [m/s^2, rad/s^2], F (2,) [N] on ``leg``'s foot, zero in flight) of the
        nominal model under torques u (4,) [N m], stance foot pinned unless ``flight``."""
        nom = self.nominal
        nom.update(q, v)
        M, h = nom.mass_matrix(), nom.bias()
        if flight:
            return np.linalg.solve(M, ACTUATION @ u - h), np.zeros(2)
        a0, A, F0, B = kkt_affine(M, h, nom.foot_jacobian(leg), nom.foot_drift(leg))
        return a0 + A @ u, F0 + B @ u

    def impact(self, q: np.ndarray, v: np.ndarray, leg: int) -> np.ndarray:
        """v after a rigid inelastic impact of ``leg``'s foot on the nominal model,
        M (v+ - v) = J^T Lambda, J v+ = 0 (the identity once the foot is at rest)."""
        nom = self.nominal
        nom.update(q, v)
        M, J = nom.mass_matrix(), nom.foot_jacobian(leg)
        MiJt = np.linalg.solve(M, J.T)
        return v - MiJt @ np.linalg.solve(J @ MiJt, J @ v)

    def predict(
        self,
        q: np.ndarray,
        v: np.ndarray,
        leg: int,
        flight_t: float | None,
        queued: np.ndarray,
        dt: float,
        *,
        running: bool,
        substep: float = PREDICTION_STEP,
    ) -> tuple[np.ndarray, np.ndarray, int, float | None, np.ndarray]:
        """The hybrid state one delay ahead, and the ground force now.

        The nominal model runs from (q, v) under the ``queued`` torques (n x 4, one per time
        step ``dt`` [s]: what the plant still gets before a torque computed now), in
        substeps of at most ``substep`` [s] (semi-implicit Euler), with the events of the
        loop: a touchdown (the swing foot at z <= 0, past mid-stance or in flight) is a rigid
        impact (:meth:`impact`) and swaps the stance leg; a running lift-off (F_z <= 0 past
        mid-stance) starts the flight. Stance starts from the rigid impact's velocity (just
        after a touchdown the plant's soft impact is still under way). Returns (q, v, stance
        leg, t since lift-off [s] or None in stance) ahead, and F (2,) [N] on the stance foot
        at (q, v) under the torque applied now (``queued[0]``)."""
        n = len(queued)
        edges = np.linspace(0, n, max(1, math.ceil(n * dt / substep)) + 1).round().astype(int)
        q, v = q.copy(), v.copy()
        if flight_t is None:
            v = self.impact(q, v, leg)
        force = None
        for i0, i1 in itertools.pairwise(edges):
            if i1 <= i0:
                continue
            h = (i1 - i0) * dt
            a, F = self.acceleration(q, v, leg, queued[i0:i1].mean(axis=0), flight_t is not None)
            if force is None:
                force = F
            elif running and flight_t is None and F[1] <= 0.0 and self.phase(q, leg) > 0.5:
                flight_t = 0.0
                a, _ = self.acceleration(q, v, leg, queued[i0:i1].mean(axis=0), True)
            v = v + h * a
            q = q + h * v
            flight_t = None if flight_t is None else flight_t + h
            self.nominal.kinematics(q)
            ended = flight_t is not None if running else self.phase(q, leg) > 0.5
            if ended and self.nominal.foot_position(1 - leg)[1] <= 0.0:
                leg, flight_t = 1 - leg, None
                v = self.impact(q, v, leg)
        return q, v, leg, flight_t, np.zeros(2) if force is None else force
