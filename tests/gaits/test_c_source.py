"""The kernels' C source (gaits.c_source): compiled, it computes what CasADi's virtual machine
computes, bit for bit, for every operation it writes and for the stance node kernel itself."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from planar_biped.nlp import c_source, cache

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs a C compiler")


def _build(functions: list[ca.Function], folder: Path) -> list[ca.Function]:
    """The functions compiled from c_source's code, loaded by ca.external."""
    c_file, so_file = folder / "f.c", folder / "f.so"
    c_file.write_text(c_source.source(functions))
    subprocess.run([*cache.compiler(), str(c_file), "-o", str(so_file)], check=True)
    return [ca.external(f.name(), str(so_file)) for f in functions]


def _every_operation() -> list[ca.Function]:
    """A function of two inputs using every operation of c_source, with its Jacobian and
    Hessian (whose graphs bring more operations), and a sparse output."""
    x, y = ca.SX.sym("x", 3), ca.SX.sym("y", 2)
    a, b, c = x[0], x[1], x[2]
    small = 0.5 * ca.tanh(a)  # in (-1, 1) for asin, acos
    terms = [
        a + b, a - b, a * b, a / b, ca.power(ca.fabs(a) + 1, b), ca.constpow(ca.fabs(b) + 1, 3),
        ca.fmin(a, b), ca.fmax(a, c), ca.atan2(a, b), ca.if_else(a < b, c, 0),
        ca.if_else(a <= b, a, b), a == b, a != b, ca.logic_and(a > 0, b > 0),
        ca.logic_or(a > 0, b > 0), ca.copysign(a, b), -a, a**2, 2 * a, 1 / b, ca.sqrt(ca.fabs(c)),
        ca.sin(a), ca.cos(b), ca.tan(small), ca.exp(small), ca.log(ca.fabs(b) + 1), ca.asin(small),
        ca.acos(small), ca.atan(c), ca.sinh(small), ca.cosh(small), ca.tanh(c), ca.floor(c),
        ca.ceil(c), ca.logic_not(a > b), ca.sign(c), ca.sin(ca.cos(a) * b) ** 2 * y[0],
        1e-300 * y[1],
    ]  # fmt: skip
    out = ca.vertcat(*terms)
    value = ca.Function("every_op", [x, y], [out, ca.sparsify(ca.vertcat(a * y[0], 0, b))])
    weights = ca.SX.sym("w", out.shape[0])
    lagrangian = ca.dot(weights, out)
    jacobian = ca.Function("every_op_jac", [x, y], [ca.jacobian(out, x)])
    hessian = ca.Function("every_op_hess", [x, y, weights], [ca.hessian(lagrangian, x)[0]])
    return [value, jacobian, hessian]


def _same(expected: ca.Function, got: ca.Function, args: list[np.ndarray]) -> None:
    for e, g in zip(expected(*args) if expected.n_out() > 1 else [expected(*args)],
                    got(*args) if got.n_out() > 1 else [got(*args)], strict=True):  # fmt: skip
        assert e.sparsity() == g.sparsity()
        np.testing.assert_array_equal(np.asarray(g), np.asarray(e))  # bit for bit, NaN = NaN


def test_every_operation_computes_as_casadi_does(tmp_path: Path) -> None:
    functions = _every_operation()
    built = _build(functions, tmp_path)
    rng = np.random.default_rng(3)
    points = [rng.normal(0, 2, 3) for _ in range(20)] + [np.zeros(3), np.array([1.0, 1.0, -0.0])]
    for x in points:
        y = rng.normal(0, 1, 2)
        w = rng.normal(0, 1, functions[2].size1_in(2))
        for f, g, args in zip(functions, built, ([x, y], [x, y], [x, y, w]), strict=True):
            _same(f, g, args)


def test_the_stance_kernel_computes_as_casadi_does(tmp_path: Path) -> None:
    """The largest kernel of every gait, its value, Jacobian and Hessian, at 30 nodes."""
    from support.states import HUMAN_URDF

    from planar_biped.gaits.stance import stance_kernel
    from planar_biped.hzd.zero_dynamics import StanceZeroDynamics
    from planar_biped.model.functions import RobotFunctions
    from planar_biped.model.robot import Robot

    kernel = stance_kernel(StanceZeroDynamics(RobotFunctions(Robot(HUMAN_URDF))))
    built = _build(kernel.functions, tmp_path)
    n_u, n_p, n_rows, n_terms = kernel.sizes
    rng = np.random.default_rng(4)
    u = rng.uniform(0.1, 0.6, (n_u, 30))
    p = rng.uniform(0.1, 0.6, (n_p, 30))
    omega = rng.normal(0, 1, (n_rows + n_terms, 30))
    for f, g, args in zip(kernel.functions, built, ([u, p], [u, p], [u, p, omega]), strict=True):
        _same(f.map(30), g.map(30), args)


def test_deep_chains_of_single_uses_are_split(tmp_path: Path) -> None:
    """A chain of 200 operations, each used once, is cut into expressions of at most
    MAX_DEPTH operations, and still computes the same."""
    x = ca.SX.sym("x")
    e = x
    for k in range(200):
        e = ca.sin(e) + 0.5 if k % 2 else e * 1.01
    f = ca.Function("chain", [x], [e])
    text = c_source.source([f])
    assert max(line.count("(") for line in text.splitlines()) <= 3 * c_source.MAX_DEPTH
    (g,) = _build([f], tmp_path)
    for value in (0.0, 0.3, -2.0):
        _same(f, g, [np.array([value])])


def test_an_operation_it_lacks_falls_back_to_casadis_generator() -> None:
    x = ca.SX.sym("x")
    f = ca.Function("lacks", [x], [ca.erfinv(x)])
    with pytest.raises(c_source.UnsupportedOperation, match="lacks"):
        c_source.source([f])

    assert "casadi_f0" in c_source.generated(f)  # CasADi's code


def test_an_operand_its_template_names_twice_is_computed_once() -> None:
    """x**2 and sign(x) name their operand twice: an inlined operand would be computed twice."""
    x = ca.SX.sym("x")
    f = ca.Function("twice", [x], [ca.vertcat(ca.sin(x) ** 2, ca.sign(ca.cos(x)))])
    text = c_source.source([f])
    assert text.count("sin(") == 1 and text.count("cos(") == 1
