"""A small named-variable wrapper around CasADi's IPOPT interface.

Variables and constraints carry names, so a result can say which constraint is the worst
violated; solver failure is data (:class:`Solution` with ``converged``, ``status``,
``iterations``, ``max_violation``), never a pretend optimum.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

# CasADi stops IPOPT on Ctrl-C (its KeyboardInterruptException) and reports this status
INTERRUPTED = "NonIpopt_Exception_Thrown"
COLD = {"ipopt.mu_strategy": "adaptive"}
WARM = {  # IPOPT's warm start: start near the barrier's end with the given multipliers
    "ipopt.mu_strategy": "adaptive",
    "ipopt.mu_init": 1e-4,
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-9,
    "ipopt.warm_start_mult_bound_push": 1e-9,
    "ipopt.warm_start_slack_bound_push": 1e-9,
}


@dataclass
class _Block:
    name: str
    shape: tuple[int, int]
    lower: np.ndarray  # bounds of the scaled variable
    upper: np.ndarray
    scale: float = 1.0


@dataclass(frozen=True)
class Solution:
    """What IPOPT returned: named variable values, status and feasibility."""

    values: dict[str, np.ndarray]
    objective: float
    converged: bool
    status: str
    iterations: int
    max_violation: float
    worst_constraint: str
    wall_time: float
    x: np.ndarray = field(repr=False)
    lam_x: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    lam_g: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))

    def warm_start(self) -> dict[str, list[float]]:
        """Primal point and multipliers, JSON-ready, to warm-start a neighbouring solve."""
        return {"x": self.x.tolist(), "lam_x": self.lam_x.tolist(), "lam_g": self.lam_g.tolist()}


class NLP:
    """Collects named variables (SX), bounds and constraints; builds and runs IPOPT."""

    def __init__(self) -> None:
        self._vars: list[ca.SX] = []
        self._blocks: list[_Block] = []
        self._params: list[ca.SX] = []
        self._param_names: list[str] = []
        self._g: list[ca.SX] = []
        self._g_names: list[str] = []
        self._g_lower: list[np.ndarray] = []
        self._g_upper: list[np.ndarray] = []
        self.objective: ca.SX | None = None

    def variable(
        self, name: str, rows: int, cols: int = 1, lower=-np.inf, upper=np.inf, scale: float = 1.0
    ):
        """A (rows x cols) decision variable with elementwise bounds, in its physical unit.

        IPOPT sees it divided by ``scale`` (the robot's unit of that quantity,
        :class:`~planar_biped.model.scales.Scales`): the returned expression is scale x the
        symbol, the bounds, :meth:`pack` and :meth:`unpack` stay physical.
        """
        symbol = ca.SX.sym(name, rows, cols)
        self._vars.append(ca.vec(symbol))
        size = rows * cols

        def bound(value) -> np.ndarray:
            if np.ndim(value):
                return np.broadcast_to(np.asarray(value, dtype=float).T.ravel(), (size,)) / scale
            return np.full(size, float(value) / scale)

        self._blocks.append(_Block(name, (rows, cols), bound(lower), bound(upper), float(scale)))
        return symbol * scale if scale != 1.0 else symbol

    def parameter(self, name: str) -> ca.SX:
        p = ca.SX.sym(name)
        self._params.append(p)
        self._param_names.append(name)
        return p

    def constrain(
        self, name: str, expr: ca.SX, lower=0.0, upper=np.inf, scale: float = 1.0
    ) -> None:
        """lower <= expr <= upper, elementwise (expr any shape); the row is expr / scale
        (``scale``: the robot's unit of the quantity, so similar robots see equal rows)."""
        expr = ca.vec(expr) / scale if scale != 1.0 else ca.vec(expr)
        n = expr.shape[0]
        self._g.append(expr)
        self._g_names += [name] * n
        self._g_lower.append(np.full(n, float(lower) / scale))
        self._g_upper.append(np.full(n, float(upper) / scale))

    @property
    def x(self) -> ca.SX:
        return ca.vertcat(*self._vars)

    @property
    def p(self) -> ca.SX:
        """The parameters (speed, c_P, mu, ...) as one vector, in declaration order."""
        return ca.vertcat(*self._params)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(x lower, x upper, g lower, g upper) after :meth:`build`."""
        return self._x_lo, self._x_hi, self._g_lo, self._g_hi

    @property
    def g(self) -> ca.SX:
        return ca.vertcat(*self._g)

    def pack(self, values: dict[str, np.ndarray]) -> np.ndarray:
        """Stack named values (column-major, as CasADi's vec) into one vector."""
        parts = []
        for b in self._blocks:
            v = np.broadcast_to(np.asarray(values[b.name], dtype=float), b.shape)
            parts.append(v.T.ravel() / b.scale)
        return np.concatenate(parts)

    def unpack(self, x: np.ndarray) -> dict[str, np.ndarray]:
        out, k = {}, 0
        for b in self._blocks:
            n = b.shape[0] * b.shape[1]
            value = np.asarray(x[k : k + n]) * b.scale
            out[b.name] = value.reshape(b.shape[1], b.shape[0]).T.squeeze()
            k += n
        return out

    def function(self, name: str, outputs: dict[str, ca.SX]) -> ca.Function:
        """A function (x, p) -> named outputs, for evaluating expressions at a solution."""
        return ca.Function(
            name,
            [self.x, ca.vertcat(*self._params)],
            list(outputs.values()),
            ["x", "p"],
            list(outputs.keys()),
        )

    def build(self, options: dict | None = None) -> None:
        """Fix the bounds and IPOPT options; the cold- and warm-start solvers are created on
        first use (a sweep worker that only continues never builds the cold one)."""
        self._options = options or {}
        self._solvers: dict[str, ca.Function] = {}
        self._fg = None
        self._g_lo = np.concatenate(self._g_lower)
        self._g_hi = np.concatenate(self._g_upper)
        self._x_lo = np.concatenate([b.lower for b in self._blocks])
        self._x_hi = np.concatenate([b.upper for b in self._blocks])

    @property
    def size(self) -> tuple[int, int]:
        """(number of variables, number of constraints)."""
        return self.x.shape[0], self.g.shape[0]

    def _ipopt(self, mode: dict):
        opts = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": 1000,
            "ipopt.tol": 1e-8,
            "ipopt.constr_viol_tol": 1e-8,
            "ipopt.acceptable_tol": 1e-6,
            "ipopt.acceptable_iter": 10,
            **mode,
        }
        opts.update(self._options)
        if self._fg is None:
            # common subexpression elimination: the nodes repeat kinematics and inertia
            # terms; merging them shrinks the graph and its derivatives by ~30 %
            self._fg = ca.cse(ca.vertcat(self.objective, self.g))
        problem = {"x": self.x, "f": self._fg[0], "g": self._fg[1:], "p": self.p}
        return ca.nlpsol("gait", "ipopt", problem, opts)

    def _solver_for(self, kind: str) -> ca.Function:
        if kind not in self._solvers:
            self._solvers[kind] = self._ipopt(COLD if kind == "cold" else WARM)
        return self._solvers[kind]

    def solve(
        self, guess: np.ndarray, params: dict[str, float], multipliers: dict | None = None
    ) -> Solution:
        """Run IPOPT from ``guess``; with ``multipliers`` ({"lam_x", "lam_g"} of a neighbouring
        solution) a warm start: small initial barrier, the multipliers kept (2-3x fewer
        iterations along a speed continuation)."""
        if not hasattr(self, "_solvers"):
            self.build()
        p = np.array([params[n] for n in self._param_names], dtype=float)
        x0 = np.clip(guess, self._x_lo, self._x_hi)
        args = {"x0": x0, "p": p, "lbx": self._x_lo, "ubx": self._x_hi, "lbg": self._g_lo,
                "ubg": self._g_hi}  # fmt: skip
        n_x, n_g = len(x0), len(self._g_lo)
        warm = bool(multipliers) and len(multipliers["lam_x"]) == n_x
        warm = warm and len(multipliers["lam_g"]) == n_g
        solver = self._solver_for("warm" if warm else "cold")
        if warm:
            args.update(lam_x0=multipliers["lam_x"], lam_g0=multipliers["lam_g"])
        start = time.perf_counter()
        result = solver(**args)
        wall = time.perf_counter() - start
        stats = solver.stats()
        if stats.get("return_status") == INTERRUPTED:
            raise KeyboardInterrupt  # CasADi turns Ctrl-C into this status: pass it on
        x = np.asarray(result["x"]).ravel()
        g = np.asarray(result["g"]).ravel()
        violation = np.maximum(self._g_lo - g, 0.0) + np.maximum(g - self._g_hi, 0.0)
        violation = np.where(np.isfinite(violation), violation, np.inf)
        worst = int(np.argmax(violation)) if violation.size else 0
        status = str(stats.get("return_status", "unknown"))
        return Solution(
            values=self.unpack(x),
            objective=float(result["f"]),
            converged=bool(stats.get("success", False)),
            status=status,
            iterations=int(stats.get("iter_count", -1)),
            max_violation=float(violation.max()) if violation.size else 0.0,
            worst_constraint=self._g_names[worst] if violation.size else "",
            wall_time=wall,
            x=x,
            lam_x=np.asarray(result["lam_x"]).ravel(),
            lam_g=np.asarray(result["lam_g"]).ravel(),
        )
