"""Every number of the gait problems defined once: options' defaults and the NLP's bounds.

The physical reasoning behind each is in ``docs/physics.md``. Units in brackets.
"""

from __future__ import annotations

from dataclasses import dataclass

# ---- options (every command and function takes these as keywords) ----------------------
# c_P [W/(N m)^2]: the motor copper-loss coefficient R / (k_t n)^2 (c_P protocol, README).
# Calibrated to Table 1, walking cot at 2 m/s: the c_P at which the 80 kg model's optimal walk
# at 2 m/s costs the paper's 0.1421 (`planar-biped calibrate`: c_P 2.081e-3 gives 0.14216).
# Everything else (running, the transition, the other Table 1 entries) is a prediction.
DEFAULT_C_P = 2.081e-3
DEFAULT_MU = 0.8  # friction coefficient of the ground
DEFAULT_DEGREE = 6  # Bézier degree of the stance virtual constraints
DEFAULT_NODES = 30  # Gauss-Legendre nodes of the stance quadrature
FLIGHT_DEGREE = 3  # Bézier degree of the joints in flight (running)
FLIGHT_NODES = 12  # Gauss-Legendre nodes of the flight quadrature
MIN_DEGREE = 4  # lowest stance degree (a transition fixes alpha_0, alpha_1, alpha_M-1, alpha_M)
MIN_FLIGHT_DEGREE = 2  # lowest flight degree: its first two points continue the stance
DEFAULT_ROBOT = "human_five_link"
SWEEP_STARTS = 1  # seeded initial guesses per sweep point besides the two continuations through it
# IPOPT iterations a random start gets: one still unconverged then counts as a start that did
# not converge (converging random starts of the human took 33-330 iterations, 95 % under 230;
# a failing one used to run all 1000, at 20-70 ms each where the Hessian is indefinite)
RANDOM_START_ITERATIONS = 250

# ---- constraints of the gait NLPs (walking and running alike) ---------------------------
# The guards below the clearance are the human's values; a robot of another size gets them
# Froude-scaled (model.scales); the clearance and the shortest flight are physical settings.
SWING_CLEARANCE = 0.02  # [m] swing-foot clearance at mid-step (profile: gaits.stance.clearance)
MIN_IMPULSE = 1e-3  # [N s per kg] normal touchdown impulse per unit of robot mass
MIN_LIFTOFF_SPEED = 0.01  # [m/s] upward speed of the released foot just after a walking impact
MIN_THETA_DOT = 0.2  # [rad/s] lower bound of theta_dot along the stance (monotonic phase)
MIN_THETA_DOT_PLUS = 0.05  # [rad/s] theta_dot just after a running touchdown
MIN_MOMENTUM_PLUS = 0.01  # [m^2/s] angular momentum per unit mass just after a running touchdown
MIN_FLIGHT = 0.005  # [s] shortest flight phase the running optimizer may choose
LONGEST_FLIGHT = 0.6  # [s] longest flight phase (human, Froude-scaled)
MIN_LIFT_OFF_RATE = 0.3  # [rad/s] bounds of theta_dot at a running lift-off (human, scaled)
MAX_LIFT_OFF_RATE = 30.0  # [rad/s]
STANCE_SWEEP = 1.2  # [rad] largest |theta -+ - theta of the standing pose| of a stance
MIN_WALK_SWEEP = 0.02  # [rad] smallest theta- - theta of the standing pose of a walking step
MIN_STEP = 0.05  # [m] shortest step
MIN_DELTA_GAP = 1e-3  # 1 - delta^2 at least this in walking: (L-)^2 (1 - delta^2) has no pole

# ---- scales -------------------------------------------------------------------------------
HUMAN_LEG_LENGTH = 0.954  # [m] hip height of the 80 kg / 1.8 m model (Froude scaling of guesses)
HUMAN_MASS = 80.0  # [kg] of the same model: the NLPs' reference units (model.scales)
ANCHOR_SPEED = {"walking": 1.2, "running": 2.0}  # [m/s] where the default guesses converge
MAX_CONTINUATION = 1.5  # [m/s] farthest a failed cold start is reached by continuation (human)
CONTINUATION_STEP = 0.2  # [m/s] largest speed step of that continuation (human, Froude-scaled)


@dataclass(frozen=True)
class ProblemSettings:
    """The discretization and design bounds of a gait NLP (hashable: a cache key).

    ``degree`` and ``nodes``: stance Bézier degree (at least MIN_DEGREE) and Gauss-Legendre
    nodes; ``clearance`` [m]: the swing foot's clearance at mid-step; ``min_flight`` [s]: the
    shortest flight; ``flight_degree``: the Bézier degree of the joints in flight (at least
    MIN_FLIGHT_DEGREE; running only, recorded in running gait files' parameters).
    ``max_torque_rate`` [N m/s]: a bound on |du/dt| of every joint within each phase (an
    actuator's slew rate; None: unbounded, the paper's problem; jumps at the impacts and at
    lift-off are events, not bounded). ``braking_cost`` k >= 0: the cost integrand is
    max(P, 0) + k max(-P, 0), P = c_P u^2 + u qdot per joint (eq. 6 is k = 0; k = 1 charges
    |P|, braking as dear as driving). ``max_eigenvalue`` Lambda in (0, 1): walking's
    delta^2 <= Lambda, delta^2 being the eigenvalue of the restricted (zero-dynamics)
    Poincaré map (Westervelt et al. 2007, Thm. 5.5), a bound on how slowly the orbit
    recovers from a perturbation of its speed (None: unbounded, the paper's problem; walking
    only). The fields keep their order (positional callers).
    """

    degree: int = DEFAULT_DEGREE
    nodes: int = DEFAULT_NODES
    clearance: float = SWING_CLEARANCE
    min_flight: float = MIN_FLIGHT
    flight_degree: int = FLIGHT_DEGREE
    max_torque_rate: float | None = None
    braking_cost: float = 0.0
    max_eigenvalue: float | None = None


DEFAULT_SETTINGS = ProblemSettings()
