"""The kernel form of the gait NLPs (gaits.kernel_form) against the same NLP differentiated
whole, and against the previous (condensed) form's optimum.

The kernel form assembles IPOPT's gradient, Jacobian and Lagrangian Hessian by the chain rule
from per-node kernels; CasADi's automatic differentiation of the same NLP with every kernel
inlined into one graph is an independent derivation of the same derivatives, and finite
differences of the gradient check both.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from planar_biped.defaults import DEFAULT_C_P
from planar_biped.gaits.optimize import problem_for

GAITS = ("walking", "running")


def _point(problem, rng: np.random.Generator) -> tuple[np.ndarray, list[float]]:
    """A point near the default guess at 2 m/s (every lifted variable perturbed too)."""
    x = problem.guess(2.0)
    return x * (1 + 0.02 * rng.standard_normal(x.size)), [2.0, DEFAULT_C_P, 0.8]


@pytest.mark.parametrize("gait", GAITS)
def test_chain_rule_derivatives_equal_automatic_differentiation(gait: str) -> None:
    problem = problem_for("human_five_link", gait)
    nlp = problem.nlp
    _, options = nlp._kernel_problem()
    x_sym, p_sym = nlp.x, nlp.p
    f, g = nlp.objective, nlp.g  # kernels inlined: one SX graph
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.shape[0])
    whole = ca.Function(
        "whole",
        [x_sym, p_sym, lam_f, lam_g],
        [ca.gradient(f, x_sym), ca.jacobian(g, x_sym),
         ca.hessian(lam_f * f + ca.dot(lam_g, g), x_sym)[0]],
    )  # fmt: skip
    rng = np.random.default_rng(3)
    for _ in range(2):
        x, p = _point(problem, rng)
        lf, lg = 0.7, rng.standard_normal(g.shape[0])
        grad, jac, hess = (np.asarray(ca.densify(v)) for v in whole(x, p, lf, lg))
        ours_grad = np.asarray(options["grad_f"](x, p)[1]).ravel()
        ours_jac = np.asarray(ca.densify(options["jac_g"](x, p)[1]))
        upper = np.asarray(ca.densify(options["hess_lag"](x, p, lf, lg)))
        ours_hess = np.triu(upper) + np.triu(upper, 1).T
        for ours, theirs in ((ours_grad, grad.ravel()), (ours_jac, jac), (ours_hess, hess)):
            scale = max(1.0, float(np.abs(theirs).max()))
            assert np.abs(ours - theirs).max() <= 1e-9 * scale
        # and the gradient against central differences of the objective
        objective = ca.Function("f", [x_sym, p_sym], [f])
        step = 1e-6
        for k in rng.choice(x.size, 6, replace=False):
            e = np.zeros(x.size)
            e[k] = step
            fd = (float(objective(x + e, p)) - float(objective(x - e, p))) / (2 * step)
            assert fd == pytest.approx(ours_grad[k], rel=1e-5, abs=1e-7)


@pytest.mark.parametrize("gait", GAITS)
def test_kernel_and_condensed_forms_reach_the_same_optimum(
    gait: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The condensed NLP's optimum at 2 m/s is the kernel NLP's: started there, the kernel
    form ends there again (the same KKT point of the same problem; the condensed NLP is built
    anew under the option). From the default guess the two forms' IPOPT paths differ, and for
    running they can end in nearby local optima (NLP cot 0.1346622 and 0.1346415)."""
    monkeypatch.setenv("PLANAR_BIPED_NLP", "condensed")
    from planar_biped.gaits.running import RunningProblem
    from planar_biped.gaits.walking import WalkingProblem
    from planar_biped.model.robot import load_robot

    problem_type = WalkingProblem if gait == "walking" else RunningProblem
    condensed_problem = problem_type(load_robot("human_five_link"))
    assert not condensed_problem.kernel_form
    condensed = condensed_problem.optimize(2.0, c_P=DEFAULT_C_P)
    kernel_problem = problem_for("human_five_link", gait, form="kernel")
    start = kernel_problem.guess_from(condensed.parameters, 2.0)
    kernel = kernel_problem.optimize(2.0, c_P=DEFAULT_C_P, guess=start)
    assert kernel.converged and condensed.converged
    for name in ("cot", "step_length", "step_duration", "u_max", "w_imp"):
        assert kernel.metrics[name] == pytest.approx(condensed.metrics[name], rel=1e-6), name


def test_the_objective_evaluates_only_the_kernels_it_uses() -> None:
    """Walking's cost of transport uses one kernel term (the step length at the impact): its
    value and gradient must not evaluate the 30 stance nodes (a third of an iteration's kernel
    work), while the constraints' Jacobian does."""
    problem, options = problem_for("human_five_link", "walking").nlp._kernel_problem()

    def calls(function: ca.Function) -> str:
        return " ".join(str(function.instruction_MX(i)) for i in range(function.n_instructions()))

    objective = ca.Function("f", [problem["x"], problem["p"]], [problem["f"]])
    assert "stance_node" not in calls(options["grad_f"]) + calls(objective)
    assert "stance_impact" in calls(options["grad_f"])
    assert "stance_node_jac" in calls(options["jac_g"])


def test_inlining_follows_kernel_calls_added_later() -> None:
    """An expression inlined after more kernel calls were added uses their formulas too (the
    expanded formulas are kept per call): x**2 + sin(x) at each of two nodes."""
    from planar_biped.nlp.kernel_form import NodeKernel
    from planar_biped.nlp.program import NLP

    u, p = ca.SX.sym("u"), ca.SX.sym("p", 1)
    kernel = NodeKernel.of("toy", u, p, ca.SX(0, 1), ca.vertcat(u**2, ca.sin(u)), [], [], [])
    nlp = NLP()
    x = nlp.variable("x", 2)
    first = nlp.node(kernel, x[0], ca.DM([0.0]))
    (once,) = nlp.inline([first[0] + first[1]])
    second = nlp.node(kernel, x[1], ca.DM([0.0]))
    (both,) = nlp.inline([first[0] + second[1]])
    value = ca.Function("v", [nlp.x], [once, both])
    assert [float(v) for v in value([0.3, 1.1])] == pytest.approx(
        [0.3**2 + np.sin(0.3), 0.3**2 + np.sin(1.1)], rel=1e-14
    )
