"""Field weakening on the circle diagram (seed 3.5.1-3.5.2).

The steady-state dq model in the amplitude-invariant frame (seed eqs 3.62-3.71 converted,
seed-guide erratum 7), electrical speed w = p w_m:

    v_d = R i_d - w L_q i_q,    v_q = R i_q + w (L_d i_d + psi_m)          (eq 3.67)
    T_em = 3/2 p (psi_m i_q + (L_d - L_q) i_d i_q)                          (eq 3.66)
    current limit  i_d^2 + i_q^2 <= i_max^2                                (eq 3.74)
    voltage limit  v_d^2 + v_q^2 <= V_max^2  (the ellipse with R_s, eq 3.71)

Iron loss (seed eq 3.92) is a drag torque T_fe = P_fe / w_m that the electromagnetic torque
must also supply: T_shaft = T_em - T_fe. The tooth and yoke flux densities follow the
air-gap flux linkage, B = B_0 |psi_gap| / psi_m with psi_gap = (psi_m + k_m L_d i_d,
k_m L_q i_q), k_m the air-gap share of the inductance (B_0: no-load flux densities of the
design). Every optimum below is an optimum of the shaft torque, drag included.

How it is solved (vectorised over all points). The model is written once, as plain arithmetic
(``electromagnetic_torque``, ``dq_voltage``, ``_drag_of``) that numpy evaluates and CasADi
traces: every derivative the solver uses (the torque and the voltage along the circle and the
ellipse, the torque's gradient and Hessian) is CasADi's automatic differentiation of those
functions, evaluated on numpy arrays (``motor_design.symbolic``); the roots are found by
bracketing in numpy. At one speed the currents allowed are the disc |i| <= I intersected with
the inside of the voltage ellipse: a convex set, so the shaft torques it gives form one
interval, and a torque is feasible exactly when it lies between the motoring and the
generating envelope of that current. The ends of the interval
lie on the boundary of the set (T_em has no interior maximum, and T_em - T_fe one only where
the drag changes with the current as fast as the torque, dT_fe/di_q = 3/2 p psi_m for an SPM;
real iron is two orders below: 0.4 % of it for the 400 V example at 100 krpm), at one of

    1  MTPA            a stationary point of the torque on the current circle, inside the ellipse
    2  current+voltage an intersection of the circle and the ellipse
    3  MTPV            a stationary point of the torque on the ellipse, inside the circle
    0  infeasible      no current within the limit meets the voltage limit

The circle is parametrised by the current angle, the ellipse by the angle t of the voltage
vector, i = Z^-1 (V (cos t, sin t) - v(0)), Z = dv/di = [[R, -w L_q], [w L_d, R]]. The
stationary points are roots of the torque's derivative along the curve; they are bracketed
by its sign changes on a fixed grid and polished by Newton steps kept inside the bracket
(bisection when a step leaves it). The intersections are roots of |v|^2 - V^2 along the
circle, bracketed between its extrema (between two consecutive extrema it is monotone, so
each piece holds at most one root and two roots near a tangency, the last speeds a current
reaches, are never lost between samples). The envelope is the best feasible candidate, so
every value it reports is the torque of a point that meets both limits.

For a requested shaft torque the minimum-current point is the minimum-current point of the
torque curve (MTPA, mode 1) when it is inside the voltage limit, else the intersection of the
torque curve with the ellipse of least current (mode 2): the roots of T(t) - T_req along
the ellipse, bracketed between the extrema of T(t) (the MTPV points of that speed). The point
is feasible when its current is within the limit; infeasible points are NaN.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import casadi as ca
import numpy as np

from .symbolic import numpy_function

__all__ = [
    "DQMachine",
    "Envelope",
    "OperatingPoints",
    "envelope",
    "operating_points",
    "mtpa_current",
    "base_speed",
    "voltage_ellipse",
    "characteristic_current",
    "electromagnetic_torque",
    "dq_voltage",
    "iron_drag_torque",
    "torque_from_flux",
    "voltage_from_flux",
    "drag_from_flux",
    "IRON_FIELDS",
]

N_CIRCLE = 32  # samples of a derivative along the current circle (its roots: at most 4 without iron)
N_ELLIPSE = 64  # along the voltage ellipse (once per speed)
K_ROOTS = 8  # roots kept per curve (trigonometric polynomials of degree 2 have at most 4)
XTOL = 1e-13  # rad, root polish
MAX_ITER = 80  # polish steps (Newton, or bisection when Newton leaves the bracket)
V_TOL = 1e-10  # relative |v|^2 accepted on the voltage limit
I_TOL = 1e-10  # relative |i|^2 accepted on the current limit
TWO_PI = 2 * np.pi
# the fields of a machine's iron loss (eq 3.92), shared by DQMachine and flux_map.FluxMapMachine
IRON_FIELDS = ("mass_teeth", "mass_yoke", "B_teeth", "B_yoke", "magnetizing_fraction", "k_h", "alpha", "k_e", "k_a")


@dataclass(frozen=True)
class DQMachine:
    """A PM synchronous machine as the dq model sees it (SI, amplitude-invariant).

    ``i_max`` is the peak phase current at the current density ``current_density_max``
    [A/m^2 rms]; other current densities scale the current limit in proportion. The iron
    fields may be zero (no iron loss).
    """

    pole_pairs: int
    R_s: float
    L_d: float
    L_q: float
    psi_m: float
    V_max: float  # peak phase voltage
    i_max: float  # peak phase current
    current_density_max: float  # A/m^2 rms at i_max
    speed_max: float  # rad/s mechanical
    mass_teeth: float = 0.0  # kg
    mass_yoke: float = 0.0  # kg
    B_teeth: float = 0.0  # T at no load
    B_yoke: float = 0.0  # T at no load
    magnetizing_fraction: float = 1.0  # k_m
    k_h: float = 0.0
    alpha: float = 2.0
    k_e: float = 0.0
    k_a: float = 0.0

    @property
    def has_iron(self) -> bool:
        return self.mass_teeth + self.mass_yoke > 0 and (self.k_h + self.k_e + self.k_a) > 0


def torque_from_flux(pole_pairs, psi_d, psi_q, i_d, i_q):
    """T_em = 3/2 p (psi_d i_q - psi_q i_d) [N m]: the torque of any dq machine from its flux
    linkages (amplitude-invariant frame; seed eq 3.66 is its linear case). Plain arithmetic on
    scalars, numpy arrays or CasADi symbols."""
    return 1.5 * pole_pairs * (psi_d * i_q - psi_q * i_d)


def voltage_from_flux(R_s, w_elec, psi_d, psi_q, i_d, i_q):
    """Steady-state (v_d, v_q) [V] of any dq machine from its flux linkages:
    v_d = R i_d - w psi_q, v_q = R i_q + w psi_d (seed eq 3.67 is its linear case)."""
    return R_s * i_d - w_elec * psi_q, R_s * i_q + w_elec * psi_d


def electromagnetic_torque(pole_pairs, psi_m, L_d, L_q, i_d, i_q):
    """T_em = 3/2 p (psi_m i_q + (L_d - L_q) i_d i_q) [N m] (seed eq 3.66 in the amplitude-invariant
    frame): :func:`torque_from_flux` of the linear flux linkages, multiplied out (the one
    definition the solver uses)."""
    return 1.5 * pole_pairs * (psi_m * i_q + (L_d - L_q) * i_d * i_q)


def dq_voltage(R_s, L_d, L_q, psi_m, w_elec, i_d, i_q):
    """Steady-state (v_d, v_q) [V] of the dq model with the stator resistance (seed eq 3.67):
    :func:`voltage_from_flux` of psi_d = L_d i_d + psi_m, psi_q = L_q i_q."""
    return voltage_from_flux(R_s, w_elec, L_d * i_d + psi_m, L_q * i_q, i_d, i_q)


def characteristic_current(m: DQMachine) -> float:
    """psi_m / L_d [A]: the centre of the voltage ellipses (eq 3.88)."""
    return m.psi_m / m.L_d


def mtpa_current(m: DQMachine, current):
    """MTPA point (i_d, i_q) of the electromagnetic torque for a current amplitude [A] (closed
    form, positive i_q; with iron the envelope maximises the shaft torque instead)."""
    current = np.asarray(current, dtype=float)
    d = m.L_q - m.L_d
    i_d = -2 * d * current**2 / (m.psi_m + np.sqrt(m.psi_m**2 + 8 * d**2 * current**2))
    return i_d, np.sqrt(np.maximum(current**2 - i_d**2, 0.0))


def voltage_ellipse(m: DQMachine, speed_mech: float, n: int = 361):
    """The voltage limit |v| = V_max in the current plane at ``speed_mech`` [rad/s] (eq
    3.71 with R_s): i = Z^-1 (V (cos t, sin t) - v(0)), Z = dv/di = [[R, -w L_q], [w L_d, R]]."""
    t = np.linspace(0, 2 * np.pi, n)
    i_d, i_q, det = _run(_model(m).ellipse_point, t, m.pole_pairs * float(speed_mech))
    if not det[0] > 0:
        raise ValueError(f"voltage_ellipse: speed {speed_mech!r} rad/s: no ellipse at standstill without resistance")
    return i_d, i_q


# --------------------------------------------------------------------------- the shaft torque


def _iron_coefficients(m: DQMachine, speed):
    """(c_h, c_e, c_a) [N m] with T_fe = c_h Q^(alpha/2) + c_e Q + c_a Q^(3/4), Q = |psi_gap / psi_m|^2:
    Bertotti's three terms (eq 3.92) of teeth and yoke divided by w_m; zero at standstill."""
    wm = np.asarray(speed, float)
    per_rad = m.pole_pairs / (2 * np.pi)  # d f / d w_m
    f = np.maximum(wm, 0.0) * per_rad
    on = np.where(wm > 0, per_rad, 0.0)
    mt, my = m.mass_teeth, m.mass_yoke
    c_h = on * m.k_h * (mt * m.B_teeth**m.alpha + my * m.B_yoke**m.alpha)
    c_e = on * m.k_e * f * (mt * m.B_teeth**2 + my * m.B_yoke**2)
    c_a = on * m.k_a * np.sqrt(f) * (mt * m.B_teeth**1.5 + my * m.B_yoke**1.5)
    return c_h, c_e, c_a


def iron_drag_torque(m: DQMachine, i_d, i_q, speed):
    """T_fe = P_fe / w_m [N m] at the currents (i_d, i_q) [A] and the mechanical speed [rad/s]."""
    i_d, i_q, speed = np.broadcast_arrays(*(np.asarray(x, float) for x in (i_d, i_q, speed)))
    if not m.has_iron:
        return np.zeros(i_d.shape)
    return _drag_of(m, _iron_coefficients(m, speed), i_d, i_q)


def _maximum(a, b):
    symbolic = isinstance(a, ca.SX) or isinstance(b, ca.SX)
    return ca.fmax(a, b) if symbolic else np.maximum(a, b)


def drag_from_flux(m, co, psi_d, psi_q):
    """The iron drag T_fe = c_h Q^(alpha/2) + c_e Q + c_a Q^(3/4) [N m] of a machine with flux
    linkages (psi_d, psi_q): Q = |psi_gap / psi_m|^2, the air-gap flux linkage psi_gap = psi_m +
    k_m (psi - psi_m) on the d axis and k_m psi_q on the q axis (k_m the air-gap share of the
    inductance, ``co`` from :func:`_iron_coefficients`). ``m`` is any machine with psi_m,
    magnetizing_fraction, alpha and k_a (:class:`DQMachine`, or a flux-table machine). Plain
    arithmetic: the one definition, evaluated on numpy arrays and traced by CasADi."""
    c_h, c_e, c_a = co
    km, psi = m.magnetizing_fraction, m.psi_m
    Q = _maximum(((psi + km * (psi_d - psi)) ** 2 + (km * psi_q) ** 2) / psi**2, 1e-300)
    h = m.alpha / 2
    drag = c_h * (Q if h == 1 else Q**h) + c_e * Q
    return drag + c_a * Q**0.75 if m.k_a else drag


def _drag_of(m: DQMachine, co, i_d, i_q):
    """:func:`drag_from_flux` of the linear machine: psi_gap = (psi_m + k_m L_d i_d, k_m L_q i_q)."""
    return drag_from_flux(m, co, m.psi_m + m.L_d * i_d, m.L_q * i_q)


def _shaft_of(m: DQMachine, co, i_d, i_q):
    """Shaft torque T_em - T_fe [N m]; ``co`` None: a machine without iron loss."""
    t_em = electromagnetic_torque(m.pole_pairs, m.psi_m, m.L_d, m.L_q, i_d, i_q)
    return t_em if co is None else t_em - _drag_of(m, co, i_d, i_q)


class _Model(NamedTuple):
    """The model's functions with the derivatives the solver needs, by CasADi's automatic
    differentiation of :func:`_shaft_of` and :func:`dq_voltage`, as numpy functions
    (:func:`motor_design.symbolic.numpy_function`); ``c`` stands for the iron coefficients
    (c_h, c_e, c_a) of :func:`_iron_coefficients`, per speed.

    - ``circle_torque(th, r, *c) -> (T, dT/dth, d2T/dth2)`` on the current circle i = r (cos th, sin th);
    - ``circle_voltage(th, r, w) -> (g, dg/dth, d2g/dth2)``, g = |v|^2 - V_max^2 there;
    - ``ellipse(t, w, *c) -> (i_d, i_q, T, dT/dt, d2T/dt2, det Z)`` on the voltage ellipse
      i = Z^-1 (V_max (cos t, sin t) - v(0)), Z = dv/di (it exists where det Z > 0);
    - ``ellipse_point(t, w) -> (i_d, i_q, det Z)``;
    - ``shaft(i_d, i_q, *c) -> (T, dT/di_d, dT/di_q, d2T/di_d2, d2T/di_d di_q, d2T/di_q2)``.
    """

    circle_torque: object
    circle_voltage: object
    ellipse: object
    ellipse_point: object
    shaft: object


@functools.lru_cache(maxsize=128)
def _model(m: DQMachine) -> _Model:
    """The compiled functions of one machine (its constants folded in), built once."""
    th, r, w, t, i_d, i_q = (ca.SX.sym(n) for n in ("th", "r", "w", "t", "i_d", "i_q"))
    c = [ca.SX.sym(n) for n in ("c_h", "c_e", "c_a")]
    co = tuple(c) if m.has_iron else None

    def along(expr, x):
        d1 = ca.jacobian(expr, x)
        return [expr, d1, ca.jacobian(d1, x)]

    cd, cq = r * ca.cos(th), r * ca.sin(th)
    vd, vq = dq_voltage(m.R_s, m.L_d, m.L_q, m.psi_m, w, cd, cq)
    i = ca.vertcat(i_d, i_q)
    v = ca.vertcat(*dq_voltage(m.R_s, m.L_d, m.L_q, m.psi_m, w, i_d, i_q))
    Z = ca.jacobian(v, i)
    v0 = ca.substitute(v, i, ca.SX.zeros(2))
    det = Z[0, 0] * Z[1, 1] - Z[0, 1] * Z[1, 0]
    rhs = m.V_max * ca.vertcat(ca.cos(t), ca.sin(t)) - v0
    ed = (Z[1, 1] * rhs[0] - Z[0, 1] * rhs[1]) / det
    eq = (Z[0, 0] * rhs[1] - Z[1, 0] * rhs[0]) / det
    T = _shaft_of(m, co, i_d, i_q)
    grad = ca.gradient(T, i)
    H = ca.jacobian(grad, i)
    fn = ca.Function
    return _Model(
        numpy_function(fn("circle_torque", [th, r, *c], along(_shaft_of(m, co, cd, cq), th))),
        numpy_function(fn("circle_voltage", [th, r, w], along(vd**2 + vq**2 - m.V_max**2, th))),
        numpy_function(fn("ellipse", [t, w, *c], [ed, eq, *along(_shaft_of(m, co, ed, eq), t), det])),
        numpy_function(fn("ellipse_point", [t, w], [ed, eq, det])),
        numpy_function(fn("shaft", [i_d, i_q, *c], [T, grad[0], grad[1], H[0, 0], H[0, 1], H[1, 1]])),
    )  # fmt: skip


def _c(co, k=None, col=False):
    """The iron coefficients as arguments of the compiled functions: rows ``k``, as a column, or
    zeros for a machine without iron."""
    if co is None:
        return (0.0, 0.0, 0.0)
    out = tuple(np.asarray(x, float) for x in co)
    if k is not None:
        out = tuple(x[k] for x in out)
    return tuple(x[:, None] for x in out) if col else out


def _run(f, *args):
    """A compiled function, its floating-point warnings off (NaN padding and the rows where the
    ellipse does not exist are masked by the caller)."""
    with np.errstate(all="ignore"):
        return f(*args)


# --------------------------------------------------------------------------- periodic roots


def _polish(fun, rows, lo, hi, f_lo, xtol=XTOL):
    """Roots in the brackets [lo, hi] (a sign change, or a zero at an end) of ``fun(x, rows) ->
    (value, slope)``: Newton steps, bisection when a step leaves the bracket, to ``xtol``."""
    lo, hi, f_lo = lo.copy(), hi.copy(), f_lo.copy()
    x = 0.5 * (lo + hi)
    active = np.arange(x.size)
    for _ in range(MAX_ITER):
        if active.size == 0:
            break
        xa = x[active]
        v, dv = fun(xa, rows[active])
        right = np.sign(v) == np.sign(f_lo[active])  # the root is to the right of xa
        a = np.where(right, xa, lo[active])
        b = np.where(right, hi[active], xa)
        f_lo[active] = np.where(right, v, f_lo[active])
        with np.errstate(divide="ignore", invalid="ignore"):
            step = v / dv
        xn = xa - step
        newton = (xn >= a) & (xn <= b)  # inclusive: at the root the step lands on the end just moved there
        xn = np.where(v == 0, xa, np.where(newton, xn, 0.5 * (a + b)))
        lo[active], hi[active], x[active] = a, b, xn
        done = (newton & (np.abs(step) <= xtol)) | (v == 0) | (b - a <= xtol)
        active = active[~done]
    return x


def _place(rows, values, n, k=K_ROOTS):
    """Scatter per-row values (rows ascending, values in order within a row) into (n, k), NaN padded."""
    out = np.full((n, k), np.nan)
    if rows.size:
        start = np.searchsorted(rows, rows, side="left")
        slot = np.arange(rows.size) - start
        keep = slot < k
        out[rows[keep], slot[keep]] = values[keep]
    return out


def _grid_roots(fun, n, grid, scale):
    """All roots of the 2 pi-periodic ``fun(t, rows) -> (value, slope)`` of n rows: sign changes
    on ``grid`` (values below ``scale`` 1e-13 count as zero), polished. (n, K_ROOTS), sorted."""
    rows_all = np.arange(n)
    vals = fun(grid[None, :], rows_all[:, None])[0]
    vals = np.where(np.abs(vals) <= 1e-13 * scale[:, None], 0.0, vals)
    pos = vals > 0
    change = pos != np.roll(pos, -1, axis=1)
    rows, j = np.nonzero(change)
    lo = grid[j]
    hi = np.where(j + 1 < grid.size, grid[(j + 1) % grid.size], grid[0] + TWO_PI)
    x = _polish(fun, rows, lo, hi, vals[rows, j])
    return _place(rows, x, n)


def _piece_roots(fun, E, FE, target):
    """Roots of fun(t, rows) - target between consecutive extrema E (n, K, sorted, NaN padded)
    with values FE: on each piece the function is monotone, so a sign change brackets its one root."""
    n, K = E.shape
    count = np.sum(np.isfinite(E), axis=1)
    j = np.arange(K)[None, :]
    wrap = j + 1 >= count[:, None]
    nxt = np.where(wrap, 0, j + 1)
    end = np.take_along_axis(E, nxt, 1) + np.where(wrap, TWO_PI, 0.0)
    f_a = FE - target[:, None]
    f_b = np.take_along_axis(FE, nxt, 1) - target[:, None]
    valid = (j < count[:, None]) & (count[:, None] >= 2) & (f_a * f_b <= 0)
    rows, jj = np.nonzero(valid)
    x = _polish(lambda t, r: fun(t, r, target[r]), rows, E[rows, jj], end[rows, jj], f_a[rows, jj])
    return _place(rows, x, n)


def _torque_scale(m: DQMachine, current):
    return 1.5 * m.pole_pairs * (m.psi_m + abs(m.L_d - m.L_q) * current) * np.maximum(current, 1e-12 * m.i_max)


def _circle_intersections(m: DQMachine, w, r):
    """Angles (n, K) where the circle of radius r meets the voltage ellipse."""
    scale = 2 * (m.V_max + (abs(m.R_s) + w * max(m.L_d, m.L_q)) * r + w * m.psi_m) * (abs(m.R_s) + w * max(m.L_d, m.L_q)) * r
    cv = _model(m).circle_voltage
    ext = _grid_roots(lambda t, k: _run(cv, t, r[k], w[k])[1:], w.size, _grid(N_CIRCLE), scale)
    g_ext = _run(cv, ext, r[:, None], w[:, None])[0]

    def fun(t, k, target):
        g, g1, _ = _run(cv, t, r[k], w[k])
        return g - target, g1

    return _piece_roots(fun, ext, g_ext, np.zeros(w.size))


def _grid(n):
    return np.linspace(0.0, TWO_PI, n, endpoint=False) + 0.1234  # off the axes (exact zeros there)


def _circle_stationary(m: DQMachine, wm, r, co):
    """Stationary points (i_d, i_q), (n, K), of the shaft torque on the circle of radius r."""
    d = m.L_d - m.L_q
    if co is None:  # 2 d r c^2 + psi c - d r = 0 in c = cos(theta): the two MTPA loci
        c1 = 2 * d * r / (m.psi_m + np.sqrt(m.psi_m**2 + 8 * d**2 * r**2))
        with np.errstate(divide="ignore"):
            c2 = np.where(c1 != 0, -0.5 / np.where(c1 != 0, c1, 1.0), np.inf)
        c = np.stack([c1, c1, c2, c2], axis=1)
        sn = np.sqrt(np.maximum(1 - c**2, 0.0)) * np.array([1, -1, 1, -1])
        ok = np.abs(c) <= 1
        return np.where(ok, r[:, None] * c, np.nan), np.where(ok, r[:, None] * sn, np.nan)
    scale = _torque_scale(m, r)

    ct = _model(m).circle_torque

    def fun(t, k):
        return _run(ct, t, r[k], *_c(co, k))[1:]

    th = _grid_roots(fun, wm.size, _grid(N_CIRCLE), scale)
    return r[:, None] * np.cos(th), r[:, None] * np.sin(th)


def _ellipse_stationary(m: DQMachine, wm):
    """MTPV candidates per speed: stationary points (angles t, (n, K), sorted) of the shaft
    torque along the voltage ellipse and their torques; NaN where the ellipse does not exist."""
    w = m.pole_pairs * wm
    co = _iron_coefficients(m, wm) if m.has_iron else None
    det = _run(_model(m).ellipse_point, 0.0, w)[2]
    ok = det > 0
    scale = _torque_scale(m, m.i_max + m.V_max / np.sqrt(np.where(ok, det, 1.0)))  # i_max + ellipse size
    el = _model(m).ellipse

    def fun(t, k):
        return _run(el, t, w[k], *_c(co, k))[3:5]

    t = _grid_roots(fun, wm.size, _grid(N_ELLIPSE), scale)
    t = np.where(ok[:, None], t, np.nan)
    return t, _run(el, t, w[:, None], *_c(co, col=True))[2]


# --------------------------------------------------------------------------- envelope


@dataclass(frozen=True)
class Envelope:
    """Torque limit against speed for one or more current limits (arrays of equal shape)."""

    speed: np.ndarray  # rad/s
    current: np.ndarray  # A peak limit
    i_d: np.ndarray
    i_q: np.ndarray
    torque_em: np.ndarray  # N m, electromagnetic
    torque: np.ndarray  # N m, at the shaft (T_em - T_fe), signed
    p_iron: np.ndarray  # W
    mode: np.ndarray  # int8: 1 MTPA, 2 current+voltage, 3 MTPV, 0 none (the other fields 0)

    @property
    def power(self) -> np.ndarray:
        """Shaft power [W]."""
        return self.torque * self.speed


def _unique_speeds(wm):
    u, inv = np.unique(wm, return_inverse=True)
    return u, inv.ravel()


def _envelope_points(m: DQMachine, wm, I, s: float):
    """(i_d, i_q, mode) of the largest s * T_shaft over the feasible currents, per row."""
    n, w = wm.size, m.pole_pairs * wm
    co = _iron_coefficients(m, wm) if m.has_iron else None
    co_col = None if co is None else _c(co, col=True)
    # 1: stationary points on the circle, inside the ellipse
    d1, q1 = _circle_stationary(m, wm, I, co)
    vd, vq = dq_voltage(m.R_s, m.L_d, m.L_q, m.psi_m, w[:, None], d1, q1)
    ok1 = vd**2 + vq**2 <= m.V_max**2 * (1 + V_TOL)
    # 2: intersections of circle and ellipse
    th = _circle_intersections(m, w, I)
    d2, q2 = I[:, None] * np.cos(th), I[:, None] * np.sin(th)
    ok2 = np.isfinite(th)
    # 3: stationary points on the ellipse (once per speed), inside the circle
    u, inv = _unique_speeds(wm)
    t3 = _ellipse_stationary(m, u)[0][inv]
    d3, q3, _ = _run(_model(m).ellipse_point, t3, w[:, None])
    ok3 = np.isfinite(t3) & (d3**2 + q3**2 <= I[:, None] ** 2 * (1 + I_TOL))
    i_d, i_q = np.concatenate([d1, d2, d3], axis=1), np.concatenate([q1, q2, q3], axis=1)
    ok = np.concatenate([ok1, ok2, ok3], axis=1)
    family = np.repeat([1, 2, 3], [d1.shape[1], d2.shape[1], d3.shape[1]])
    with np.errstate(invalid="ignore"):
        score = np.where(ok, s * _shaft_of(m, co_col, np.nan_to_num(i_d), np.nan_to_num(i_q)), -np.inf)
    # the best candidate; ties within rounding (an intersection next to the MTPA point just
    # below the base speed, the MTPV point on the circle) go to the lower mode
    best = np.max(score, axis=1, keepdims=True)
    k = np.argmax(score >= best - 1e-12 * _torque_scale(m, I)[:, None], axis=1)
    rows = np.arange(n)
    found = np.isfinite(best[:, 0])
    mode = np.where(found, family[k], 0).astype(np.int8)
    return np.where(found, i_d[rows, k], 0.0), np.where(found, i_q[rows, k], 0.0), mode


def envelope(m: DQMachine, speed, current=None, sign: int = 1) -> Envelope:
    """Maximum motoring (``sign=+1``) or generating (``sign=-1``) shaft torque at each speed.

    ``speed`` and ``current`` broadcast against each other; ``current`` defaults to
    ``m.i_max``. The torque is the largest (``sign=-1``: the most negative) the machine can
    give: with a large resistive drop the motoring limit can be negative near the highest
    speeds (the voltage is then met only while braking). Where no current within the limit
    meets the voltage limit the mode is 0 and the other fields are 0.
    """
    speed = np.asarray(speed, dtype=float)
    current = np.asarray(m.i_max if current is None else current, dtype=float)
    shape = np.broadcast_shapes(speed.shape, current.shape)
    wm = np.broadcast_to(speed, shape).ravel().copy()
    I = np.broadcast_to(current, shape).ravel().copy()
    s = float(np.sign(sign) or 1)
    i_d, i_q, mode = _envelope_points(m, wm, I, s)
    t_em = electromagnetic_torque(m.pole_pairs, m.psi_m, m.L_d, m.L_q, i_d, i_q)
    t_fe = np.where(mode > 0, iron_drag_torque(m, i_d, i_q, wm), 0.0)
    return Envelope(
        wm.reshape(shape), I.reshape(shape), i_d.reshape(shape), i_q.reshape(shape), t_em.reshape(shape),
        (t_em - t_fe).reshape(shape), (t_fe * wm).reshape(shape), mode.reshape(shape),
    )  # fmt: skip


def base_speed(m: DQMachine, current=None, sign: int = 1) -> float:
    """Mechanical speed [rad/s] up to which the envelope of ``current`` (default ``i_max``) is in
    MTPA (mode 1): where the circle's torque-optimal point reaches the voltage limit. Without
    iron that is the MTPA point and |v(w)|^2 = V_max^2 a quadratic in w (eq 3.71); with R_s the
    generating one (``sign=-1``) is higher (the resistive drop then opposes the back EMF). 0 when
    R_s i > V_max."""
    I = float(m.i_max if current is None else current)
    s = float(np.sign(sign) or 1)
    if m.R_s**2 * I**2 >= m.V_max**2:
        return 0.0
    if not m.has_iron:
        i_d, i_q = mtpa_current(m, I)
        return _voltage_root(m, i_d, s * i_q)

    def excess(wm):  # |v|^2 - V^2 of the circle's best point at wm
        i_d, i_q = _circle_best(m, np.array([wm]), np.array([I]), s)
        vd, vq = dq_voltage(m.R_s, m.L_d, m.L_q, m.psi_m, m.pole_pairs * wm, i_d, i_q)
        return float(vd[0] ** 2 + vq[0] ** 2 - m.V_max**2)

    i_d, i_q = mtpa_current(m, I)
    lo, hi = 0.0, max(_voltage_root(m, i_d, s * i_q), 1e-9)
    f_lo, f_hi = excess(lo), excess(hi)
    while f_hi <= 0 and hi < 1e12:
        lo, f_lo, hi = hi, f_hi, 2 * hi
        f_hi = excess(hi)
    side = 0
    for _ in range(100):  # Illinois: regula falsi halving the weight of an end kept twice
        mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not lo < mid < hi:
            mid = 0.5 * (lo + hi)
        f_mid = excess(mid)
        if f_mid <= 0:
            lo, f_lo = mid, f_mid
            f_hi, side = (f_hi / 2, -1) if side == -1 else (f_hi, -1)
        else:
            hi, f_hi = mid, f_mid
            f_lo, side = (f_lo / 2, 1) if side == 1 else (f_lo, 1)
        if hi - lo <= 1e-15 * hi or f_mid == 0:
            break
    return lo


def _voltage_root(m: DQMachine, i_d, i_q) -> float:
    """The positive mechanical speed at which the point (i_d, i_q) reaches |v| = V_max."""
    a = (m.L_q * i_q) ** 2 + (m.L_d * i_d + m.psi_m) ** 2
    b = 2 * (-m.R_s * i_d * m.L_q * i_q + m.R_s * i_q * (m.L_d * i_d + m.psi_m))
    c = m.R_s**2 * (i_d**2 + i_q**2) - m.V_max**2
    if c >= 0:
        return 0.0
    return float((-b + np.sqrt(b * b - 4 * a * c)) / (2 * a) / m.pole_pairs)


def _circle_best(m: DQMachine, wm, I, s: float):
    """The point of largest s * T_shaft on the current circle (voltage ignored)."""
    co = _iron_coefficients(m, wm) if m.has_iron else None
    i_d, i_q = _circle_stationary(m, wm, I, co)
    co_col = None if co is None else _c(co, col=True)
    with np.errstate(invalid="ignore"):
        score = np.where(np.isfinite(i_d), s * _shaft_of(m, co_col, np.nan_to_num(i_d), np.nan_to_num(i_q)), -np.inf)
    k = np.argmax(score, axis=1)
    rows = np.arange(wm.size)
    return i_d[rows, k], i_q[rows, k]


# --------------------------------------------------------------------------- operating points


@dataclass(frozen=True)
class OperatingPoints:
    """Minimum-current operating points for requested shaft torques and speeds (NaN where
    infeasible)."""

    speed: np.ndarray
    torque: np.ndarray  # requested shaft torque
    i_d: np.ndarray
    i_q: np.ndarray
    v_d: np.ndarray
    v_q: np.ndarray
    torque_em: np.ndarray
    p_iron: np.ndarray
    mode: np.ndarray  # 1 MTPA, 2 on the voltage limit, 0 infeasible
    feasible: np.ndarray  # bool

    @property
    def current(self) -> np.ndarray:
        """Peak phase current amplitude [A]."""
        return np.hypot(self.i_d, self.i_q)

    def electrical_power(self) -> np.ndarray:
        """3/2 (v_d i_d + v_q i_q) [W], positive into the machine."""
        return 1.5 * (self.v_d * self.i_d + self.v_q * self.i_q)


def _mtpa_locus(m: DQMachine, T_em):
    """The point of the (electromagnetic) MTPA locus with torque T_em: Newton on i_q along
    i_d(i_q) = -2 d i_q^2 / (psi + sqrt(psi^2 + 4 d^2 i_q^2)), d = L_q - L_d. The torque is
    convex along the locus and the start T / (3/2 p psi) lies beyond the root, so the steps
    approach it monotonically (quadratically once near)."""
    k, dd, psi = 1.5 * m.pole_pairs, m.L_q - m.L_d, m.psi_m
    i_q = np.asarray(T_em, float) / (k * psi)
    for _ in range(100):
        S = np.sqrt(psi**2 + 4 * dd**2 * i_q**2)
        i_d = -2 * dd * i_q**2 / (psi + S)
        step = (k * i_q * (psi - dd * i_d) - T_em) / (k * (psi - dd * i_d) + 2 * k * dd**2 * i_q**2 / S)
        i_q = i_q - step
        if np.all(np.abs(step) <= 1e-15 * (np.abs(i_q) + 1e-300)):
            break
    return -2 * dd * i_q**2 / (psi + np.sqrt(psi**2 + 4 * dd**2 * i_q**2)), i_q


def _far_locus(m: DQMachine, T_em, r_max):
    """The point with torque T_em on the second locus of stationary torque on circles (i_d >
    psi / (L_q - L_d): the reluctance torque against the magnet's; local minimum of the current
    on the other branch of the torque curve), within current r_max; NaN where none."""
    d, psi, k = m.L_d - m.L_q, m.psi_m, 1.5 * m.pole_pairs
    n = np.size(T_em)
    if d == 0:
        return np.full(n, np.nan), np.full(n, np.nan)

    def point(r):
        c1 = 2 * d * r / (psi + np.sqrt(psi**2 + 8 * d**2 * r**2))
        c2 = np.clip(-0.5 / c1, -1.0, 1.0)
        sn = r * np.sqrt(1 - c2**2)
        return r * c2, sn, k * sn * np.abs(psi + d * r * c2)

    r0 = psi / abs(d)
    T = np.abs(T_em)
    ok = (r_max > r0) & (point(np.maximum(r_max, r0))[2] >= T)
    lo, hi = np.full(n, r0), np.maximum(r_max, r0)
    for _ in range(200):  # |T| grows with the current along the locus
        mid = 0.5 * (lo + hi)
        below = point(mid)[2] < T
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        if np.all(hi - lo <= 1e-15 * hi):
            break
    i_d, sn, _ = point(hi)
    i_q = -np.sign(T_em) * sn  # psi + d i_d < 0 on this locus
    return np.where(ok, i_d, np.nan), np.where(ok, i_q, np.nan)


def _newton_locus(m: DQMachine, co, T, i_d, i_q, scale, side):
    """With iron: Newton on (T_shaft - T, d T_shaft / d theta) from (i_d, i_q), the maximum of
    ``side`` * T_shaft on its current circle that gives T. NaN where it does not converge (or
    converges to a minimum)."""
    sh = _model(m).shaft
    for _ in range(40):
        f, gd, gq, hdd, hdq, hqq = _run(sh, i_d, i_q, *_c(co))
        r1, r2 = f - T, -i_q * gd + i_d * gq
        J21, J22 = -i_q * hdd + gq + i_d * hdq, -gd - i_q * hdq + i_d * hqq
        with np.errstate(divide="ignore", invalid="ignore"):
            det = gd * J22 - gq * J21
            dd, dq = (r1 * J22 - gq * r2) / det, (gd * r2 - J21 * r1) / det
        i_d, i_q = i_d - dd, i_q - dq
        if np.all(~np.isfinite(dd) | (np.abs(dd) + np.abs(dq) <= 1e-13 * (np.abs(i_d) + np.abs(i_q) + 1e-300))):
            break
    f, f1, f2 = _run(_model(m).circle_torque, np.arctan2(i_q, i_d), np.hypot(i_d, i_q), *_c(co))
    ok = (np.abs(f - T) <= 1e-10 * scale) & (np.abs(f1) <= 1e-8 * scale) & (side * f2 <= 0)
    return np.where(ok, i_d, np.nan), np.where(ok, i_q, np.nan)


def _torque_curve_minima(m: DQMachine, wm, T, lim, co):
    """The local minima of the current on the torque curve T_shaft = T (mode-1 candidates):
    (main locus, far locus) points, each (i_d, i_q), NaN where absent."""
    scale = _torque_scale(m, lim)
    if co is None:
        return _mtpa_locus(m, T), _far_locus(m, T, lim)
    drag0 = _drag_of(m, co, 0.0, 0.0)
    side = np.where(T >= -drag0, 1.0, -1.0)  # at no current the shaft torque is -T_fe(0)
    out = []
    for start in (_mtpa_locus, lambda m_, t: _far_locus(m_, t, lim)):
        i_d, i_q = start(m, T + drag0)  # the electromagnetic locus, the drag of the result added
        i_d, i_q = start(m, T + _drag_of(m, co, np.nan_to_num(i_d), np.nan_to_num(i_q)))
        out.append(_newton_locus(m, co, T, i_d, i_q, scale, side))
    return out[0], out[1]


def _operating(m: DQMachine, wm, T, lim):
    """(i_d, i_q, mode) of the minimum-current point meeting the voltage limit (NaN, 0 if none
    within ``lim``)."""
    n, w = wm.size, m.pole_pairs * wm
    co = _iron_coefficients(m, wm) if m.has_iron else None
    V2 = m.V_max**2 * (1 + V_TOL)

    def inside(i_d, i_q):
        vd, vq = dq_voltage(m.R_s, m.L_d, m.L_q, m.psi_m, w, i_d, i_q)
        return np.isfinite(i_d) & (vd**2 + vq**2 <= V2)

    (a_d, a_q), (f_d, f_q) = _torque_curve_minima(m, wm, T, lim, co)
    mode1 = inside(a_d, a_q)
    # on the voltage limit: roots of T(t) - T along the ellipse, between its extrema (per speed)
    u, inv = _unique_speeds(wm)
    E, FE = (x[inv] for x in _ellipse_stationary(m, u))

    el = _model(m).ellipse

    def fun(t, k, target):
        f, f1 = _run(el, t, w[k], *_c(co, k))[2:4]
        return f - target, f1

    todo = np.flatnonzero(~mode1)
    t = np.full((n, K_ROOTS), np.nan)
    if todo.size:
        sub = _piece_roots(lambda x, k, z: fun(x, todo[k], z), E[todo], FE[todo], T[todo])
        t[todo] = sub
    b_d, b_q, _ = _run(_model(m).ellipse_point, t, w[:, None])
    cur_b = np.where(np.isfinite(t), np.hypot(b_d, b_q), np.inf)
    kb = np.argmin(cur_b, axis=1)
    rows = np.arange(n)
    b_d, b_q, cur_b = b_d[rows, kb], b_q[rows, kb], cur_b[rows, kb]
    far = inside(f_d, f_q) & ~mode1 & (np.hypot(f_d, f_q) < cur_b)
    i_d = np.where(mode1, a_d, np.where(far, f_d, b_d))
    i_q = np.where(mode1, a_q, np.where(far, f_q, b_q))
    ok = np.isfinite(i_d) & (i_d**2 + i_q**2 <= lim**2 * (1 + 1e-9))
    mode = np.where(ok, np.where(mode1 | far, 1, 2), 0).astype(np.int8)
    return np.where(ok, i_d, np.nan), np.where(ok, i_q, np.nan), mode


def operating_points(m: DQMachine, speed, torque, current_limit=None) -> OperatingPoints:
    """For each (speed, shaft torque): the minimum-current point that meets the voltage
    limit, or infeasible (NaN, mode 0) if it needs more than ``current_limit`` (default
    ``m.i_max``)."""
    lim_in = m.i_max if current_limit is None else current_limit
    speed, torque, lim = np.broadcast_arrays(*(np.asarray(x, float) for x in (speed, torque, lim_in)))
    shape = speed.shape
    wm, T, L = (x.ravel().copy() for x in (speed, torque, lim))
    i_d, i_q, mode = _operating(m, wm, T, L)
    v_d, v_q = dq_voltage(m.R_s, m.L_d, m.L_q, m.psi_m, m.pole_pairs * wm, i_d, i_q)
    t_em = electromagnetic_torque(m.pole_pairs, m.psi_m, m.L_d, m.L_q, i_d, i_q)
    p_fe = iron_drag_torque(m, i_d, i_q, wm) * wm
    out = (x.reshape(shape) for x in (i_d, i_q, v_d, v_q, t_em, p_fe))
    return OperatingPoints(speed.copy(), torque.copy(), *out, mode.reshape(shape), (mode > 0).reshape(shape))
