"""Field weakening of a machine given by flux-linkage tables (issue 17, item 4).

A saturated machine has no inductances: its dq model is two tables, psi_d(i_d, i_q) and
psi_q(i_d, i_q), from a field solution (``motor_design.fem``) or imported (SyR-e's and
motulator's flux maps, :mod:`motor_design.flux_tables`). With them, in the amplitude-invariant frame,

    v_d = R i_d - w psi_q,   v_q = R i_q + w psi_d        (field_weakening.voltage_from_flux)
    T_em = 3/2 p (psi_d i_q - psi_q i_d)                   (field_weakening.torque_from_flux)

and the iron drag of :func:`motor_design.field_weakening.drag_from_flux` on the air-gap part of
the flux linkage: the same three functions the linear solver is built on, so a table of a
linear machine gives the linear machine's maps (``tests/test_flux_map.py`` checks it).

The tables are interpolated by bicubic splines through the table points (scipy's
``RectBivariateSpline``, no smoothing): the flux linkages, their first and their second
derivatives are continuous, which the Newton steps below need. They must cover the half disc
|i| <= i_max, i_d <= 0 (more is used where the table has it: rays into i_d > 0 as far as the
table reaches at every current).

How it is solved. The voltage limit of a saturated machine is no ellipse, so the linear solver's
parametrisation does not carry over. Instead every quantity is sampled once on a polar grid of
the current plane (91 rays a side from the origin, 1 degree apart for tables that end at
i_d = 0, 2 degrees for tables of the whole disc; 121 radii): the samples are exact
points of the model, speed-independent except the voltage and the drag, which are arithmetic
on them per speed. The samples locate each optimum to within a grid cell and say which limit
binds; the optimum is then polished, on the exact model, by the condition that defines it:

    1  MTPA            the torque stationary along the current circle (Newton in the angle,
                       kept inside a bracket: ``field_weakening._polish``)
    2  current+voltage the circle meets the voltage limit (the same, on |v|^2 - V^2)
    3  MTPV            the voltage limit |v| = V and the torque gradient parallel to the
                       voltage gradient (2D Newton)

Where the polar samples alone would miss an optimum, further candidates: the circle's point
deepest inside the voltage limit and the arc ends either side of it (a feasible arc thinner
than the rays' spacing, at the last speeds a current reaches), and the edge rays of a table
that stops at i_d = 0 (an optimum the table allows, with no stationarity there).

For a torque request at a speed the minimum current r* is where the sampled envelope of the
disc of radius r reaches the request (it grows with r); the point there is polished by a 2D
Newton on (T - T_req, dT/dtheta) (mode 1) and on (T - T_req, |v|^2 - V^2) (mode 2). On the
voltage limit the torque curve meets it twice around the MTPV point, where that Newton's
Jacobian is singular: there the crossing is also bracketed along the limit (parametrised by the
ray angle, each radius an exact root) and bisected either side of the MTPV point along the
limit (``_mtpv_side_roots``).
The derivatives of the torque and of |v|^2 come from CasADi's differentiation of the three
functions above, applied to the local second-order expansion of the splines at the point
(exact up to second order).

Every candidate, the exact samples among them, is verified on the model (the requested torque,
both limits, inside the tables, a circle tangency a maximum along its circle) and the best one
kept: an envelope value is always the torque of a point that meets both limits and is at least
the best sample's, an operating point has no more current than any verified candidate. A torque
request that the samples show within the limits but that no polished point meets raises
``RuntimeError`` rather than being reported infeasible.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from types import SimpleNamespace

import casadi as ca
import numpy as np
from scipy.interpolate import RectBivariateSpline

from .field_weakening import (
    IRON_FIELDS, DQMachine, Envelope, OperatingPoints, _iron_coefficients, _polish, drag_from_flux, torque_from_flux,
    voltage_from_flux,
)  # fmt: skip
from .symbolic import numpy_function

__all__ = [
    "FluxMapMachine", "flux_map_machine", "flux_map_from_dq", "envelope", "operating_points", "base_speed", "voltage_curve", "mtpa_locus", "torque_curve",
]

N_SIDE = 91  # rays per side (i_q >= 0, i_q <= 0): 1 degree apart over 90 degrees, 2 over 180
N_RADIUS = 121  # radii of the polar samples, 0 to the table's reach
V_TOL = 1e-10  # relative |v|^2 accepted on the voltage limit (as field_weakening)
I_TOL = 1e-9  # relative current accepted on the current limit
NEWTON_STEPS = 40
PSI_LIMIT = 100.0  # Wb: far above any traction machine's phase flux linkage (a few Wb at megawatts)
CURRENT_LIMIT = 1e6  # A peak
EDGE = 4  # a candidate on the tables' edge ray (the optimum the tables allow, no stationarity)
TWO_PI = 2 * np.pi


@dataclass(frozen=True, eq=False)
class FluxMapMachine:
    """A PM synchronous machine given by its flux-linkage tables (SI, amplitude-invariant dq,
    peak phase values): ``psi_d[i, j]``, ``psi_q[i, j]`` [Wb] at (``i_d[i]``, ``i_q[j]``) [A].
    The other fields mean what they mean in :class:`motor_design.field_weakening.DQMachine`;
    the iron fields may be zero (no iron loss). ``source`` says where the tables come from."""

    pole_pairs: int
    R_s: float
    V_max: float  # peak phase voltage
    i_max: float  # peak phase current
    current_density_max: float  # A/m^2 rms at i_max
    speed_max: float  # rad/s mechanical
    i_d: np.ndarray
    i_q: np.ndarray
    psi_d: np.ndarray
    psi_q: np.ndarray
    source: str = ""
    mass_teeth: float = 0.0
    mass_yoke: float = 0.0
    B_teeth: float = 0.0
    B_yoke: float = 0.0
    magnetizing_fraction: float = 1.0
    k_h: float = 0.0
    alpha: float = 2.0
    k_e: float = 0.0
    k_a: float = 0.0
    _splines: tuple = field(init=False, repr=False)

    def __post_init__(self):
        i_d, i_q = (np.array(x, dtype=float) for x in (self.i_d, self.i_q))
        psi_d, psi_q = (np.array(x, dtype=float) for x in (self.psi_d, self.psi_q))
        for name, ax in (("i_d", i_d), ("i_q", i_q)):
            if ax.ndim != 1 or ax.size < 4:
                raise ValueError(f"flux map: {name} has {ax.size} points; at least 4 needed (bicubic splines)")
            if not (np.all(np.isfinite(ax)) and np.all(np.diff(ax) > 0)):
                raise ValueError(f"flux map: {name} must be finite and strictly increasing")
            if np.max(np.abs(ax)) > CURRENT_LIMIT:
                raise ValueError(f"flux map: {name} reaches {np.max(np.abs(ax)):.3g} A; allowed up to {CURRENT_LIMIT:g} A (peak)")
        for name, t in (("psi_d", psi_d), ("psi_q", psi_q)):
            if t.shape != (i_d.size, i_q.size):
                raise ValueError(f"flux map: {name} has shape {t.shape}; allowed (len(i_d), len(i_q)) = ({i_d.size}, {i_q.size})")
            if not np.all(np.isfinite(t)):
                raise ValueError(f"flux map: {name} holds {int(np.sum(~np.isfinite(t)))} non-finite values")
            if np.max(np.abs(t)) > PSI_LIMIT:
                raise ValueError(f"flux map: {name} reaches {np.max(np.abs(t)):.3g} Wb; allowed up to {PSI_LIMIT:g} Wb "
                                 "(a phase's flux linkage; tables in Wb, peak)")  # fmt: skip
        for name in ("pole_pairs", "V_max", "i_max", "current_density_max", "speed_max"):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"flux map machine: {name} = {v!r}; allowed: a finite number > 0")
        if not (np.isfinite(self.R_s) and self.R_s >= 0):
            raise ValueError(f"flux map machine: R_s = {self.R_s!r}; allowed: a finite number >= 0")
        reach = min(-i_d[0], -i_q[0], i_q[-1])
        if not (i_d[-1] >= 0 and reach >= self.i_max * (1 - 1e-9)):
            raise ValueError(
                f"flux map: i_d {i_d[0]:g}..{i_d[-1]:g} A, i_q {i_q[0]:g}..{i_q[-1]:g} A does not cover the half disc "
                f"|i| <= i_max = {self.i_max:g} A, i_d <= 0 the field weakening needs"
            )
        sd = RectBivariateSpline(i_d, i_q, psi_d, kx=3, ky=3, s=0)
        sq = RectBivariateSpline(i_d, i_q, psi_q, kx=3, ky=3, s=0)
        for name, a in (("i_d", i_d), ("i_q", i_q), ("psi_d", psi_d), ("psi_q", psi_q)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "_splines", (sd, sq))
        if not self.psi_m > 0:
            raise ValueError(f"flux map: psi_d at zero current = {self.psi_m:g} Wb; allowed: > 0 (the magnet on +d)")

    # ---------------------------------------------------------------- the tables

    @property
    def psi_m(self) -> float:
        """psi_d at zero current [Wb]: the magnet's flux linkage."""
        return float(self._splines[0].ev(0.0, 0.0))

    @property
    def L_d(self) -> float:
        """Incremental d inductance at zero current [H] (d psi_d / d i_d), for reports."""
        return float(self._splines[0].ev(0.0, 0.0, dx=1))

    @property
    def L_q(self) -> float:
        """Incremental q inductance at zero current [H] (d psi_q / d i_q), for reports."""
        return float(self._splines[1].ev(0.0, 0.0, dy=1))

    @property
    def has_iron(self) -> bool:
        return self.mass_teeth + self.mass_yoke > 0 and (self.k_h + self.k_e + self.k_a) > 0

    @property
    def reach(self) -> float:
        """The largest current [A] every ray of the polar samples stays inside the table to."""
        return float(min(-self.i_d[0], -self.i_q[0], self.i_q[-1]))

    def flux(self, i_d, i_q):
        """(psi_d, psi_q) [Wb] at the currents [A] (arrays broadcast)."""
        i_d, i_q = np.broadcast_arrays(np.asarray(i_d, float), np.asarray(i_q, float))
        sd, sq = self._splines
        return sd.ev(i_d, i_q), sq.ev(i_d, i_q)

    def _jets(self, i_d, i_q, order: int = 2):
        """psi_d, psi_q and their first and second derivatives at the currents: 12 arrays
        (pd, pq, pd_d, pd_q, pq_d, pq_q, pd_dd, pd_dq, pd_qq, pq_dd, pq_dq, pq_qq); with
        ``order`` 1 the second derivatives are zeros (not evaluated)."""
        sd, sq = self._splines
        d = [(0, 0), (1, 0), (0, 1)] + ([(2, 0), (1, 1), (0, 2)] if order > 1 else [])
        a = {(k, o): s.ev(i_d, i_q, dx=o[0], dy=o[1]) for k, s in (("d", sd), ("q", sq)) for o in d}
        first = (a["d", (0, 0)], a["q", (0, 0)], a["d", (1, 0)], a["d", (0, 1)], a["q", (1, 0)], a["q", (0, 1)])
        if order < 2:
            return first + (0.0,) * 6
        return first + (a["d", (2, 0)], a["d", (1, 1)], a["d", (0, 2)], a["q", (2, 0)], a["q", (1, 1)], a["q", (0, 2)])  # fmt: skip

    # ---------------------------------------------------------------- the polar samples

    @functools.cached_property
    def _angles(self):
        """Ray angles: i_q >= 0 side from the table's reach into i_d > 0 to pi, then to the mirror."""
        lo = float(np.arccos(min(1.0, self.i_d[-1] / self.reach)))
        up = np.linspace(lo, np.pi, N_SIDE)
        return np.concatenate([up, TWO_PI - up[-2::-1]])

    @functools.cached_property
    def _polar(self):
        """The polar samples: rays ``th`` (n_theta,), radii ``r`` (n_r,) and :class:`_Samples`
        on their (n_theta, n_r) grid."""
        th, r = self._angles, np.linspace(0.0, self.reach, N_RADIUS)
        return th, r, _Samples(self, r[None, :] * np.cos(th)[:, None], r[None, :] * np.sin(th)[:, None])

    @functools.cached_property
    def _memo(self):
        return {}


class _Samples:
    """Exact points of the model at currents (i_d, i_q) with what does not depend on the speed:
    the electromagnetic torque, the drag of unit iron coefficients (the drag is linear in them)
    and the voltage's coefficients (v is linear in w: v = v0 + w v1, so |v|^2 - V^2 = a + b w +
    c w^2), all from :func:`drag_from_flux` and :func:`voltage_from_flux` themselves."""

    def __init__(self, m: FluxMapMachine, i_d, i_q):
        self.m, self.i_d, self.i_q = m, i_d, i_q
        pd, pq = m.flux(i_d, i_q)
        self.T_em = torque_from_flux(m.pole_pairs, pd, pq, i_d, i_q)
        self.drag = None
        if m.has_iron:
            self.drag = [drag_from_flux(m, unit, pd, pq) for unit in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))]
        v0 = voltage_from_flux(m.R_s, 0.0, pd, pq, i_d, i_q)
        v1 = voltage_from_flux(m.R_s, 1.0, pd, pq, i_d, i_q)
        v1 = (v1[0] - v0[0], v1[1] - v0[1])
        self.a = v0[0] ** 2 + v0[1] ** 2 - m.V_max**2
        self.b = 2 * (v0[0] * v1[0] + v0[1] * v1[1])
        self.c = v1[0] ** 2 + v1[1] ** 2

    def take(self, k):
        """The samples of rows ``k`` (first axis)."""
        out = object.__new__(_Samples)
        out.m, out.i_d, out.i_q, out.T_em = self.m, self.i_d[k], self.i_q[k], self.T_em[k]
        out.drag = None if self.drag is None else [d[k] for d in self.drag]
        out.a, out.b, out.c = self.a[k], self.b[k], self.c[k]
        return out

    def shaft(self, co):
        """Shaft torque with the iron coefficients ``co`` (broadcast against the samples)."""
        if co is None or self.drag is None:
            return self.T_em
        return self.T_em - (co[0] * self.drag[0] + co[1] * self.drag[1] + co[2] * self.drag[2])

    def g(self, w):
        """|v|^2 - V^2 at the electrical speed w (broadcast against the samples)."""
        return self.a + w * (self.b + w * self.c)


def flux_map_machine(tables: dict, machine, extra_inductance: float = 0.0, source: str = "") -> FluxMapMachine:
    """The flux-map machine of ``tables`` ({i_d, i_q, psi_d, psi_q}) with the resistance, limits
    and iron of ``machine`` (any object with those fields, a :class:`DQMachine` or a namespace),
    ``extra_inductance`` [H] added on both axes as a linear term (the end winding a 2D field
    solution has not)."""
    D, Q = np.meshgrid(tables["i_d"], tables["i_q"], indexing="ij")
    return FluxMapMachine(
        pole_pairs=machine.pole_pairs, R_s=machine.R_s, V_max=machine.V_max, i_max=machine.i_max,
        current_density_max=machine.current_density_max, speed_max=machine.speed_max, i_d=tables["i_d"], i_q=tables["i_q"],
        psi_d=np.asarray(tables["psi_d"], float) + extra_inductance * D,
        psi_q=np.asarray(tables["psi_q"], float) + extra_inductance * Q, source=source,
        **{k: getattr(machine, k) for k in IRON_FIELDS},
    )  # fmt: skip


def flux_map_from_dq(m: DQMachine, n_d: int = 25, n_q: int = 49, reach: float = 1.0, positive_d: float = 0.0,
                     source: str = "") -> FluxMapMachine:
    """The tables of a linear dq machine (psi_d = psi_m + L_d i_d, psi_q = L_q i_q) on a grid
    over i_d in [-reach i_max, positive_d i_max], i_q in [-reach i_max, reach i_max]: the same
    machine as a flux-table machine (the splines reproduce linear tables exactly)."""
    i_d = np.linspace(-reach * m.i_max, positive_d * m.i_max, n_d)
    i_q = np.linspace(-reach * m.i_max, reach * m.i_max, n_q)
    D, Q = np.meshgrid(i_d, i_q, indexing="ij")
    tables = {"i_d": i_d, "i_q": i_q, "psi_d": m.psi_m + m.L_d * D, "psi_q": m.L_q * Q}
    return flux_map_machine(tables, m, source=source or "linear dq model")


# --------------------------------------------------------------------------- the local model


@functools.lru_cache(maxsize=64)
def _local_model(pole_pairs, R_s, V_max, psi_m, k_m, alpha, k_a, iron: bool):
    """Shaft torque and g = |v|^2 - V^2 with their gradients and Hessians at a point, from the
    flux linkages' values and first and second derivatives there (a numpy function of 12 jets,
    i_d, i_q, w and the iron coefficients c_h, c_e, c_a): CasADi differentiates the model's own
    functions applied to the second-order expansion of the tables at the point."""
    x = ca.SX.sym("x", 2)  # the offset from the point, differentiated at 0
    i_d, i_q, w = ca.SX.sym("i_d"), ca.SX.sym("i_q"), ca.SX.sym("w")
    jets = [ca.SX.sym(n) for n in ("pd", "pq", "pd_d", "pd_q", "pq_d", "pq_q", "pd_dd", "pd_dq", "pd_qq", "pq_dd", "pq_dq", "pq_qq")]
    c = [ca.SX.sym(n) for n in ("c_h", "c_e", "c_a")]
    pd, pq, pd_d, pd_q, pq_d, pq_q, pd_dd, pd_dq, pd_qq, pq_dd, pq_dq, pq_qq = jets
    dx, dy = x[0], x[1]
    psi_d = pd + pd_d * dx + pd_q * dy + 0.5 * (pd_dd * dx**2 + 2 * pd_dq * dx * dy + pd_qq * dy**2)
    psi_q = pq + pq_d * dx + pq_q * dy + 0.5 * (pq_dd * dx**2 + 2 * pq_dq * dx * dy + pq_qq * dy**2)
    cd, cq = i_d + dx, i_q + dy
    T = torque_from_flux(pole_pairs, psi_d, psi_q, cd, cq)
    if iron:
        T = T - drag_from_flux(SimpleNamespace(psi_m=psi_m, magnetizing_fraction=k_m, alpha=alpha, k_a=k_a), c, psi_d, psi_q)
    vd, vq = voltage_from_flux(R_s, w, psi_d, psi_q, cd, cq)
    g = vd**2 + vq**2 - V_max**2
    out = []
    for f in (T, g):
        grad = ca.gradient(f, x)
        H = ca.jacobian(grad, x)
        out += [f, grad[0], grad[1], H[0, 0], H[0, 1], H[1, 1]]
    zero = ca.SX.zeros(2)
    out = [ca.substitute(o, x, zero) for o in out]
    return numpy_function(ca.Function("flux_map_local", [i_d, i_q, w, *jets, *c], out))


def _eval(m: FluxMapMachine, i_d, i_q, w, co, order: int = 2):
    """(T, T_d, T_q, T_dd, T_dq, T_qq, g, g_d, g_q, g_dd, g_dq, g_qq) of the shaft torque and of
    |v|^2 - V^2 at the currents, electrical speed w and iron coefficients ``co`` (None: none);
    ``order`` 1: values and gradients only (the Hessians then mean nothing)."""
    f = _local_model(m.pole_pairs, m.R_s, m.V_max, m.psi_m, m.magnetizing_fraction, m.alpha, m.k_a, co is not None)
    c = (0.0, 0.0, 0.0) if co is None else co
    with np.errstate(all="ignore"):
        return f(i_d, i_q, w, *m._jets(i_d, i_q, order), *c)


def _co(m, wm):
    """The iron coefficients per speed (a tuple of arrays), or None without iron."""
    return _iron_coefficients(m, wm) if m.has_iron else None


def _take(co, k):
    return None if co is None else tuple(np.asarray(x)[k] for x in co)


def _col(co):
    return None if co is None else tuple(np.asarray(x)[..., None] for x in co)


def _inside(m: FluxMapMachine, i_d, i_q):
    """Within the table (the splines do not extrapolate: outside it they hold the edge value)."""
    tol = 1e-12 * m.reach
    return (i_d >= m.i_d[0] - tol) & (i_d <= m.i_d[-1] + tol) & (i_q >= m.i_q[0] - tol) & (i_q <= m.i_q[-1] + tol)


def _scale(m: FluxMapMachine, current):
    """A torque scale [N m] for tolerances: the magnet torque at the current (or i_max)."""
    return 1.5 * m.pole_pairs * m.psi_m * np.maximum(current, 1e-6 * m.i_max)


# --------------------------------------------------------------------------- 1D polish on circles and rays


def _circle_polish(m, r, w, co, lo, hi, which):
    """Roots in the angle brackets [lo, hi] on circles of radius r: ``which`` 'dT' (the torque
    stationary on the circle) or 'g' (the circle meets the voltage limit). NaN where the
    bracket holds no sign change."""
    def fun(th, k):
        c, s = np.cos(th), np.sin(th)
        i_d, i_q = r[k] * c, r[k] * s
        o = _eval(m, i_d, i_q, w[k], _take(co, k), order=1 if which == "g" else 2)
        if which == "g":
            return o[6], _along_circle(i_d, i_q, *o[7:9])[0]
        return _along_circle(i_d, i_q, *(o[7:12] if which == "dg" else o[1:6]))

    return _bracketed(fun, lo, hi)


def _along_circle(i_d, i_q, f_d, f_q, f_dd=0.0, f_dq=0.0, f_qq=0.0):
    """The first and second derivative in the angle along the circle through (i_d, i_q) of a
    function with the gradient (f_d, f_q) and Hessian (f_dd, f_dq, f_qq) there."""
    return -i_q * f_d + i_d * f_q, i_q**2 * f_dd - 2 * i_d * i_q * f_dq + i_d**2 * f_qq - i_d * f_d - i_q * f_q


def _bracketed(fun, lo, hi, xtol=None):
    """The root of ``fun(x, rows) -> (value, slope)`` in each bracket [lo, hi] that holds a sign
    change (``field_weakening._polish``), NaN in the others."""
    rows = np.arange(lo.size)
    f_lo, f_hi = fun(lo, rows)[0], fun(hi, rows)[0]
    ok = np.isfinite(lo) & np.isfinite(hi) & (f_lo * f_hi <= 0)
    out = np.full(lo.size, np.nan)
    if ok.any():
        k = np.flatnonzero(ok)
        kw = {} if xtol is None else {"xtol": xtol}
        out[k] = _polish(lambda x, kk: fun(x, k[kk]), np.arange(k.size), lo[k], hi[k], f_lo[k], **kw)
    return out


def _ray_polish(m, th, w, co, lo, hi, target=None, s=None):
    """Roots in the radius brackets [lo, hi] on the rays at angles th: of |v|^2 - V^2 (target
    None) or of s (T - target). NaN where the bracket holds no sign change."""
    u_d, u_q = np.cos(th), np.sin(th)

    def fun(r, k):
        o = _eval(m, r * u_d[k], r * u_q[k], w[k], _take(co, k), order=1)
        if target is None:
            return o[6], u_d[k] * o[7] + u_q[k] * o[8]
        return s[k] * (o[0] - target[k]), s[k] * (u_d[k] * o[1] + u_q[k] * o[2])

    return _bracketed(fun, np.broadcast_to(lo, th.shape).astype(float), np.broadcast_to(hi, th.shape).astype(float), 1e-13 * m.reach)


def _newton(m, i_d, i_q, w, co, kind, target=None):
    """2D Newton from (i_d, i_q): ``kind`` 'mtpv' (g = 0, grad T parallel to grad g), 'torque_circle'
    (T = target, dT/dtheta = 0) or 'torque_voltage' (T = target, g = 0). Returns the point and
    whether it converged (NaN where it did not)."""
    i_d, i_q = np.array(i_d, float), np.array(i_q, float)
    active = np.flatnonzero(np.isfinite(i_d) & np.isfinite(i_q))
    done = np.zeros(i_d.size, bool)
    for _ in range(NEWTON_STEPS):
        if active.size == 0:
            break
        d, q = i_d[active], i_q[active]
        T, Td, Tq, Tdd, Tdq, Tqq, g, gd, gq, gdd, gdq, gqq = _eval(m, d, q, w[active], _take(co, active))
        if kind == "mtpv":
            F1, J11, J12 = g, gd, gq
            F2 = Td * gq - Tq * gd
            J21 = Tdd * gq + Td * gdq - Tdq * gd - Tq * gdd
            J22 = Tdq * gq + Td * gqq - Tqq * gd - Tq * gdq
        else:
            F1, J11, J12 = T - target[active], Td, Tq
            if kind == "torque_circle":
                F2 = -q * Td + d * Tq
                J21 = -q * Tdd + Tq + d * Tdq
                J22 = -Td - q * Tdq + d * Tqq
            else:
                F2, J21, J22 = g, gd, gq
        with np.errstate(all="ignore"):
            det = J11 * J22 - J12 * J21
            sd = (F1 * J22 - J12 * F2) / det
            sq = (J11 * F2 - J21 * F1) / det
        bad = ~(np.isfinite(sd) & np.isfinite(sq))
        i_d[active] = np.where(bad, np.nan, d - sd)
        i_q[active] = np.where(bad, np.nan, q - sq)
        # relative to the point, with a floor of 1e-13 of i_max: near zero current the shaft torque
        # is the iron drag, whose rounding makes steps of ~1e-16 A however small the current
        small = np.abs(sd) + np.abs(sq) <= 1e-12 * (np.abs(d) + np.abs(q)) + 1e-13 * m.i_max
        done[active[small & ~bad]] = True
        active = active[~(small | bad)]
    i_d[~done], i_q[~done] = np.nan, np.nan
    return i_d, i_q


# --------------------------------------------------------------------------- sampled optima


def _curve_samples(m: FluxMapMachine, wu, cou):
    """Points of the voltage limit |v| = V on the rays of the polar grid, per speed (rows of
    ``wu``, iron coefficients ``cou``): linear interpolation between the radii where |v|^2 - V^2
    changes sign, where a ray enters the voltage limit (its first change) and where it leaves
    it (its last). Returns (lo, hi, rho, T), each (n_w, n_theta, 2): the radius bracket, the
    interpolated radius and shaft torque (NaN where a ray has no change)."""
    key = ("curve", wu.tobytes())
    if key in m._memo:
        return m._memo[key]
    th, r, P = m._polar
    G = P.g((m.pole_pairs * wu)[:, None, None])
    co = None if cou is None else tuple(np.asarray(x)[:, None, None] for x in cou)
    T = np.broadcast_to(P.shaft(co), G.shape)
    neg = G <= 0
    change = neg[..., :-1] != neg[..., 1:]
    has = change.any(axis=2)
    k_first = np.argmax(change, axis=2)
    k_last = change.shape[2] - 1 - np.argmax(change[..., ::-1], axis=2)
    parts = []
    for k in (k_first, k_last):
        g0, g1 = (np.take_along_axis(G, (k + j)[..., None], 2)[..., 0] for j in (0, 1))
        t0, t1 = (np.take_along_axis(T, (k + j)[..., None], 2)[..., 0] for j in (0, 1))
        f = np.clip(g0 / np.where(g0 != g1, g0 - g1, 1.0), 0.0, 1.0)
        nan = np.where(has, 1.0, np.nan)
        parts.append((r[k] * nan, r[k + 1] * nan, (r[k] + f * (r[k + 1] - r[k])) * nan, (t0 + f * (t1 - t0)) * nan))
    out = tuple(np.stack([a, b], axis=2) for a, b in zip(*parts))
    _remember(m, key, out)
    return out


def _remember(m: FluxMapMachine, key, value, size: int = 8):
    """Keep a speed-set's samples on the machine (the envelope and the map grid share speeds)."""
    if len(m._memo) >= size:
        m._memo.pop(next(iter(m._memo)))
    m._memo[key] = value


def _best(rows, n, score, mode, scale):
    """Per row the candidate of the largest score (ties within 1e-12 of the scale to the lower
    mode): index into the flat candidates, -1 where a row has none."""
    first = np.full(n, -1)
    if rows.size == 0:
        return first
    ok = np.isfinite(score)
    best = np.full(n, -np.inf)
    np.maximum.at(best, rows[ok], score[ok])
    near = ok & (score >= best[rows] - 1e-12 * scale[rows])
    order = np.lexsort((mode, ~near, rows))  # per row: the near-best first, lowest mode first
    r_sorted = rows[order]
    start = np.r_[True, r_sorted[1:] != r_sorted[:-1]]
    sel = order[start]
    good = near[sel]
    first[rows[sel[good]]] = sel[good]
    return first


class _Candidates:
    """Flat lists of candidate points (row, i_d, i_q, mode)."""

    def __init__(self):
        self.rows, self.d, self.q, self.mode = [], [], [], []

    def add(self, rows, i_d, i_q, mode):
        ok = np.isfinite(i_d) & np.isfinite(i_q)
        self.rows.append(np.asarray(rows)[ok])
        self.d.append(np.asarray(i_d, float)[ok])
        self.q.append(np.asarray(i_q, float)[ok])
        self.mode.append(np.full(int(ok.sum()), mode, np.int8))

    def arrays(self):
        return tuple(np.concatenate(x) if x else np.zeros(0) for x in (self.rows, self.d, self.q, self.mode))


# --------------------------------------------------------------------------- envelope


def envelope(m: FluxMapMachine, speed, current=None, sign: int = 1) -> Envelope:
    """Maximum motoring (``sign=+1``) or generating (``sign=-1``) shaft torque at each speed for
    the current limit ``current`` (default ``m.i_max``), as
    :func:`motor_design.field_weakening.envelope` for the linear machine."""
    speed = np.asarray(speed, dtype=float)
    current = np.asarray(m.i_max if current is None else current, dtype=float)
    shape = np.broadcast_shapes(speed.shape, current.shape)
    wm = np.broadcast_to(speed, shape).ravel().copy()
    I = np.broadcast_to(current, shape).ravel().copy()
    if np.any(I > m.reach * (1 + 1e-12)):
        raise ValueError(f"flux map envelope: current {float(I.max()):g} A beyond the table's reach {m.reach:g} A")
    s = float(np.sign(sign) or 1)
    i_d, i_q, mode = _envelope_points(m, wm, I, s)
    return _envelope_result(m, wm, I, i_d, i_q, mode, shape)


def _envelope_points(m: FluxMapMachine, wm, I, s: float):
    n, w, co = wm.size, m.pole_pairs * wm, _co(m, wm)
    th = m._angles
    nth = th.size
    rows = np.arange(n)
    sv = np.full(n, s)
    cand = _Candidates()
    # the current circle: samples, its maximum, its ends on the voltage limit
    Iu, inv = _unique(I)
    C = _Samples(m, Iu[:, None] * np.cos(th), Iu[:, None] * np.sin(th)).take(inv)
    cd, cq = C.i_d, C.i_q
    T = C.shaft(_col(co))
    g = C.g(w[:, None])
    feas = g <= 0
    score = np.where(feas, s * T, -np.inf)
    j = np.argmax(score, axis=1)
    ok = np.isfinite(score[rows, j])
    cand.add(rows[ok], cd[rows, j][ok], cq[rows, j][ok], 1)  # the best feasible sample: an exact point
    # the circle's maximum (voltage ignored) and the best feasible interior maximum, polished
    sT = s * T
    loc = np.zeros_like(feas)
    loc[:, 1:-1] = (sT[:, 1:-1] >= sT[:, :-2]) & (sT[:, 1:-1] >= sT[:, 2:]) & feas[:, 1:-1] & feas[:, :-2] & feas[:, 2:]
    for jj in (np.argmax(sT, axis=1), np.argmax(np.where(loc, sT, -np.inf), axis=1)):
        lo, hi = th[np.maximum(jj - 1, 0)], th[np.minimum(jj + 1, nth - 1)]
        t = _circle_polish(m, I, w, co, lo, hi, "dT")
        cand.add(rows, I * np.cos(t), I * np.sin(t), 1)
    # the circle's point deepest inside the voltage limit (polished) and the arc around it: a
    # feasible arc thinner than the rays' spacing (the last speeds a current reaches) is not lost
    jg = np.argmin(g, axis=1)
    lo, hi = th[np.maximum(jg - 1, 0)], th[np.minimum(jg + 1, nth - 1)]
    tg = _circle_polish(m, I, w, co, lo, hi, "dg")
    cand.add(rows, I * np.cos(tg), I * np.sin(tg), 2)
    for a, b in ((lo, tg), (tg, hi)):
        t = _circle_polish(m, I, w, co, a, b, "g")
        cand.add(rows, I * np.cos(t), I * np.sin(t), 2)
    # where the circle meets the voltage limit
    ch = feas[:, :-1] != feas[:, 1:]
    rr, jj = np.nonzero(ch)
    if rr.size:
        t = _circle_polish(m, I[rr], w[rr], _take(co, rr), th[jj], th[jj + 1], "g")
        cand.add(rr, I[rr] * np.cos(t), I[rr] * np.sin(t), 2)
    # the voltage limit inside the circle: samples on its rays (exact on the limit), MTPV polished
    wu, invw = _unique(wm)
    cou = _co(m, wu)
    lo, hi, rho, tq = _curve_samples(m, wu, cou)
    rho_r = rho[invw].reshape(n, -1)
    sc = np.where(rho_r <= I[:, None], s * tq[invw].reshape(n, -1), -np.inf)
    b = np.argmax(sc, axis=1)
    has = np.isfinite(sc[rows, b])
    if has.any():
        k = rows[has]
        jt = b[has] // 2
        lo_k, hi_k = lo[invw].reshape(n, -1)[k, b[has]], hi[invw].reshape(n, -1)[k, b[has]]
        r_exact = _ray_polish(m, th[jt], w[k], _take(co, k), lo_k, hi_k)
        cand.add(k, r_exact * np.cos(th[jt]), r_exact * np.sin(th[jt]), 3)
        r0 = rho_r[k, b[has]]
        d3, q3 = _newton(m, r0 * np.cos(th[jt]), r0 * np.sin(th[jt]), w[k], _take(co, k), "mtpv")
        cand.add(k, d3, q3, 3)
    return _choose(m, cand, n, w, co, I, sv)


def _choose(m, cand, n, w, co, I, sv):
    """The best verified candidate per row: on both limits (within the tolerances), largest s T."""
    rows, d, q, mode = cand.arrays()
    rows = rows.astype(int)
    o = _eval(m, d, q, w[rows], _take(co, rows))
    ok = (o[6] <= V_TOL * m.V_max**2) & (d**2 + q**2 <= I[rows] ** 2 * (1 + I_TOL)) & np.isfinite(o[0]) & _inside(m, d, q)
    score = np.where(ok, sv[rows] * o[0], -np.inf)
    k = _best(rows, n, score, mode, _scale(m, I))
    found = k >= 0
    kk = np.where(found, k, 0)
    return (np.where(found, d[kk] if d.size else 0.0, 0.0), np.where(found, q[kk] if q.size else 0.0, 0.0),
            np.where(found, mode[kk] if mode.size else 0, 0).astype(np.int8))  # fmt: skip


def _envelope_result(m, wm, I, i_d, i_q, mode, shape):
    pd, pq = m.flux(i_d, i_q)
    t_em = torque_from_flux(m.pole_pairs, pd, pq, i_d, i_q)
    co = _co(m, wm)
    t_fe = np.zeros_like(t_em) if co is None else drag_from_flux(m, co, pd, pq)
    t_fe = np.where(mode > 0, t_fe, 0.0)
    t_em = np.where(mode > 0, t_em, 0.0)
    return Envelope(
        wm.reshape(shape), I.reshape(shape), i_d.reshape(shape), i_q.reshape(shape), t_em.reshape(shape),
        (t_em - t_fe).reshape(shape), (t_fe * wm).reshape(shape), mode.reshape(shape),
    )  # fmt: skip


# --------------------------------------------------------------------------- operating points


def _disc_envelopes(m: FluxMapMachine, wu):
    """:func:`_disc_envelope` of both signs, {+1: ..., -1: ...}, the samples shared."""
    th, r, P = m._polar
    cou = _co(m, wu)
    co = None if cou is None else tuple(np.asarray(x)[:, None, None] for x in cou)
    G = P.g((m.pole_pairs * wu)[:, None, None])
    T = np.broadcast_to(P.shaft(co), G.shape)
    return {s: _disc_envelope(m, wu, s, T, G) for s in (1.0, -1.0)}


def _disc_envelope(m: FluxMapMachine, wu, s: float, T, G):
    """The sampled envelope of the discs |i| <= r_k (the polar radii) per speed: the largest s T
    over the feasible samples on the circles up to r_k and on the voltage limit inside them
    (``T``, ``G``: shaft torque and |v|^2 - V^2 on the polar grid per speed). Returns (E, i_d,
    i_q, on_curve), each (n_w, n_r): the value and the point giving it."""
    th, r, _ = m._polar
    cou = _co(m, wu)
    sc = np.where(G <= 0, s * T, -np.inf)  # (n_w, n_th, n_r)
    # where a circle leaves the voltage limit between two rays: the crossing interpolated
    # (in mode 2 the torque changes by about its own value per radian along the circle)
    g0, g1 = G[:, :-1], G[:, 1:]
    cross = (g0 <= 0) != (g1 <= 0)
    f = np.clip(g0 / np.where(cross, g0 - g1, 1.0), 0.0, 1.0)
    sx = np.where(cross, s * (T[:, :-1] + f * (T[:, 1:] - T[:, :-1])), -np.inf)
    thx = th[None, :-1, None] + f * np.diff(th)[None, :, None]
    use = sx > sc[:, :-1]
    sc[:, :-1] = np.where(use, sx, sc[:, :-1])
    th_c = np.where(use, thx, th[None, :-1, None])
    th_c = np.concatenate([th_c, np.broadcast_to(th[-1], th_c[:, :1].shape)], axis=1)
    jc = np.argmax(sc, axis=1)  # best angle per circle
    Ec = np.take_along_axis(sc, jc[:, None, :], 1)[:, 0, :]
    thc = np.take_along_axis(th_c, jc[:, None, :], 1)[:, 0, :]
    _, _, rho, tq = _curve_samples(m, wu, cou)
    rho, tq = rho.reshape(wu.size, -1), tq.reshape(wu.size, -1)
    # the best curve sample within each radius: by current, the running best
    order = np.argsort(np.nan_to_num(rho, nan=np.inf), axis=1)
    rho_s = np.take_along_axis(rho, order, 1)
    sc_s = np.where(np.isfinite(rho_s), s * np.take_along_axis(tq, order, 1), -np.inf)
    run = np.maximum.accumulate(sc_s, axis=1)
    at = np.zeros_like(order)  # the index (in sorted order) of the running best
    best_k = np.zeros(wu.size, int)
    for k in range(1, order.shape[1]):
        best_k = np.where(sc_s[:, k] > run[:, k - 1], k, best_k)
        at[:, k] = best_k
    count = np.array([np.searchsorted(np.nan_to_num(rho_s[i], nan=np.inf), r, side="right") for i in range(wu.size)])
    pos = np.maximum(count - 1, 0)
    Ev = np.where(count > 0, np.take_along_axis(run, pos, 1), -np.inf)
    jv = np.take_along_axis(order, np.take_along_axis(at, pos, 1), 1)
    curve = Ev > Ec
    E = np.maximum(Ec, Ev)
    rv = np.take_along_axis(rho, jv, 1)
    thv = th[jv // 2]
    pd_ = np.where(curve, rv * np.cos(thv), r[None, :] * np.cos(thc))
    pq_ = np.where(curve, rv * np.sin(thv), r[None, :] * np.sin(thc))
    # the disc holds the smaller discs: the running maximum, with its point
    best = np.maximum.accumulate(E, axis=1)
    arg = np.zeros(E.shape, int)
    for k in range(r.size):  # the index of the running maximum (n_r steps over (n_w,) arrays)
        arg[:, k] = np.where(E[:, k] >= best[:, k], k, arg[:, k - 1] if k else 0)
    rows = np.arange(wu.size)[:, None]
    return best, pd_[rows, arg], pq_[rows, arg], curve[rows, arg]


def operating_points(m: FluxMapMachine, speed, torque, current_limit=None) -> OperatingPoints:
    """For each (speed, shaft torque): the minimum-current point that meets the voltage limit,
    or infeasible (NaN, mode 0) if it needs more than ``current_limit`` (default ``m.i_max``),
    as :func:`motor_design.field_weakening.operating_points` for the linear machine."""
    lim_in = m.i_max if current_limit is None else current_limit
    speed, torque, lim = np.broadcast_arrays(*(np.asarray(x, float) for x in (speed, torque, lim_in)))
    shape = speed.shape
    wm, T, L = (x.ravel().copy() for x in (speed, torque, lim))
    if np.any(L > m.reach * (1 + 1e-12)):
        raise ValueError(f"flux map operating points: current limit {float(L.max()):g} A beyond the table's reach {m.reach:g} A")
    i_d, i_q, mode = _operating(m, wm, T, L)
    pd, pq = m.flux(np.nan_to_num(i_d), np.nan_to_num(i_q))
    nan = np.where(mode > 0, 1.0, np.nan)
    w = m.pole_pairs * wm
    v_d, v_q = voltage_from_flux(m.R_s, w, pd, pq, i_d, i_q)
    t_em = torque_from_flux(m.pole_pairs, pd, pq, i_d, i_q) * nan
    co = _co(m, wm)
    p_fe = (np.zeros_like(wm) if co is None else drag_from_flux(m, co, pd, pq) * wm) * nan
    out = (x.reshape(shape) for x in (i_d, i_q, v_d, v_q, t_em, p_fe))
    return OperatingPoints(speed.copy(), torque.copy(), *out, mode.reshape(shape), (mode > 0).reshape(shape))


def _operating(m: FluxMapMachine, wm, T, L):
    n, w, co = wm.size, m.pole_pairs * wm, _co(m, wm)
    _, r, _ = m._polar
    t0 = np.zeros(n) if co is None else -drag_from_flux(m, co, m.psi_m, 0.0)  # shaft torque at zero current
    s = np.where(T >= t0, 1.0, -1.0)
    wu, invw = _unique(wm)
    start_d, start_q = np.full(n, np.nan), np.full(n, np.nan)
    r_est, sure = np.full(n, np.nan), np.zeros(n, bool)
    cand = _Candidates()
    discs = _disc_envelopes(m, wu)
    for side in (1.0, -1.0):
        sel = np.flatnonzero(s == side)
        if sel.size == 0:
            continue
        E, ed, eq, _ = discs[side]
        Er = E[invw[sel]]  # (n_sel, n_r)
        lowest = -discs[-side][0][invw[sel]]  # the least s T within each disc
        # within a disc the torques form an interval (its feasible set is connected): the request
        # must lie between its two ends (with a large resistive drop both can be of one sign)
        reach = (Er >= side * T[sel][:, None]) & (lowest <= side * T[sel][:, None])
        k = np.argmax(reach, axis=1)
        hit = reach[np.arange(sel.size), k]
        k = np.where(hit, k, r.size - 1)
        prev = np.maximum(k - 1, 0)
        e0, e1 = Er[np.arange(sel.size), prev], Er[np.arange(sel.size), k]
        with np.errstate(invalid="ignore"):
            f = np.where(np.isfinite(e0) & (e1 > e0), (side * T[sel] - e0) / np.where(e1 > e0, e1 - e0, 1.0), 1.0)
        r_k = r[prev] + np.clip(f, 0.0, 1.0) * (r[k] - r[prev])
        go = hit & (r[prev] <= L[sel] * (1 + I_TOL))
        pd_, pq_ = ed[invw[sel], k], eq[invw[sel], k]
        scale = np.where(np.hypot(pd_, pq_) > 0, r_k / np.maximum(np.hypot(pd_, pq_), 1e-300), 0.0)
        pd_, pq_ = pd_ * np.minimum(scale, 1.0), pq_ * np.minimum(scale, 1.0)
        # the samples fall short of the exact envelope by up to a grid cell: a request between
        # the two starts from the exact envelope point of its current limit
        kL = np.minimum(np.searchsorted(r, L[sel], side="right"), r.size - 1)  # the first radius above the limit
        near = np.flatnonzero(~go & (side * T[sel] <= Er[np.arange(sel.size), kL] + 0.03 * _scale(m, L[sel])))
        if near.size:
            e = _envelope_points(m, wm[sel][near], L[sel][near], side)
            pe, qe = e[0], e[1]
            te = _eval(m, pe, qe, w[sel][near], _take(co, sel[near]))[0]
            up = (e[2] > 0) & (side * te >= side * T[sel][near] - 1e-9 * _scale(m, L[sel][near]))
            go[near[up]] = True
            pd_[near[up]], pq_[near[up]] = pe[up], qe[up]
        start_d[sel] = np.where(go, pd_, np.nan)
        start_q[sel] = np.where(go, pq_, np.nan)
        r_est[sel] = np.where(go, r_k, np.nan)
        # feasible beyond doubt by the samples: a polished point must then be found
        kin = np.searchsorted(r, 0.98 * L[sel], side="right") - 1
        margin = side * T[sel] + 1e-3 * np.abs(T[sel]) + 1e-3 * _scale(m, L[sel])
        j_in = np.maximum(kin, 0)
        inside_both = (Er[np.arange(sel.size), j_in] >= margin) & (lowest[np.arange(sel.size), j_in] <= 2 * side * T[sel] - margin)
        sure[sel] = (kin >= 0) & inside_both
        zero = hit & (k == 0)  # the request is met at zero current
        cand.add(sel[zero], np.zeros(int(zero.sum())), np.zeros(int(zero.sum())), 1)
    th = m._angles
    if th[0] > 0:  # a table that ends at i_d = th[0]'s ray: the request met on its edge rays
        for side, t_e in ((1.0, th[0]), (-1.0, th[-1])):
            sel = np.flatnonzero(s == side)
            if sel.size:
                r_e = _ray_polish(m, np.full(sel.size, t_e), w[sel], _take(co, sel), np.zeros(sel.size),
                                  np.minimum(L[sel], m.reach), target=T[sel], s=s[sel])  # fmt: skip
                cand.add(sel, r_e * np.cos(t_e), r_e * np.sin(t_e), EDGE)  # no tangency on the edge
    go = np.flatnonzero(np.isfinite(start_d))
    for kind, mode in (("torque_circle", 1), ("torque_voltage", 2)):
        d, q = _newton(m, start_d[go], start_q[go], w[go], _take(co, go), kind, target=T[go])
        cand.add(go, d, q, mode)
    k, _, _, mode = _verify_operating(m, cand, n, w, co, T, L, s)
    # on the voltage limit the torque curve meets it twice around the MTPV point, where the 2D
    # Newton's Jacobian is singular and it may land on either: bracket along the limit instead
    redo = np.flatnonzero(((k < 0) | (mode[np.maximum(k, 0)] == 2)) & np.isfinite(start_d)) if mode.size else np.zeros(0, int)
    if redo.size:
        split_d, split_q = np.full(redo.size, np.nan), np.full(redo.size, np.nan)
        wr, inv_r = _unique(wm[redo])
        for side in (1.0, -1.0):  # the MTPV point of each speed within the tables
            kk = np.flatnonzero(s[redo] == side)
            if kk.size:
                e = _envelope_points(m, wr, np.full(wr.size, m.reach), side)
                split_d[kk] = np.where(e[2] == 3, e[0], np.nan)[inv_r[kk]]
                split_q[kk] = np.where(e[2] == 3, e[1], np.nan)[inv_r[kk]]
        rr, d, q = _curve_root(m, wm[redo], w[redo], _take(co, redo), T[redo], s[redo], L[redo])
        cand.add(redo[rr], d, q, 2)
        for d, q in _mtpv_side_roots(m, split_d, split_q, w[redo], _take(co, redo), T[redo], s[redo]):
            cand.add(redo, d, q, 2)
    k, d, q, mode = _verify_operating(m, cand, n, w, co, T, L, s)
    found = k >= 0
    missed = sure & ~found
    if missed.any():
        raise RuntimeError(
            f"flux-map field weakening: {int(missed.sum())} of {n} torque requests lie within the limits by the "
            f"samples but no polished point converged (first: {wm[missed][0]:g} rad/s, {T[missed][0]:g} N m)"
        )
    kk = np.where(found, k, 0)
    nan = np.where(found, 1.0, np.nan)
    if d.size == 0:
        return np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, np.int8)
    mode = np.where(mode == EDGE, 1, mode)  # reported as MTPA: the current binds, within the tables
    return d[kk] * nan, q[kk] * nan, np.where(found, mode[kk], 0).astype(np.int8)


def _curve_root(m: FluxMapMachine, wm, w, co, T, s, L):
    """The point on the voltage limit with shaft torque T of least current: the voltage limit
    parametrised by the ray angle (its radius on each ray an exact root), the torque's crossing
    bracketed between the two rays of the curve samples of least current that hold it, polished
    by Newton steps with the exact derivative along the curve (bisection when one leaves the
    bracket). Returns (rows, i_d, i_q) of the candidates."""
    n = wm.size
    th = m._angles
    wu, inv = _unique(wm)
    lo, hi, rho, tq = (x[inv] for x in _curve_samples(m, wu, _co(m, wu)))
    f = s[:, None, None] * (tq - T[:, None, None])  # (n, n_th, 2)
    pair = (f[:, :-1] * f[:, 1:] <= 0) & np.isfinite(f[:, :-1]) & np.isfinite(f[:, 1:])
    pair &= np.maximum(rho[:, :-1], rho[:, 1:]) <= L[:, None, None] * 1.02
    cost = np.where(pair, np.minimum(rho[:, :-1], rho[:, 1:]), np.inf).reshape(n, -1)
    b = np.argmin(cost, axis=1)
    ok = np.isfinite(cost[np.arange(n), b])
    k = np.flatnonzero(ok)
    j, br = b[k] // 2, b[k] % 2
    r_lo = np.minimum(lo[k, j, br], lo[k, j + 1, br])
    r_hi = np.maximum(hi[k, j, br], hi[k, j + 1, br])
    brackets = [(k, th[j], th[j + 1], r_lo, r_hi)]
    out_r, out_d, out_q = [], [], []
    for k, t_lo, t_hi, r_lo, r_hi in brackets:
        if k.size == 0:
            continue
        step = m._polar[1][1]  # one radius step either side: the limit's radius between two rays
        r_lo, r_hi = np.maximum(r_lo - step, 0.0), np.minimum(r_hi + step, m.reach)
        ck = _take(co, k)

        def along(t, kk, k=k, ck=ck, r_lo=r_lo, r_hi=r_hi):
            """s (T - T_req) on the voltage limit at ray angle t, and its derivative in t."""
            rr = _ray_polish(m, t, w[k][kk], _take(ck, kk), r_lo[kk], r_hi[kk])
            u_d, u_q = np.cos(t), np.sin(t)
            o = _eval(m, rr * u_d, rr * u_q, w[k][kk], _take(ck, kk))
            g_r = u_d * o[7] + u_q * o[8]
            g_t = rr * (-u_q * o[7] + u_d * o[8])
            with np.errstate(all="ignore"):
                dr = -g_t / g_r
            dT = o[1] * (dr * u_d - rr * u_q) + o[2] * (dr * u_q + rr * u_d)
            return s[k][kk] * (o[0] - T[k][kk]), s[k][kk] * dT

        rows = np.arange(k.size)
        f_lo, f_hi = along(t_lo, rows)[0], along(t_hi, rows)[0]
        good = np.isfinite(f_lo) & np.isfinite(f_hi) & (f_lo * f_hi <= 0)
        if not good.any():
            continue
        gk = np.flatnonzero(good)
        t = _polish(lambda x, kk: along(x, gk[kk]), np.arange(gk.size), t_lo[gk], t_hi[gk], f_lo[gk])
        rr = _ray_polish(m, t, w[k][gk], _take(ck, gk), r_lo[gk], r_hi[gk])
        out_r.append(k[gk])
        out_d.append(rr * np.cos(t))
        out_q.append(rr * np.sin(t))
    if not out_r:
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    return np.concatenate(out_r), np.concatenate(out_d), np.concatenate(out_q)


def _project(m, d, q, w, co, steps=3):
    """Onto the voltage limit along the gradient of |v|^2 (Newton steps on g)."""
    for _ in range(steps):
        o = _eval(m, d, q, w, co, order=1)
        with np.errstate(all="ignore"):
            k = o[6] / (o[7] ** 2 + o[8] ** 2)
        d, q = d - k * o[7], q - k * o[8]
    return d, q


def _mtpv_side_roots(m, e_d, e_q, w, co, T, s):
    """The points of the voltage limit with shaft torque T on either side of the MTPV point
    (e_d, e_q), where s T falls from its maximum: the limit followed by projection (along the
    gradient of |v|^2) of points a distance t along its tangent, the crossing bracketed between
    t = 0 (the MTPV point, s T >= s T_req) and the first of 2, 4, 8 ... times the distance at
    which the torque's quadratic fall-off there reaches the request, then bisected to rounding.
    Near the MTPV point the ray parametrisation degenerates (rays there are nearly tangent to the
    limit) and a 2D Newton on (T - T_req, g) is singular; this needs neither."""
    o = _eval(m, e_d, e_q, w, co, order=1)
    norm = np.hypot(o[7], o[8])
    with np.errstate(all="ignore"):
        t_d, t_q = -o[8] / norm, o[7] / norm
    size = np.hypot(e_d, e_q)
    h = 1e-3 * size
    T0 = o[0]

    def on_limit(t, sg):
        return _project(m, e_d + sg * t * t_d, e_q + sg * t * t_q, w, co)

    def f(t, sg):
        d, q = on_limit(t, sg)
        return s * (_eval(m, d, q, w, co, order=1)[0] - T)

    Tpm = [_eval(m, *on_limit(h, sg), w, co, order=1)[0] for sg in (1.0, -1.0)]
    with np.errstate(all="ignore"):
        kappa = np.abs(Tpm[0] + Tpm[1] - 2 * T0) / h**2
        delta = np.sqrt(np.maximum(2 * s * (T0 - T), 0.0) / kappa)
    delta = np.where(np.isfinite(delta) & (delta > 0), delta, 1e-9 * size)
    out = []
    for sg in (1.0, -1.0):
        lo, hi = np.zeros_like(delta), 2 * delta
        for _ in range(12):  # widen until the request is passed (at most 2^12 x the estimate)
            up = f(hi, sg) > 0
            if not up.any():
                break
            lo, hi = np.where(up, hi, lo), np.where(up, 2 * hi, hi)
        found = (f(lo, sg) >= 0) & (f(hi, sg) <= 0)
        for _ in range(64):  # bisection to rounding
            mid = 0.5 * (lo + hi)
            up = f(mid, sg) > 0
            lo, hi = np.where(up, mid, lo), np.where(up, hi, mid)
        d, q = on_limit(hi, sg)
        out.append((np.where(found, d, np.nan), np.where(found, q, np.nan)))
    return out


def _verify_operating(m: FluxMapMachine, cand, n, w, co, T, L, s):
    """The verified candidate of least current per row (index into the flat candidates, -1 where
    none): the requested torque, both limits, inside the table; a circle tangency must be the
    torque's maximum along its circle (its minimum for generating)."""
    rows_c, d, q, mode = cand.arrays()
    rows_c = rows_c.astype(int)
    o = _eval(m, d, q, w[rows_c], _take(co, rows_c))
    sc = _scale(m, L)[rows_c]
    ok = ((o[6] <= V_TOL * m.V_max**2) & (np.abs(o[0] - T[rows_c]) <= 1e-9 * sc)
          & (d**2 + q**2 <= L[rows_c] ** 2 * (1 + I_TOL)) & _inside(m, d, q))  # fmt: skip
    circle = mode == 1
    f_th, f_th2 = _along_circle(d, q, *o[1:6])
    r2 = d**2 + q**2
    tangent_ok = (np.abs(f_th) <= 1e-8 * sc) & (s[rows_c] * f_th2 <= 1e-9 * sc)
    ok &= ~circle | tangent_ok | (r2 == 0)
    cur = np.where(ok, -np.sqrt(r2), -np.inf)  # the least current is the best
    return _best(rows_c, n, cur, mode, np.maximum(L, 1e-300)), d, q, mode


# --------------------------------------------------------------------------- for reports


def voltage_curve(m: FluxMapMachine, speed_mech: float):
    """The voltage limit |v| = V_max in the current plane at ``speed_mech`` [rad/s], within the
    table's reach: (i_d, i_q) on the rays of the polar grid where they leave the limit (NaN
    where a ray does not meet it)."""
    wu = np.array([float(speed_mech)])
    lo, hi, _, _ = _curve_samples(m, wu, _co(m, wu))
    th = m._angles
    r = _ray_polish(m, th, np.full(th.size, m.pole_pairs * wu[0]), _take(_co(m, wu), np.zeros(th.size, int)), lo[0, :, 1], hi[0, :, 1])
    return r * np.cos(th), r * np.sin(th)


def mtpa_locus(m: FluxMapMachine, currents):
    """The MTPA points (i_d, i_q) of the electromagnetic torque on the circles of the given
    currents [A] (motoring side), polished on the exact model."""
    I = np.atleast_1d(np.asarray(currents, float))
    e = envelope(m, 0.0 * I, I)  # at standstill only the current binds
    return e.i_d, e.i_q


def _unique(a):
    u, inv = np.unique(a, return_inverse=True)
    return u, inv.ravel()


def base_speed(m: FluxMapMachine, current=None, sign: int = 1) -> float:
    """Mechanical speed [rad/s] up to which the envelope of ``current`` (default ``i_max``) is
    in MTPA (mode 1): bisection on the envelope's mode to 1e-9 of the speed (0 when the current
    meets the voltage limit at standstill)."""
    I = float(m.i_max if current is None else current)

    def mtpa(w):
        return envelope(m, np.array([w]), I, sign=sign).mode[0] == 1

    if not mtpa(0.0):
        return 0.0
    lo, hi = 0.0, max(m.V_max / (m.pole_pairs * m.psi_m), 1e-6)  # the no-load voltage reaches the limit there
    while mtpa(hi) and hi < 1e9:
        lo, hi = hi, 2 * hi
    while hi - lo > 1e-9 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mtpa(mid) else (lo, mid)
    return lo


def torque_curve(m: FluxMapMachine, torque: float, i_d):
    """i_q >= 0 on the curve T_em(i_d, i_q) = torque at each i_d [A] (NaN where the tables do not
    reach it): a monotone interpolation of T_em sampled along i_q."""
    i_d = np.asarray(i_d, float)
    q = np.linspace(0.0, m.i_q[-1], 401)
    D, Q = np.meshgrid(i_d, q, indexing="ij")
    inside = _inside(m, D, Q)
    pd, pq = m.flux(np.clip(D, m.i_d[0], m.i_d[-1]), Q)
    T = np.where(inside, torque_from_flux(m.pole_pairs, pd, pq, D, Q), np.nan)
    out = np.full(i_d.size, np.nan)
    for k in range(i_d.size):
        t = np.fmax.accumulate(np.nan_to_num(T[k], nan=-np.inf))
        if np.isfinite(t[-1]) and t[-1] >= torque and np.all(np.isfinite(T[k])):
            out[k] = np.interp(torque, t, q) if np.all(np.diff(t) > 0) else q[np.argmax(t >= torque)]
    return out
