"""The kernel form of a gait NLP: per-node kernels differentiated once, the rest by the chain rule.

Most of a gait NLP's arithmetic is the stance zero dynamics at the quadrature nodes. In the
kernel form each node is one call of a small function K(y, w, p) (:class:`NodeKernel`) of

- y: inputs that are *linear* in the variables x, y_k = Z_k x + z_k (the phase, the span and
  the Bézier joints and their s-derivatives at node k: Bézier curves are linear in their
  points, so with the second points lifted to variables every y_k is),
- w: the node's own variables (its lifted L^2 and its slacks), also linear in x,
- p: parameters (c_P, mu, the clearance there, ...), not differentiated,

returning the node's constraint *rows* and *terms* c_k that the rest of the NLP, the outer
function O(x, c), uses (kappa2/kappa1, 1/theta_dot, ...). With u = (y, w) = Zu_k x + z_k the
derivatives IPOPT needs follow by the chain rule from K's Jacobian D_k and the Hessian of
Omega_k . K (Omega_k: the rows' multipliers and mu_k = d(lambda . O)/dc_k):

    grad f  = dO_f/dx + G' dO_f/dc,                            G = blockdiag(D_terms,k) Zu,
    jac g   = [dO/dx + dO/dc G ; blockdiag(D_rows,k) Zu],
    hess L  = H_xx + H_xc G + G' H_cx + G' H_cc G + sum_k Zu_k' H_K(u_k, Omega_k) Zu_k,

with H the Hessian of lambda . O in (x, c). Only what is structurally there is evaluated: f
and its gradient call the kernels whose terms f uses (walking: the impact's step length), and
H_xc, H_cc have rows only for the terms O uses nonlinearly (of the 15 terms of a stance node,
the two that the step's span multiplies), so G enters the Hessian through those rows alone.

K's three functions are the same at every node (``map``), so their code is small and compiled
once (:mod:`planar_biped.nlp.compiled`); the outer function is cheap."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planar_biped.model.functions import merged


class NodeKernel:
    """K(u, p) -> (rows, terms), u = (y, w), with its rows' names and bounds; the functions of
    its Jacobian d(rows; terms)/du and of the Hessian d2(Omega . (rows; terms))/du2 are built
    on first use (a compiled kernel from the cache never needs them)."""

    def __init__(
        self,
        name: str,
        value: ca.Function,
        row_names: list[str] | tuple[str, ...],
        lower,
        upper,
        derivatives: tuple[ca.Function, ca.Function] | None = None,
    ) -> None:
        self.name = name
        self.value = value  # (u, p) -> (rows, terms)
        self.row_names = tuple(row_names)
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self._derivatives = derivatives

    @classmethod
    def of(cls, name: str, u: ca.SX, p: ca.SX, rows: ca.SX, terms: ca.SX, row_names, lower, upper):
        """The kernel of ``rows`` and ``terms``, expressions of (u, p), their common
        subexpressions merged (:func:`~planar_biped.model.functions.merged`: a node's
        kinematics and dynamics share sines, cosines and products across the mirror's
        functions; merged, its Hessian has 22-25 % fewer instructions)."""
        value = ca.Function(name, [u, p], merged([rows, terms]), ["u", "p"], ["rows", "terms"])
        return cls(name, value, row_names, lower, upper)

    @property
    def jacobian(self) -> ca.Function:
        """(u, p) -> d(rows; terms)/du (sparse)."""
        return self._derivative_functions()[0]

    @property
    def hessian(self) -> ca.Function:
        """(u, p, Omega) -> d2(Omega . (rows; terms))/du2 (sparse)."""
        return self._derivative_functions()[1]

    def _derivative_functions(self) -> tuple[ca.Function, ca.Function]:
        if self._derivatives is None:
            u = ca.SX.sym("u", self.value.size1_in(0))
            p = ca.SX.sym("p", self.value.size1_in(1))
            out = ca.vertcat(*self.value(u, p))
            omega = ca.SX.sym("omega", out.shape[0])
            hessian = ca.hessian(ca.dot(omega, out), u)[0]
            self._derivatives = (
                ca.Function(f"{self.name}_jac", [u, p], [ca.jacobian(out, u)]),
                ca.Function(f"{self.name}_hess", [u, p, omega], [hessian]),
            )
        return self._derivatives

    @property
    def sizes(self) -> tuple[int, int, int, int]:
        """(inputs u, parameters p, rows, terms)."""
        v = self.value
        return v.size1_in(0), v.size1_in(1), v.size1_out(0), v.size1_out(1)

    @property
    def functions(self) -> list[ca.Function]:
        return [self.value, self.jacobian, self.hessian]

    def with_functions(self, functions: list[ca.Function]) -> NodeKernel:
        """The same kernel evaluated by other functions of the same signatures (compiled)."""
        value, jacobian, hessian = functions
        return NodeKernel(
            self.name, value, self.row_names, self.lower, self.upper, (jacobian, hessian)
        )


@dataclass
class KernelCall:
    """One node: u = (y, w) as an expression linear in x, p its parameters, c its terms."""

    kernel: NodeKernel
    u: ca.SX
    p: ca.SX
    terms: ca.SX  # placeholder symbols of the terms


def split_terms(terms: ca.SX, layout: dict[str, int]) -> dict[str, ca.SX]:
    """A kernel call's terms by name (``layout``: name -> size, in the kernel's order)."""
    out, k = {}, 0
    for name, size in layout.items():
        out[name] = terms[k : k + size]
        k += size
    return out


def _linear_map(u: ca.SX, x: ca.SX) -> tuple[ca.DM, ca.DM]:
    """(Z, z) with u = Z x + z; ValueError when u is not linear in x."""
    J = ca.jacobian(u, x)
    if ca.depends_on(J, x):
        raise ValueError("a kernel's inputs must be linear in the variables: lift them")
    constant = ca.Function("linear_map", [x], [J, u])
    Z, z = constant(np.zeros(x.shape[0]))
    return ca.sparsify(Z), z


def _blockdiag(stacked: ca.MX, width: int, count: int) -> ca.MX:
    """The block diagonal of ``count`` horizontally stacked (rows x width) blocks: the same
    nonzeros in the same (column-major) order, so one reinterpretation of the sparsity."""
    ones = ca.DM(stacked.sparsity(), 1.0)
    blocks = ca.diagcat(*ca.horzsplit(ones, [width * k for k in range(count + 1)]))
    return ca.sparsity_cast(stacked, blocks.sparsity())


def _curved(hessian: ca.Sparsity, n_x: int) -> list[int]:
    """The positions in c of the terms that the outer Lagrangian uses nonlinearly: a
    structural nonzero in their rows of its Hessian in w = (x, c)."""
    return [i - n_x for i in sorted(set(hessian.row())) if i >= n_x]


def _rows_of_product(rows: list[int], D: list[ca.MX], Zu: list[ca.DM]) -> ca.MX:
    """The given rows of vertcat(D_k Zu_k): each D_k's rows selected before the product
    (walking's Hessian needs 2 of a stance node's 15 terms; the same sums in the same order)."""
    out, offset = [], 0
    for D_k, Zu_k in zip(D, Zu, strict=True):
        size = D_k.shape[0]
        local = [r - offset for r in rows if offset <= r < offset + size]
        if local:
            out.append(ca.mtimes(D_k[local, :], Zu_k))
        offset += size
    return ca.vertcat(*out)


def groups(calls: list[KernelCall]) -> list[list[KernelCall]]:
    """The calls by kernel, kernels in order of first call: the order of the kernels' rows
    in the constraint vector and of their terms in c."""
    out: dict[str, list[KernelCall]] = {}
    for call in calls:
        out.setdefault(call.kernel.name, []).append(call)
    return list(out.values())


def _outer_functions(x: ca.SX, p: ca.SX, f: ca.SX, g_outer: ca.SX, grouped) -> dict:
    """The outer function and its derivatives in w = (x, c) (one SX graph, small); ``in_f``:
    per kernel group, whether the objective uses its terms (walking: the step length at the
    impact), so that its value and gradient evaluate only those (a third of an iteration's
    kernel calls)."""
    n_x, n_out = x.shape[0], g_outer.shape[0]
    c = ca.vertcat(*[call.terms for group in grouped for call in group])
    w = ca.vertcat(x, c)
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", n_out)
    lagrangian = lam_f * f + ca.dot(lam_g, g_outer)
    in_f = [ca.depends_on(f, ca.vertcat(*[call.terms for call in gr])) for gr in grouped]
    c_f = ca.vertcat(*[call.terms for k, gr in enumerate(grouped) if in_f[k] for call in gr])
    H_ww, mu = ca.hessian(lagrangian, w)
    return {
        "in_f": in_f,
        "curved": _curved(H_ww.sparsity(), n_x),
        "g": ca.Function("outer", [x, p, c], [g_outer]),
        "f": ca.Function("outer_f", [x, p, c_f], [f]),
        "grad": ca.Function("outer_grad", [x, p, c_f], [ca.gradient(f, ca.vertcat(x, c_f))]),
        "jac": ca.Function("outer_jac", [x, p, c], [ca.jacobian(g_outer, w)]),
        "hess": ca.Function("outer_hess", [x, p, c, lam_f, lam_g], [H_ww, mu[n_x:]]),
    }


def _nodes(grouped, loaded: dict, x: ca.SX, p: ca.SX, X: ca.MX, P: ca.MX) -> list[tuple]:
    """Per kernel group: (kernel, N, Zu, U, node parameters), U = the calls' inputs (MX)."""
    nodes = []
    for group in grouped:
        kernel = loaded[group[0].kernel.name]
        n_u, N = kernel.sizes[0], len(group)
        # per call: one Jacobian of all of them sums in another order (1e-15 apart) and
        # IPOPT then takes another path
        maps = [_linear_map(call.u, x) for call in group]
        Zu = ca.DM(ca.vertcat(*[Z for Z, _ in maps]))  # (N n_u) x n_x
        zu = ca.DM(ca.vertcat(*[z for _, z in maps]))
        params = ca.Function("node_params", [p], [ca.horzcat(*[call.p for call in group])])
        U = ca.reshape(ca.mtimes(Zu, X) + zu, n_u, N)
        nodes.append((kernel, N, Zu, U, params(P)))
    return nodes


def kernel_derivatives(
    x: ca.SX,
    p: ca.SX,
    f: ca.SX,
    g_outer: ca.SX,
    calls: list[KernelCall],
    loaded: dict[str, NodeKernel],
) -> tuple[dict, dict]:
    """The nlpsol problem (MX) and its ``grad_f``, ``jac_g`` and ``hess_lag`` options.

    ``g_outer`` may use the calls' term placeholders; the constraint vector is g_outer, then
    the kernels' rows (:func:`groups` order). ``loaded`` gives the kernel to evaluate for
    each kernel name (compiled, or the kernel itself).
    """
    n_x, n_p = x.shape[0], p.shape[0]
    n_out = g_outer.shape[0]
    grouped = groups(calls)
    outer = _outer_functions(x, p, f, g_outer, grouped)
    in_f = outer["in_f"]
    X, P = ca.MX.sym("x", n_x), ca.MX.sym("p", n_p)
    n_rows = sum(len(gr) * gr[0].kernel.sizes[2] for gr in grouped)
    LF, LG = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_out + n_rows)
    nodes = _nodes(grouped, loaded, x, p, X, P)

    rows, terms, D_rows, D_terms, Zus = [], [], [], [], []
    for kernel, N, Zu, U, Pn in nodes:
        n_u, _, n_r, _ = kernel.sizes
        r, t = kernel.value.map(N)(U, Pn)
        rows.append(ca.vec(r))
        terms.append(ca.vec(t))
        J = kernel.jacobian.map(N)(U, Pn)  # (n_r + n_t) x (N n_u)
        D_rows.append(_blockdiag(J[:n_r, :], n_u, N) if n_r else None)
        D_terms.append(_blockdiag(J[n_r:, :], n_u, N))
        Zus.append(Zu)
    C = ca.vertcat(*terms)
    g_mx = ca.vertcat(outer["g"](X, P, C), *rows)
    G_k = [ca.mtimes(D, Zu) for D, Zu in zip(D_terms, Zus, strict=True)]  # dc/dx by kernel
    G = ca.vertcat(*G_k)
    J_w = outer["jac"](X, P, C)
    kernel_jac = [ca.mtimes(D, Zu) for D, Zu in zip(D_rows, Zus, strict=True) if D is not None]
    jac = ca.vertcat(J_w[:, :n_x] + ca.mtimes(J_w[:, n_x:], G), *kernel_jac)

    # only the terms that the outer Lagrangian uses nonlinearly (of a stance node: the two
    # that the span multiplies) enter H_xc and H_cc, and so the chain rule there
    H, mu_c = outer["hess"](X, P, C, LF, LG[:n_out])
    hess = H[:n_x, :n_x]
    curved = outer["curved"]
    if curved:
        w_c = [n_x + i for i in curved]
        G_c = _rows_of_product(curved, D_terms, Zus)
        cross = ca.mtimes(H[:n_x, w_c], G_c)
        hess = hess + cross + cross.T + ca.mtimes(G_c.T, ca.mtimes(H[w_c, w_c], G_c))
    row, term = n_out, 0
    for kernel, N, Zu, U, Pn in nodes:
        n_u, _, n_r, n_t = kernel.sizes
        omega = ca.vertcat(
            ca.reshape(LG[row : row + n_r * N], n_r, N),
            ca.reshape(mu_c[term : term + n_t * N], n_t, N),
        )
        row, term = row + n_r * N, term + n_t * N
        H_u = _blockdiag(kernel.hessian.map(N)(U, Pn, omega), n_u, N)
        hess = hess + ca.mtimes(Zu.T, ca.mtimes(H_u, Zu))
    C_f = ca.vertcat(*[t for k, t in enumerate(terms) if in_f[k]])
    G_f = ca.vertcat(*[G_k[k] for k in range(len(G_k)) if in_f[k]])
    f_mx, grad_w = outer["f"](X, P, C_f), outer["grad"](X, P, C_f)
    grad = grad_w[:n_x] + ca.mtimes(G_f.T, grad_w[n_x:]) if any(in_f) else grad_w
    problem = {"x": X, "p": P, "f": f_mx, "g": g_mx}
    options = {
        "grad_f": ca.Function("nlp_grad_f", [X, P], [f_mx, grad],
                              ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("nlp_jac_g", [X, P], [g_mx, jac], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("nlp_hess_l", [X, P, LF, LG], [ca.triu(hess)],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
    }  # fmt: skip
    return problem, options
