"""A small named-variable wrapper around CasADi's IPOPT interface.

Variables and constraints carry names, so a result can say which constraint is the worst
violated; solver failure is data (:class:`~planar_biped.nlp.ipopt.Solution`), never a pretend
optimum. Most of a gait NLP's rows are calls of per-node kernels (:meth:`NLP.node`,
:mod:`planar_biped.nlp.kernel_form`): IPOPT's derivatives are then assembled by the chain
rule from the kernels' own; an NLP without kernel calls is differentiated whole.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from planar_biped.nlp import compiled, ipopt
from planar_biped.nlp.ipopt import COLD, GUESS, WARM, Solution
from planar_biped.nlp.kernel_form import KernelCall, NodeKernel, groups, kernel_derivatives
from planar_biped.nlp.stall_watch import StallWatch

KernelLoader = Callable[[list[NodeKernel]], list[NodeKernel]]


def uncompiled(kernels: list[NodeKernel]) -> list[NodeKernel]:
    """The kernels themselves, evaluated by CasADi's virtual machine."""
    return kernels


_LAST: dict = {}  # the last solve: its solution (point and totals) and parameters


def _continued(solution: Solution, guess: np.ndarray, params: dict[str, float]) -> Solution:
    """``solution`` with the totals of the solves it continues: started from the very point
    the last solve returned (any NLP's), at the same values of their common parameters."""
    last, shared = _LAST.get("solution"), _LAST.get("params", {})
    if last is not None and last.x is guess and all(shared[k] == v for k, v in params.items()
                                                    if k in shared):  # fmt: skip
        solution = dataclasses.replace(
            solution,
            solves=last.solves + 1,
            total_iterations=last.total_iterations + solution.total_iterations,
            total_wall_time=last.total_wall_time + solution.total_wall_time,
        )
    _LAST.update(params=dict(params), solution=solution)
    return solution


@dataclass
class _Block:
    name: str
    shape: tuple[int, int]
    lower: np.ndarray  # bounds of the scaled variable
    upper: np.ndarray
    scale: float = 1.0


def named_value(function: ca.Function, x, p, name: str):
    """One named output of ``function`` (x, p) -> outputs."""
    return function(x, p)[function.index_out(name)]


def named_values(function: ca.Function, x: np.ndarray, p: list[float]) -> dict[str, Any]:
    """Every named output of ``function`` (x, p) -> outputs at a point: scalars as float,
    the rest as arrays."""
    out = {}
    for name, value in zip(function.name_out(), function(x, p), strict=True):
        array = np.asarray(value)
        out[name] = float(array.ravel()[0]) if array.size == 1 else array
    return out


class NLP:
    """Collects named variables (SX), bounds and constraints; builds and runs IPOPT."""

    def __init__(self, kernel_loader: KernelLoader = uncompiled) -> None:
        """``kernel_loader``: the kernels to evaluate in the solver, from the kernels (e.g.
        :func:`~planar_biped.nlp.compiled.load_kernels`: compiled)."""
        self._vars: list[ca.SX] = []
        self._blocks: list[_Block] = []
        self._params: list[ca.SX] = []
        self._param_names: list[str] = []
        self._g: list[ca.SX] = []
        self._g_names: list[str] = []
        self._g_lower: list[np.ndarray] = []
        self._g_upper: list[np.ndarray] = []
        self._objective: ca.SX | None = None
        self._calls: list[KernelCall] = []
        self._tied: list[tuple[str, ca.SX]] = []  # (variable, its target) in tie order
        self._kernel_built: tuple[dict, dict] | None = None  # the problem and derivatives
        self._generation = -1  # compiled.generation() when the kernels were loaded
        self._uncompiled: list[NodeKernel] = []  # those not compiled (yet)
        self._expanded: list[ca.SX] = []  # the kernel calls' terms, expanded (:meth:`inline`)
        self._targets: tuple[int, ca.Function] | None = None  # (ties, their function)
        self.kernel_loader = kernel_loader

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

    def node(self, kernel: NodeKernel, u: ca.SX, p: ca.SX) -> ca.SX:
        """One call of a per-node kernel (:mod:`planar_biped.nlp.kernel_form`) at inputs u
        linear in the variables and parameters p: its rows join the constraints, and the
        returned placeholders stand for its terms in later expressions."""
        terms = ca.SX.sym(f"{kernel.name}_{len(self._calls)}", kernel.sizes[3])
        self._calls.append(KernelCall(kernel, ca.vec(u), ca.vec(p), terms))
        return terms

    def tie(self, name: str, variable: ca.SX, target: ca.SX, scale: float = 1.0) -> None:
        """variable = target as a constraint (a lifted variable: the target may use kernel
        terms); :meth:`complete` sets the variable's initial value to its target."""
        self.constrain(f"lifted {name}", variable - target, 0.0, 0.0, scale=scale)
        self._tied.append((name, target))

    def lift(
        self, name: str, target: ca.SX, scale: float = 1.0, lower=-np.inf, upper=np.inf
    ) -> ca.SX:
        """A variable of ``target``'s shape tied to it (:meth:`tie`), within bounds."""
        variable = self.variable(name, *target.shape, lower, upper, scale=scale)
        self.tie(name, variable, target, scale)
        return variable

    @property
    def lifted(self) -> list[str]:
        """The names of the lifted (tied) variables, in tie order."""
        return [name for name, _ in self._tied]

    def inline(self, expressions: list[ca.SX]) -> list[ca.SX]:
        """The expressions with every kernel placeholder replaced by the kernel's formula."""
        if not self._calls:
            return list(expressions)
        placeholders = [call.terms for call in self._calls]
        return ca.substitute(list(expressions), placeholders, self._formulas())

    def _formulas(self) -> list[ca.SX]:
        """The kernel calls' terms as formulas of x and p (expanded once per call: the
        expansion, not the substitution, is what costs)."""
        for call in self._calls[len(self._expanded) :]:
            self._expanded.append(call.kernel.value(call.u, call.p)[1])
        return self._expanded

    def complete(self, values: dict[str, np.ndarray], params: dict | None = None) -> dict:
        """``values`` with every tied variable set to its target, in tie order (a target may
        use earlier tied variables)."""
        if not self._tied:
            return values
        values = dict(values)
        for b in self._blocks:
            values.setdefault(b.name, np.zeros(b.shape))
        p = [(params or {}).get(n, 0.0) for n in self._param_names]
        if self._targets is None or self._targets[0] != len(self._tied):
            tied = self.function("tied", {name: t for name, t in self._tied})
            self._targets = (len(self._tied), tied)
        targets = self._targets[1]
        for name, _ in self._tied:
            value = np.asarray(named_value(targets, self.pack(values, complete=False), p, name))
            values[name] = np.nan_to_num(value, nan=0.0)
        return values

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
    def objective(self) -> ca.SX:
        """The objective as an expression of x and p (kernel calls inlined)."""
        return self.inline([self._objective])[0]

    @objective.setter
    def objective(self, value: ca.SX) -> None:
        self._objective = value

    @property
    def g(self) -> ca.SX:
        """Every constraint row as an expression of x and p (kernel calls inlined)."""
        return self.inline([ca.vertcat(*self._g, *self._kernel_rows())])[0]

    def _kernel_calls(self) -> list[KernelCall]:
        """The kernel calls in the order of their rows in the constraint vector."""
        return [call for group in groups(self._calls) for call in group]

    def _kernel_rows(self) -> list[ca.SX]:
        return [call.kernel.value(call.u, call.p)[0] for call in self._kernel_calls()]

    def pack(self, values: dict[str, np.ndarray], complete: bool = True) -> np.ndarray:
        """Stack named values (column-major, as CasADi's vec) into one vector; tied
        variables missing from ``values`` are set to their targets (:meth:`complete`)."""
        if complete and any(name not in values for name, _ in self._tied):
            values = self.complete(values)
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
            self.inline(list(outputs.values())),
            ["x", "p"],
            list(outputs.keys()),
        )

    def build(self, options: dict | None = None) -> None:
        """Fix the bounds and IPOPT options; the cold- and warm-start solvers are created on
        first use (a sweep worker that only continues never builds the cold one)."""
        self._options = options or {}
        self._solvers: dict[str, ca.Function] = {}
        self._fg = None
        calls = self._kernel_calls()
        kernel_lower = [c.kernel.lower for c in calls]
        kernel_upper = [c.kernel.upper for c in calls]
        self._g_lo = np.concatenate(self._g_lower + kernel_lower)
        self._g_hi = np.concatenate(self._g_upper + kernel_upper)
        self._row_names = self._g_names + [n for c in calls for n in c.kernel.row_names]
        self._x_lo = np.concatenate([b.lower for b in self._blocks])
        self._x_hi = np.concatenate([b.upper for b in self._blocks])
        self._watch = StallWatch(*self.size, self.p.shape[0])

    @property
    def size(self) -> tuple[int, int]:
        """(number of variables, number of constraints)."""
        n_rows = sum(c.kernel.sizes[2] for c in self._calls)
        return self.x.shape[0], sum(g.shape[0] for g in self._g) + n_rows

    def _ipopt(self, mode: dict):
        opts = ipopt.options(self._watch, mode, self._options)
        if self._calls:
            problem, derivatives = self._kernel_problem()
            # no parameter multipliers: they would differentiate the kernels again. (IPOPT's
            # gradient-based scaling stays: without it the human at 2 m/s takes 51 instead
            # of 89 iterations, but RABBIT's run at 1.5 m/s does not converge.)
            opts = {**opts, **derivatives, "no_nlp_grad": True, "calc_lam_p": False}
            return ca.nlpsol("gait", "ipopt", problem, opts)
        if self._fg is None:  # no kernel calls: one SX graph differentiated whole
            # common subexpression elimination: merging repeated terms shrinks the graph
            self._fg = ca.cse(ca.vertcat(self._objective, ca.vertcat(*self._g)))
        problem = {"x": self.x, "f": self._fg[0], "g": self._fg[1:], "p": self.p}
        return ca.nlpsol("gait", "ipopt", problem, opts)

    def _kernel_problem(self) -> tuple[dict, dict]:
        """The problem and its chain-rule derivative functions (built once)."""
        if self._kernel_built is None:
            self._generation = compiled.generation()
            kernels = {c.kernel.name: c.kernel for c in self._calls}
            loaded = dict(zip(kernels, self.kernel_loader(list(kernels.values())), strict=True))
            self._uncompiled = [k for name, k in kernels.items() if loaded[name] is k]
            problem, options = kernel_derivatives(
                self.x, self.p, self._objective, ca.vertcat(*self._g), self._calls, loaded
            )
            self._kernel_built = (problem, options)
        return self._kernel_built

    def _load_compiled(self) -> None:
        """Once a background build has put kernels into the cache, the problem and solvers
        are made again from them (the same numbers bit for bit, faster)."""
        built = self._kernel_built is not None and self.kernel_loader is not uncompiled
        if not (built and self._uncompiled) or compiled.generation() == self._generation:
            return
        self._generation = compiled.generation()
        if compiled.in_cache(self._uncompiled):  # another build's end changes nothing here
            self._kernel_built = None
            self._solvers.clear()

    def _solver_for(self, kind: str, max_iterations: int | None) -> ca.Function:
        key = (kind, max_iterations)
        if key not in self._solvers:
            mode = dict({"guess": GUESS, "cold": COLD, "warm": WARM}[kind])
            if max_iterations is not None:
                mode["ipopt.max_iter"] = int(max_iterations)
            self._solvers[key] = self._ipopt(mode)
        return self._solvers[key]

    def solve(
        self,
        guess: np.ndarray,
        params: dict[str, float],
        multipliers: dict | None = None,
        max_iterations: int | None = None,
        guessed: bool = False,
    ) -> Solution:
        """Run IPOPT from ``guess``; with ``multipliers`` ({"lam_x", "lam_g"} of a neighbouring
        solution) a warm start: small initial barrier, the multipliers kept (2-3x fewer
        iterations along a speed continuation). ``max_iterations``: IPOPT's iteration
        limit for this solve (default 1000). ``guessed``: ``guess`` is a constructed start,
        not a solution's point (IPOPT's :data:`GUESS` options instead of :data:`COLD`). From the
        point the last solve returned, at its parameters, the solution's totals include that
        solve's (:class:`~planar_biped.nlp.ipopt.Solution`)."""
        if not hasattr(self, "_solvers"):
            self.build()
        self._load_compiled()
        p = np.array([params[n] for n in self._param_names], dtype=float)
        x0 = np.clip(guess, self._x_lo, self._x_hi)
        args = {"x0": x0, "p": p, "lbx": self._x_lo, "ubx": self._x_hi, "lbg": self._g_lo,
                "ubg": self._g_hi}  # fmt: skip
        n_x, n_g = len(x0), len(self._g_lo)
        warm = bool(multipliers) and len(multipliers["lam_x"]) == n_x
        warm = warm and len(multipliers["lam_g"]) == n_g
        kind = "warm" if warm else "guess" if guessed else "cold"
        solver = self._solver_for(kind, max_iterations)
        if warm:
            args.update(lam_x0=multipliers["lam_x"], lam_g0=multipliers["lam_g"])
        bounds = (self._g_lo, self._g_hi)
        solution = ipopt.run(solver, args, self._watch, bounds, self._row_names, self.unpack)
        return _continued(solution, guess, params)
