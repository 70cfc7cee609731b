"""motor_design.symbolic: CasADi expressions run as numpy code. The reference is CasADi's own
evaluator (``Function.map``) on the same points; the field-weakening solver's derivatives come
through here, so each operation it can meet is checked, and one it cannot run must refuse."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from motor_design.symbolic import numpy_function

x, y = ca.SX.sym("x"), ca.SX.sym("y")
EXPRESSIONS = {
    "arithmetic": x + y - x * y / (1 + y * y) - 3.0,
    "powers": ca.fabs(x) ** 0.75 + ca.fabs(y) ** x / 4 + x**2 + ca.sqrt(ca.fabs(x) + 1) + 1 / (x * x + 1),
    "transcendental": ca.sin(x) * ca.cos(y) + ca.exp(-x * x) + ca.log(1 + y * y) + ca.atan2(x, y) + ca.tan(x / 4) + ca.atan(y),
    "min_max_sign": ca.fmax(x, 0.1) * ca.fmin(y, -0.2) + ca.sign(x) + ca.floor(y) + ca.ceil(x) + ca.hypot(x, y),
    "comparisons": ca.if_else(x < y, x, y) + ca.if_else(x <= 0.5, 1.0, 2.0) + (x == y) + ca.ne(x, 0.5) + ca.logic_and(x > 0, y > 0) + ca.logic_or(x > 0, y < 0) + ca.logic_not(x > 0),
    "copysign": ca.copysign(x, y),
}  # fmt: skip
DERIVED = {name: ca.Function(name, [x, y], [e, ca.jacobian(e, x), ca.jacobian(ca.jacobian(e, x), y)]) for name, e in EXPRESSIONS.items()}

finite = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)


@pytest.mark.parametrize("name", list(DERIVED))
@settings(max_examples=25, deadline=None)
@given(a=arrays(float, 17, elements=finite), b=arrays(float, 17, elements=finite))
def test_every_operation_matches_casadis_own_evaluation(name, a, b):
    """Values and two derivatives (CasADi's AD) of each expression on 17 random points: equal to
    CasADi's evaluation to 1e-12 relative (the same operations in the same order; the libm
    calls may differ in the last bits)."""
    f = DERIVED[name]
    with np.errstate(all="ignore"):
        ours = numpy_function(f)(a, b)
        theirs = [np.asarray(o).ravel() for o in f.map(a.size)(a[None, :], b[None, :])]
    for o, t in zip(ours, theirs):
        np.testing.assert_allclose(o, t, rtol=1e-12, atol=1e-12, equal_nan=True)


def test_inputs_broadcast_and_zero_outputs_have_the_shape():
    """Inputs broadcast like numpy's; a structurally zero output (d/dy of x^2) and a constant are
    arrays of the broadcast shape; an input passed through is a copy, not the caller's array."""
    f = numpy_function(ca.Function("f", [x, y], [x * x, ca.jacobian(x * x, y), ca.SX(2.5), x]))
    a = np.linspace(0, 1, 3)[:, None]
    b = np.linspace(0, 1, 4)[None, :]
    sq, zero, const, same = f(a, b)
    assert sq.shape == zero.shape == const.shape == same.shape == (3, 4)
    assert np.all(zero == 0) and np.all(const == 2.5)
    np.testing.assert_array_equal(sq, np.broadcast_to(a * a, (3, 4)))
    xs = np.arange(4.0)
    out = numpy_function(ca.Function("g", [x], [x]))(xs)[0]
    out[0] = 99.0
    assert xs[0] == 0.0


def test_every_operation_of_the_table_is_exercised_above():
    """The check above covers each operation the module can translate (an untested entry of the
    table is a translation nobody has compared)."""
    from motor_design import symbolic

    used = {f.instruction_id(k) for f in DERIVED.values() for k in range(f.n_instructions())}
    assert set(symbolic._BINARY) | set(symbolic._UNARY) <= used


def test_an_unknown_operation_is_refused_when_built():
    """An operation without a numpy form (erf here) raises at build time, naming it."""
    with pytest.raises(NotImplementedError, match="operation"):
        numpy_function(ca.Function("e", [x], [ca.erf(x)]))


def test_only_scalar_inputs_and_outputs():
    v = ca.SX.sym("v", 2)
    with pytest.raises(ValueError, match="input i0"):
        numpy_function(ca.Function("h", [v], [v[0]]))
    with pytest.raises(ValueError, match="output"):
        numpy_function(ca.Function("h", [x], [ca.vertcat(x, x)]))
