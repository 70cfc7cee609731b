"""CasADi expressions evaluated on numpy arrays.

The field-weakening solver writes the machine's model once, as plain arithmetic that works on
numpy arrays and on CasADi symbols alike, and takes every derivative it needs from CasADi's
automatic differentiation (its expression graph with common subexpressions shared). CasADi's
own evaluator works point by point (about 0.7 us a point for a hundred operations: its
``map`` over 1e5 points takes 70 ms where numpy takes a few); the solver evaluates the same
expressions on arrays of 1e4-1e6 points at once. :func:`numpy_function` therefore turns a
CasADi ``Function`` of scalar inputs and outputs into Python source, one numpy operation per
CasADi instruction (``Function.instruction_id/input/output/constant``, CasADi's public API for
code generation), compiled once. Inputs broadcast against each other like numpy's; an output
that is structurally zero is an array of zeros.

An operation this module does not know raises ``NotImplementedError`` when the function is
built, never a wrong number when it runs; ``tests/test_symbolic.py`` compares every supported
operation with CasADi's own evaluation.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["numpy_function"]

_BINARY = {
    ca.OP_ADD: "({a} + {b})",
    ca.OP_SUB: "({a} - {b})",
    ca.OP_MUL: "({a} * {b})",
    ca.OP_DIV: "({a} / {b})",
    ca.OP_POW: "np.power({a}, {b})",
    ca.OP_CONSTPOW: "np.power({a}, {b})",
    ca.OP_FMAX: "np.maximum({a}, {b})",
    ca.OP_FMIN: "np.minimum({a}, {b})",
    ca.OP_ATAN2: "np.arctan2({a}, {b})",
    ca.OP_HYPOT: "np.hypot({a}, {b})",
    ca.OP_COPYSIGN: "np.copysign({a}, {b})",
    ca.OP_LT: "np.less({a}, {b}).astype(float)",
    ca.OP_LE: "np.less_equal({a}, {b}).astype(float)",
    ca.OP_EQ: "np.equal({a}, {b}).astype(float)",
    ca.OP_NE: "np.not_equal({a}, {b}).astype(float)",
    ca.OP_AND: "np.logical_and({a}, {b}).astype(float)",
    ca.OP_OR: "np.logical_or({a}, {b}).astype(float)",
    ca.OP_IF_ELSE_ZERO: "np.where({a} != 0, {b}, 0.0)",
}
_UNARY = {
    ca.OP_NEG: "(-{a})",
    ca.OP_SQ: "({a} * {a})",
    ca.OP_TWICE: "(2.0 * {a})",
    ca.OP_INV: "(1.0 / {a})",
    ca.OP_SQRT: "np.sqrt({a})",
    ca.OP_EXP: "np.exp({a})",
    ca.OP_LOG: "np.log({a})",
    ca.OP_SIN: "np.sin({a})",
    ca.OP_COS: "np.cos({a})",
    ca.OP_TAN: "np.tan({a})",
    ca.OP_ATAN: "np.arctan({a})",
    ca.OP_FABS: "np.abs({a})",
    ca.OP_SIGN: "np.sign({a})",
    ca.OP_FLOOR: "np.floor({a})",
    ca.OP_CEIL: "np.ceil({a})",
    ca.OP_NOT: "np.logical_not({a}).astype(float)",
}


def _fit(y, shape, inputs):
    """An output as a float array of the broadcast shape; a constant, or an input passed
    through, is copied rather than aliased."""
    if isinstance(y, np.ndarray) and y.shape == shape and y.dtype == float and not any(y is x for x in inputs):
        return y
    return np.array(np.broadcast_to(y, shape), dtype=float)


def numpy_function(f: ca.Function):
    """``f`` (a CasADi SX ``Function`` whose inputs and outputs are scalars) as a Python
    function of numpy arrays: ``g(*inputs) -> tuple of arrays`` (broadcast shape)."""
    if not f.is_a("SXFunction"):
        f = f.expand()
    for k in range(f.n_in()):
        if f.nnz_in(k) != 1 or f.size1_in(k) * f.size2_in(k) != 1:
            raise ValueError(f"numpy_function: input {f.name_in(k)} of {f.name()} is not a scalar")
    for k in range(f.n_out()):
        if f.size1_out(k) * f.size2_out(k) != 1:
            raise ValueError(f"numpy_function: output {f.name_out(k)} of {f.name()} is not a scalar")
    args = [f"x{k}" for k in range(f.n_in())]
    lines = [f"def {f.name()}({', '.join(args)}):"]
    outs = ["_zero"] * f.n_out()
    for k in range(f.n_instructions()):
        op, i_in, i_out = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            lines.append(f"    w{i_out[0]} = x{i_in[0]}")
        elif op == ca.OP_OUTPUT:
            name = f"y{i_out[0]}"
            lines.append(f"    {name} = w{i_in[0]}")
            outs[i_out[0]] = name
        elif op == ca.OP_CONST:
            lines.append(f"    w{i_out[0]} = {float(f.instruction_constant(k))!r}")
        elif op in _BINARY:
            lines.append(f"    w{i_out[0]} = " + _BINARY[op].format(a=f"w{i_in[0]}", b=f"w{i_in[1]}"))
        elif op in _UNARY:
            lines.append(f"    w{i_out[0]} = " + _UNARY[op].format(a=f"w{i_in[0]}"))
        else:
            raise NotImplementedError(f"numpy_function: CasADi operation {op} in {f.name()} has no numpy form here")
    shape = "np.broadcast_shapes(" + "".join(f"np.shape({a}), " for a in args) + ")"
    lines.append(f"    _shape = {shape}")
    lines.append(f"    _inputs = ({''.join(a + ', ' for a in args)})")
    lines.append("    return (" + "".join(f"_fit({o}, _shape, _inputs), " for o in outs) + ")")
    source = "\n".join(lines).replace("_zero", "0.0")
    scope = {"np": np, "nan": np.nan, "inf": np.inf, "_fit": _fit}
    exec(compile(source, f"<casadi {f.name()}>", "exec"), scope)  # noqa: S102 - our own generated source, no input text
    g = scope[f.name()]
    g.source = source
    return g
