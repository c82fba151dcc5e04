"""The walk-run transition NLP: one or two steps between two orbits (issue 17).

Walk -> run (``walk_to_run``): each transition step is a running step of the same HZD
machinery as :mod:`planar_biped.gaits.running` (a stance of Bézier virtual constraints of the
stance degree, the paper's 6, ending at lift-off, F = 0, then a flight of the flight degree,
the paper's 3, and a touchdown impact). The first stance
starts at the walking orbit's post-impact state: its configuration fixes alpha_0 and theta+,
its velocity direction fixes alpha_1 by HZD invariance (Westervelt et al. 2007, Thm. 6.2),

    alpha_1 = alpha_0 + (theta- - theta+) / M * dq_b/dtheta(+),

and L+ is the walking orbit's delta L-. Between transition steps the touchdown impact and the
leg relabelling give the next stance's alpha_0, theta+, alpha_1 and L+ as in running. The last
flight ends in the running orbit's touchdown state: alpha_f3 and alpha_f2 are fixed by the
running orbit's touchdown joints and joint rates (alpha_f,Mf-1 = alpha_f,Mf - T_f / Mf dq_b/dt;
at flight degree 2 that point is also the lift-off's alpha_f1: an equality), and
the pitch, the base velocity and the pitch rate are equality constraints, so after the impact
the next stance is exactly on the running orbit (x, the distance travelled, is free).

Run -> walk (``run_to_walk``): each step is a walking step (a stance ending in the swing foot's
touchdown, an impact releasing the stance foot); the first starts at the running orbit's
post-touchdown state, the last ends in the walking orbit's pre-impact state: theta- and
alpha_M are the walking orbit's, alpha_{M-1} = alpha_M - span / M dq_b/dtheta(-) its end
velocity direction, and L- = L-_walking an equality constraint.

Along each stance the zero dynamics give (L-)^2 = (L+)^2 + 2 int kappa2 / kappa1 dtheta (the
corrected eq. 5, DESIGN.md). The constraints are the periodic gaits' (ground force, friction,
swing clearance, impulse and its friction, lift-off, knees, theta_dot > 0). The cost is the
electric energy of all transition steps (eq. 6 integrand, exact through slacks) divided by
m g times the distance they cover, comparable with the periodic gaits' cot.

As in the gaits' NLPs, each stance's nodes and ends and each flight's nodes are the periodic
gaits' compiled kernels (:mod:`planar_biped.nlp.kernel_form`; their inputs linear in the
variables, so a stance's start, its second Bézier points and the points fixed by the target
orbit are lifted), and an impact between two steps is running's touchdown kernel (pitch and
velocity lifted). The boundary states are :class:`~planar_biped.gaits.transition_boundary.
Boundary`.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planar_biped.defaults import (
    DEFAULT_DEGREE,
    DEFAULT_NODES,
    FLIGHT_DEGREE,
    FLIGHT_NODES,
    LONGEST_FLIGHT,
    MIN_DEGREE,
    MIN_FLIGHT,
    MIN_FLIGHT_DEGREE,
    MIN_LIFTOFF_SPEED,
    MIN_STEP,
    MIN_THETA_DOT_PLUS,
    STANCE_SWEEP,
    SWING_CLEARANCE,
)
from planar_biped.gait import Gait
from planar_biped.gaits.flight import flight_kernel, flight_terms
from planar_biped.gaits.limits import constrain_knees, knee_bounds
from planar_biped.gaits.problem import FLIGHT_FIT_SAMPLES, refit
from planar_biped.gaits.stance import (
    end_kernel,
    stance_end,
    stance_kernel,
    stance_nodes,
    stance_terms,
)
from planar_biped.gaits.touchdown import (
    constrain_impulse,
    constrain_positive_momentum,
    impact_of,
    touchdown,
    touchdown_kernel,
)
from planar_biped.gaits.transition_boundary import Boundary
from planar_biped.hzd.quadrature import gauss_legendre
from planar_biped.hzd.zero_dynamics import FlightZeroDynamics, StanceZeroDynamics
from planar_biped.model.functions import RobotFunctions, named
from planar_biped.model.robot import Robot
from planar_biped.model.scales import Scales, characteristic_momentum
from planar_biped.nlp.compiled import load_kernels
from planar_biped.nlp.program import NLP, Solution

DIRECTIONS = ("walk_to_run", "run_to_walk")
# Gauss nodes of a transition stance: more than the periodic gaits' 30, since a transition
# stance can carry a double-humped normal force whose friction cone, enforced at the nodes,
# must hold between them too (the dense check); 30 nodes left a 0.004 m g violation at 2 m/s.
NODES = 48
COARSE_NODES = DEFAULT_NODES  # the periodic gaits' quadrature: a failed solve's second try
MIN_SPAN = 0.05  # [rad] shortest stance sweep theta- - theta+ of a transition step
STEP_KIND = {"walk_to_run": "running", "run_to_walk": "walking"}
MIN_L2_MINUS = 1e-4  # [1/s^2] (L-)^2 / (m l_thigh^2)^2 at least this at a stance's end


def _vector(nlp: NLP, name: str, size: int) -> ca.SX:
    return ca.vertcat(*[nlp.parameter(f"{name}[{i}]") for i in range(size)])


class TransitionProblem:
    """The transition NLP of one robot, direction and number of steps (1 or 2)."""

    def __init__(
        self,
        robot: Robot,
        direction: str,
        steps: int = 1,
        *,
        degree: int = DEFAULT_DEGREE,
        nodes: int = NODES,
        flight_degree: int = FLIGHT_DEGREE,
        flight_nodes: int = FLIGHT_NODES,
        functions: RobotFunctions | None = None,
    ) -> None:
        if direction not in DIRECTIONS or steps not in (1, 2):
            raise ValueError(
                f"direction in {DIRECTIONS} and steps 1 or 2, got {direction}, {steps}"
            )
        if degree < MIN_DEGREE or flight_degree < MIN_FLIGHT_DEGREE:
            raise ValueError(
                f"stance degree at least {MIN_DEGREE} and flight degree at least "
                f"{MIN_FLIGHT_DEGREE}, got {degree}, {flight_degree}"
            )
        self.robot, self.direction, self.steps = robot, direction, steps
        self.kind = STEP_KIND[direction]
        self.degree, self.flight_degree = degree, flight_degree
        self.functions = functions or RobotFunctions(robot)
        self.zd = StanceZeroDynamics(self.functions, degree)
        self.fz = FlightZeroDynamics(self.functions, flight_degree)
        self.quadrature = gauss_legendre(nodes)
        self.flight_quadrature = gauss_legendre(flight_nodes)
        # the stances, flights and impacts between steps as the gaits' compiled kernels
        self.kernel = stance_kernel(self.zd)
        self.end_kernel = end_kernel(self.zd)
        self.flight_kernel = flight_kernel(self.fz)
        self.touchdown_kernel = touchdown_kernel(self.functions, self.zd)
        self.swing_clearance = SWING_CLEARANCE
        self.min_flight = MIN_FLIGHT
        self._build()

    # ---- the phases ----------------------------------------------------------------------
    def _stance(self, nlp: NLP, k: int, start: tuple, last: bool, par: dict) -> dict:
        """Stance of step k from start = (alpha_0, theta+, dq_b/dtheta(+), L+^2): the kernels'
        inputs linear in the variables, so its start (a parameter or the previous impact's
        result) and the points it fixes are lifted."""
        robot, zd, M = self.robot, self.zd, self.degree
        alpha_0, th_p, direction, L2_plus = start
        alpha_0, th_p = nlp.lift(f"{k}.alpha_0", alpha_0), nlp.lift(f"{k}.theta_plus", th_p)
        if last and self.kind == "walking":  # the walking orbit's pre-impact state
            th_m = nlp.lift(f"{k}.theta_minus", par["theta_minus"])
            A = nlp.variable(f"{k}.alpha", 4, M - 3, *knee_bounds(robot, M - 3))
            alpha_prev = par["alpha_end"] - (th_m - th_p) / M * par["direction_end"]
            constrain_knees(nlp, robot, alpha_prev)
            fixed = nlp.lift(f"{k}.alpha_end", ca.horzcat(alpha_prev, par["alpha_end"]))
            A = ca.horzcat(A, fixed)
        else:
            A = nlp.variable(f"{k}.alpha", 4, M - 1, *knee_bounds(robot, M - 1))
            th_m = nlp.variable(f"{k}.theta_minus", 1, 1, -STANCE_SWEEP, STANCE_SWEEP)
        span = th_m - th_p
        nlp.constrain("theta- > theta+", span, MIN_SPAN)
        alpha_1 = nlp.lift(f"{k}.alpha_1", alpha_0 + span / M * direction)  # HZD invariance
        constrain_knees(nlp, robot, alpha_1)
        alpha = ca.horzcat(alpha_0, alpha_1, A)
        energy = Scales.of(robot).energy
        sigma = nlp.variable(f"{k}.slack", 4, self.quadrature.size, 0.0, np.inf, scale=energy)
        where = {"alpha": alpha, "th_p": th_p, "th_m": th_m}
        physics = {"mu": par["mu"], "lift_off": self.kind == "running"}
        ends = [(s, stance_end(nlp, self.end_kernel, alpha, th_p, th_m, s)) for s in (0.0, 1.0)]
        nodes = stance_nodes(
            nlp, zd, self.kernel, self.quadrature, sigma, **where, c_P=par["c_P"],
            mu=par["mu"], height=self.swing_clearance, prefix=f"{k}.",
        )  # fmt: skip
        stance = stance_terms(nlp, zd, self.quadrature, nodes, L2_plus, sigma, ends=ends, **physics)
        end = ends[1][1]
        L2_minus = L2_plus + 2 * nodes.integral
        scale = (robot.mass * robot.segment_lengths()[0][0] ** 2) ** 2  # [kg m^2]^2
        nlp.constrain("L- > 0 at the end of stance", L2_minus / scale, MIN_L2_MINUS)
        L_minus = ca.sqrt(ca.fmax(L2_minus, 1e-12))
        theta_dot = end["kappa1"] * L_minus
        if last and self.kind == "walking":
            nlp.constrain(
                "L- = the walking orbit's", (L2_minus - par["L_minus"] ** 2) / scale, 0, 0
            )
        return {
            "alpha": alpha,
            "theta_plus": th_p,
            "theta_minus": th_m,
            "L_plus": ca.sqrt(ca.fmax(L2_plus, 0)),
            "L_minus": L_minus,
            "q_end": end["q"],
            "v_end": end["v_dir"] * theta_dot,
            "theta_dot_minus": theta_dot,
            "swing": end["swing_foot"],
            "work": stance.work,
            "stance_energy_rate": stance.energy_rate,
            "stance_duration": stance.duration,
        }

    def _flight_points(self, nlp: NLP, k: int, stance: dict, last: bool, par: dict, T_f):
        """The flight's Bézier points (4 x (Mf + 1)) of step k: the first two continue the
        stance in position and velocity (alpha_f1 lifted); the last flight's last two are the
        running orbit's touchdown joints and joint rates (at flight degree 2 its second point
        is both: an equality)."""
        robot, Mf = self.robot, self.flight_degree
        if last:  # the running orbit's touchdown joints and joint rates
            free = max(Mf - 3, 0)
            Af = nlp.variable(f"{k}.alpha_flight", 4, free, *knee_bounds(robot, free))
            prev = par["alpha_end"] - T_f / Mf * par["direction_end"]
            constrain_knees(nlp, robot, prev)
            fixed = ca.horzcat(prev, par["alpha_end"]) if Mf >= 3 else par["alpha_end"]
            Af = ca.horzcat(Af, nlp.lift(f"{k}.alpha_flight_end", fixed))
        else:
            Af = nlp.variable(f"{k}.alpha_flight", 4, Mf - 1, *knee_bounds(robot, Mf - 1))
        joints = stance["alpha"][:, -1]  # = q_lo[3:], the stance's last Bézier points
        v_lo = stance["v_end"]
        alpha_f1 = nlp.lift(f"{k}.alpha_flight_1", joints + T_f / Mf * v_lo[3:])
        if last and Mf < 3:
            nlp.constrain("flight's second point = the running orbit's", alpha_f1 - prev, 0, 0)
        return ca.horzcat(joints, alpha_f1, Af)

    def _flight(self, nlp: NLP, k: int, stance: dict, last: bool, par: dict) -> dict:
        """Flight of step k from the lift-off state of its ``stance`` (running steps)."""
        robot, fn = self.robot, self.functions
        units = Scales.of(robot)
        q_lo, v_lo = stance["q_end"], stance["v_end"]
        T_f = nlp.variable(
            f"{k}.flight_duration", 1, 1, MIN_FLIGHT, LONGEST_FLIGHT * units.time, scale=units.time
        )
        alpha_f = self._flight_points(nlp, k, stance, last, par, T_f)
        constrain_knees(nlp, robot, alpha_f[:, 1])
        com_lo = named(fn.kinematics, q_lo)["com"]
        vcom_lo, L_com = fn.centroidal(q_lo, v_lo)
        L_com = nlp.lift(f"{k}.L_com", L_com, scale=characteristic_momentum(robot))
        nodes = self.flight_quadrature.size
        sigma = nlp.variable(f"{k}.slack_flight", 4, nodes, 0.0, np.inf, scale=units.energy)
        where = {"alpha_f": alpha_f, "T_f": T_f, "q_lo": q_lo, "com_lo": com_lo,
                 "vcom_lo": vcom_lo, "L_com": L_com, "c_P": par["c_P"]}  # fmt: skip
        Qf = self.flight_quadrature
        flight = flight_terms(nlp, self.fz, self.flight_kernel, Qf, sigma, **where)
        q_td, v_td = flight.q_touchdown, flight.v_touchdown
        if last:
            nlp.constrain(
                "touchdown pitch = the running orbit's", q_td[2] - par["theta_minus"], 0, 0
            )
            nlp.constrain(
                "touchdown base velocity = the running orbit's",
                v_td[:3] - par["base_velocity"],
                0.0,
                0.0,
            )
        return {
            "alpha_flight": alpha_f,
            "flight_duration": T_f,
            "L_com": L_com,
            "q_end": q_td,
            "v_end": v_td,
            "swing": flight.foot1_touchdown,
            "flight_work": flight.work,
            "flight_energy_rate": flight.energy_rate,
        }

    def _impact(self, nlp: NLP, k: int, step: dict, par: dict) -> tuple:
        """Touchdown of foot 1 at the end of step k (running's touchdown kernel) and
        relabelling: the next stance's start (HZD invariance)."""
        c_b = ca.DM(self.zd.c_b)
        units = Scales.of(self.robot)  # rows in the robot's units (model.scales)
        q, v = step["q_end"], step["v_end"]
        # the joints at touchdown: the last Bézier points of the flight or of the stance
        joints = step["alpha_flight" if self.kind == "running" else "alpha"][:, -1]
        impact, pitch = touchdown(nlp, self.touchdown_kernel, q, v, joints, units, f"{k}.")
        post, L_plus = impact_of(impact), impact["momentum"]
        constrain_impulse(nlp, post.impulse, par["mu"], self.robot, units.speed)
        if self.kind == "walking":
            nlp.constrain(
                "released foot lifts off [m/s]",
                post.released_foot_velocity[1],
                MIN_LIFTOFF_SPEED * units.speed,
                scale=units.speed,
            )
        rate = units.rate
        nlp.constrain("theta_dot+ > 0", post.theta_dot, MIN_THETA_DOT_PLUS * rate, scale=rate)
        alpha_0 = ca.DM(self.zd.swap_joints()) @ joints
        constrain_positive_momentum(nlp, self.robot, L_plus)
        direction = post.joint_rates / post.theta_dot  # dq_b/dtheta after the impact
        return alpha_0, pitch + ca.dot(c_b, alpha_0), direction, L_plus**2

    # ---- the whole problem -----------------------------------------------------------------
    def _build(self) -> None:
        nlp = NLP(kernel_loader=load_kernels)
        par = {name: nlp.parameter(name) for name in ("c_P", "mu", "theta_plus", "L_plus")}
        par.update(theta_minus=nlp.parameter("theta_minus"), L_minus=nlp.parameter("L_minus"))
        for name, size in (
            ("alpha_0", 4),
            ("direction_0", 4),
            ("alpha_end", 4),
            ("direction_end", 4),
            ("base_velocity", 3),
        ):
            par[name] = _vector(nlp, name, size)
        start = (par["alpha_0"], par["theta_plus"], par["direction_0"], par["L_plus"] ** 2)
        outputs, work, distance = {}, 0, 0
        for k in range(self.steps):
            last = k == self.steps - 1
            step = self._stance(nlp, k, start, last, par)
            if self.kind == "running":
                step.update(self._flight(nlp, k, step, last, par))
                work = work + step["flight_work"]
            elif not last:
                nlp.constrain("swing foot touches down at theta-", step["swing"][1], 0.0, 0.0)
            work = work + step["work"]
            step["step_length"] = step["swing"][0]  # the stance foot is at x = 0
            length = Scales.of(self.robot).length
            nlp.constrain("step length > 0", step["step_length"], MIN_STEP * length, scale=length)
            distance = distance + step["step_length"]
            if not last:
                start = self._impact(nlp, k, step, par)
            outputs.update({f"{k}.{name}": value for name, value in step.items()})
        weight = self.robot.mass * self.robot.gravity_acceleration
        # the distance lifted: the cot's Hessian then couples the work's variables with it
        # alone, not with every variable the step lengths depend on (in 2 steps a dense
        # block of 100k nonzeros, 7 s to build)
        travelled = nlp.lift("distance", distance, scale=Scales.of(self.robot).length)
        nlp.objective = work / (weight * travelled)
        outputs["cot"] = work / (weight * distance)
        outputs["distance"] = distance
        self.outputs = nlp.function("transition_outputs", outputs)
        nlp.build()
        self.nlp = nlp

    # ---- solving ---------------------------------------------------------------------------
    def output_values(self, x: np.ndarray, params: dict[str, float]) -> dict:
        """The named outputs at a variable vector (scalars as float, the rest as arrays)."""
        p = [params[name] for name in self.nlp._param_names]
        values = self.outputs(x, p)
        out = {}
        for name, value in zip(self.outputs.name_out(), values, strict=True):
            array = np.asarray(value)
            out[name] = float(array.ravel()[0]) if array.size == 1 else array
        return out

    def guess(self, source: Gait, target: Gait, params: dict[str, float]) -> np.ndarray:
        """Every step starts as the running (walk -> run) or walking (run -> walk) orbit."""
        orbit = target.parameters if target.gait == self.kind else source.parameters
        alpha = refit(orbit["alpha"], self.degree)
        values = {}
        for k in range(self.steps):
            last = k == self.steps - 1
            fixed_end = last and self.kind == "walking"
            values[f"{k}.alpha"] = alpha[:, 2 : (-2 if fixed_end else None)]
            if not fixed_end:
                values[f"{k}.theta_minus"] = float(orbit["theta_minus"])
            if self.kind == "running":
                values[f"{k}.flight_duration"] = float(orbit["flight_duration"])
                alpha_f = refit(orbit["alpha_flight"], self.flight_degree, FLIGHT_FIT_SAMPLES)
                values[f"{k}.alpha_flight"] = alpha_f[:, 2 : (-2 if last else None)]
        return self.with_slack(values, params)

    def with_slack(self, values: dict, params: dict[str, float]) -> np.ndarray:
        """A variable vector from named values (those of a problem with another number of
        nodes will do) with every slack just above its integrand."""
        derived = set(self.nlp.lifted)  # recomputed below, whatever the values' node count
        values = {n: v for n, v in values.items() if "slack" not in n and n not in derived}
        for k in range(self.steps):
            values[f"{k}.slack"] = np.zeros((4, self.quadrature.size))
            if self.kind == "running":
                values[f"{k}.slack_flight"] = np.zeros((4, self.flight_quadrature.size))
        values = self.nlp.complete(values, params)  # lifted variables: their targets here
        out = self.output_values(self.nlp.pack(values), params)
        for k in range(self.steps):
            for slack, rate in (
                ("slack", "stance_energy_rate"),
                ("slack_flight", "flight_energy_rate"),
            ):
                if f"{k}.{slack}" in values:
                    r = np.nan_to_num(out[f"{k}.{rate}"], nan=0.0)
                    values[f"{k}.{slack}"] = np.maximum(r, 0.0) + 1.0
        return self.nlp.pack(values)

    def solve(
        self, source: Gait, target: Gait, *, c_P: float, mu: float, start: dict | None = None
    ) -> tuple[Solution, dict]:
        """Run IPOPT from :meth:`guess` or from the named values ``start`` (the solution of
        a coarser problem); returns the raw solution and the named outputs at its point.

        The guess from the two orbits is a constructed start, solved with IPOPT's options for
        one (:data:`~planar_biped.nlp.program.GUESS`, as the gaits' default guesses): on the
        coarse quadrature at 1.8 and 2 m/s, in 1 and 2 steps, both directions, the same
        sequences (cot within 1e-8) in 23-55 instead of 41-359 iterations. A coarser
        solution is a solution's point (:data:`~planar_biped.nlp.program.COLD`)."""
        params = {**Boundary.between(source, target).values(), "c_P": c_P, "mu": mu}
        x0 = self.guess(source, target, params) if start is None else self.with_slack(start, params)
        solution = self.nlp.solve(x0, params, guessed=start is None)
        return solution, self.output_values(solution.x, params)
