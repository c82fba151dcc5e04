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
"""

from __future__ import annotations

import numpy as np

from planar_biped.errors import BadInput, GaitFileError
from planar_biped.gait import Gait
from planar_biped.hzd.orbits import RunningOrbit, orbit_from_parameters
from planar_biped.hzd.phase import phase_weights
from planar_biped.model.robot import Robot
from planar_biped.sim.controller import FlightConstraints, PDGains, StanceConstraints
from planar_biped.validate.model import MujocoBiped

ACTUATION = np.vstack([np.zeros((3, 4)), np.eye(4)])  # S (7x4): joint torques -> forces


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
