"""C source of CasADi SX functions, each value used once written inside the expression using it.

CasADi's code generator writes one local variable per instruction of an SX function (39k for
the stance node's Hessian). Compiled at -O0, as the kernels are (-O1 takes minutes of
register allocation on such functions), every local is a store and a load. Here a value
with one use (about seven in eight of them) is written inside the C expression of its user,
so the compiler keeps it in a register: the same IEEE operations in the same order, so the
same numbers bit for bit as CasADi's virtual machine, about twice as fast at -O0, and a third
of the source to compile.

The functions follow CasADi's calling convention for external functions (``name``,
``name_n_in``, ``name_n_out``, ``name_sparsity_in/out``, ``name_work``), so ``ca.external``
loads them as it loads CasADi's own generated code.
"""

from __future__ import annotations

import math

import casadi as ca

# CasADi operation -> C template of its operands (each operand is parenthesized)
BINARY = {
    ca.OP_ADD: "{0}+{1}",
    ca.OP_SUB: "{0}-{1}",
    ca.OP_MUL: "{0}*{1}",
    ca.OP_DIV: "{0}/{1}",
    ca.OP_POW: "pow({0},{1})",
    ca.OP_CONSTPOW: "pow({0},{1})",
    ca.OP_FMIN: "fmin({0},{1})",
    ca.OP_FMAX: "fmax({0},{1})",
    ca.OP_ATAN2: "atan2({0},{1})",
    ca.OP_LT: "{0}<{1}",
    ca.OP_LE: "{0}<={1}",
    ca.OP_EQ: "{0}=={1}",
    ca.OP_NE: "{0}!={1}",
    ca.OP_AND: "{0}&&{1}",
    ca.OP_OR: "{0}||{1}",
    ca.OP_IF_ELSE_ZERO: "{0}?{1}:0.",
    ca.OP_COPYSIGN: "copysign({0},{1})",
}
UNARY = {
    ca.OP_ASSIGN: "{0}",
    ca.OP_NEG: "-{0}",
    ca.OP_SQ: "{0}*{0}",
    ca.OP_TWICE: "2.*{0}",
    ca.OP_INV: "1./{0}",
    ca.OP_SQRT: "sqrt({0})",
    ca.OP_SIN: "sin({0})",
    ca.OP_COS: "cos({0})",
    ca.OP_TAN: "tan({0})",
    ca.OP_EXP: "exp({0})",
    ca.OP_LOG: "log({0})",
    ca.OP_FABS: "fabs({0})",
    ca.OP_ASIN: "asin({0})",
    ca.OP_ACOS: "acos({0})",
    ca.OP_ATAN: "atan({0})",
    ca.OP_SINH: "sinh({0})",
    ca.OP_COSH: "cosh({0})",
    ca.OP_TANH: "tanh({0})",
    ca.OP_FLOOR: "floor({0})",
    ca.OP_CEIL: "ceil({0})",
    ca.OP_NOT: "!{0}",
    ca.OP_SIGN: "{0}<0?-1.:({0}>0?1.:{0})",
}
REPEATED = {ca.OP_SQ, ca.OP_SIGN}  # templates naming their operand twice
VERSION = "1"  # of the generated code: part of a cached library's key
MAX_DEPTH = 30  # deepest nesting of inlined operations in one expression

HEADER = """#include <math.h>
typedef double casadi_real;
typedef long long int casadi_int;
#define EXPORT __attribute__((visibility("default")))
"""


class UnsupportedOperation(ValueError):
    """The function uses an operation this generator does not write (use CasADi's)."""


def _program(f: ca.Function) -> list[tuple]:
    """The function's instructions on values (SSA): ("in", v, (arg, nz)), ("const", v, c),
    (op, v, operands) and ("out", (res, nz), v), v numbering the values in order."""
    op_of, inputs, outputs = f.instruction_id, f.instruction_input, f.instruction_output
    program, value_of, n = [], {}, 0  # value_of: work-vector slot -> value in it
    append = program.append
    for k in range(f.n_instructions()):
        op, i, o = op_of(k), inputs(k), outputs(k)
        if op in BINARY:
            append((op, n, (value_of[i[0]], value_of[i[1]])))
        elif op in UNARY:
            append((op, n, (value_of[i[0]],)))
        elif op == ca.OP_OUTPUT:
            append(("out", (o[0], o[1]), value_of[i[0]]))
            continue
        elif op == ca.OP_INPUT:
            append(("in", n, (i[0], i[1])))
        elif op == ca.OP_CONST:
            append(("const", n, f.instruction_constant(k)))
        else:
            raise UnsupportedOperation(f"{f.name()}: CasADi operation {op}")
        value_of[o[0]] = n
        n += 1
    return program


def _constant(c: float) -> str:
    if math.isnan(c):
        return "(NAN)"
    if math.isinf(c):
        return "(INFINITY)" if c > 0 else "(-INFINITY)"
    return f"({c!r})"


def _body(program: list[tuple]) -> list[str]:
    """The C statements: a local per value used more than once (or an input), the others
    written inside their user's expression, nested at most :data:`MAX_DEPTH` deep."""
    n = sum(1 for kind, _, _ in program if kind != "out")
    uses = [0] * n
    for kind, _, args in program:
        if kind == "out":
            uses[args] += 1
        elif kind not in ("in", "const"):
            for a in args:
                uses[a] += 2 if kind in REPEATED else 1
    templates = {op: f"({t})" for op, t in (BINARY | UNARY).items()}
    text = [""] * n  # per value: its C expression, or the name of its local
    depth = [0] * n  # per value: the operations nested in its text
    lines = []
    for kind, v, args in program:
        if kind == "out":
            res, nz = v
            lines.append(f"  if (res[{res}]) res[{res}][{nz}] = {text[args]};")
        elif kind == "in":
            arg, nz = args
            text[v] = f"a{v}"
            lines.append(f"  const casadi_real a{v} = arg[{arg}] ? arg[{arg}][{nz}] : 0;")
        elif kind == "const":
            text[v] = _constant(args)
        else:
            expression = templates[kind].format(*[text[a] for a in args])
            d = 1 + max([depth[a] for a in args])
            if uses[v] == 1 and d < MAX_DEPTH:
                text[v], depth[v] = expression, d
            else:
                text[v] = f"a{v}"
                lines.append(f"  const casadi_real a{v} = {expression};")
    return lines


def _sparsity(sp: ca.Sparsity) -> list[int]:
    """CasADi's compressed column storage: rows, columns, column offsets, row indices."""
    return [sp.size1(), sp.size2(), *sp.colind(), *sp.row()]


def _function(f: ca.Function) -> list[str]:
    name = f.name()
    lines = [f"EXPORT int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
             "casadi_real* w, int mem) {", *_body(_program(f)), "  return 0;", "}",
             f"EXPORT casadi_int {name}_n_in(void) {{ return {f.n_in()}; }}",
             f"EXPORT casadi_int {name}_n_out(void) {{ return {f.n_out()}; }}"]  # fmt: skip
    ports = (("in", f.n_in(), f.sparsity_in), ("out", f.n_out(), f.sparsity_out))
    for kind, count, pattern in ports:
        cases = []
        for i in range(count):
            numbers = _sparsity(pattern(i))
            lines.append(f"static const casadi_int {name}_{kind}{i}[{len(numbers)}] = "
                         f"{{{', '.join(map(str, numbers))}}};")  # fmt: skip
            cases.append(f"  if (i == {i}) return {name}_{kind}{i};")
        lines += [f"EXPORT const casadi_int* {name}_sparsity_{kind}(casadi_int i) {{", *cases,
                  "  return 0;", "}"]  # fmt: skip
    lines += [f"EXPORT int {name}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, "
              "casadi_int* sz_w) {",
              f"  if (sz_arg) *sz_arg = {f.n_in()};", f"  if (sz_res) *sz_res = {f.n_out()};",
              "  if (sz_iw) *sz_iw = 0;", "  if (sz_w) *sz_w = 0;", "  return 0;", "}"]  # fmt: skip
    return lines


def source(functions: list[ca.Function]) -> str:
    """One C file defining each (SX) function under its name; :class:`UnsupportedOperation`
    when one uses an operation not in :data:`BINARY` or :data:`UNARY`."""
    parts = [HEADER]
    for f in functions:
        if not f.is_a("SXFunction"):
            raise UnsupportedOperation(f"{f.name()} is not an SX function")
        parts.append("\n".join(_function(f)))
    return "\n".join(parts) + "\n"


def generated(function: ca.Function) -> str:
    """The C source of one function: :func:`source`, or CasADi's generator for a function
    it does not write (an operation it lacks, or not an SX function)."""
    try:
        return source([function])
    except UnsupportedOperation:
        generator = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
        generator.add(function)
        return generator.dump()
