"""Field weakening against an independent solve (issue 12).

The reference below shares no code with ``motor_design.field_weakening`` but the machine's
fields: it writes the dq equations (seed eqs 3.66-3.67) and the iron loss (eq 3.92) again and
maximises the torque over the feasible currents ray by ray. On the ray i = rho (cos th, sin th)
the voltage limit |rho Z u + (0, w psi_m)|^2 <= V^2 is a quadratic inequality in rho (an
interval, cut to [0, I]) and the electromagnetic torque a quadratic in rho, so the best point
of each ray is exact (its ends or the vertex). The best ray is found on 2048 angles plus a
geometric cluster (down to 1e-10 rad) around the feasible point nearest the origin (so a
feasible lens too thin for the uniform grid, the last speeds a current reaches, is not
missed), then each of the 6 best local maxima is zoomed 14 times by 41 samples (the interval
shrinks to 1/10 each time, from 6e-3 rad to the last bit of the angle; kinks and the ends of
the feasible angles, where a maximum on both limits lies, need no smoothness). For a machine
with iron the shaft torque along a ray is no quadratic: it is sampled on 24 radii and the best
interior sample refined by 32 golden sections, the ends taken exactly; the search covers the
whole disc, so an interior maximum of T_em - T_fe would show.

Which machines: the property test draws machines without iron (exact reference). Three fixed
machines with iron (an IPM, an SPM with a finite maximum speed and all three loss terms,
alpha = 1.8, and a saliency-3 IPM) are checked here with the reference's own iron loss, and
the shipped 400 V design (iron from its geometry) in ``test_field_weakening.py``.

Tolerances: the solver polishes its roots to 1e-13 rad and the reference's angle to rounding;
near a tangency the ray's interval ends carry ~sqrt(eps) relative error, 1e-8 of the torque.
1e-6 relative therefore separates a wrong answer (the issue's were 1e-4 to 99 %) from
rounding by two orders. Below 5 % of a row's peak (the torque passes through zero near the
highest speeds) the comparison is absolute, 1e-6 of 5 % of the peak. A grid torque within 1e-7
of the largest envelope torque from an envelope end is a tie (either answer is right within
the solvers' tolerances, 1e-10 on |v|^2 and 1e-9 on |i|) and is not counted.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from motor_design.field_weakening import DQMachine, base_speed, envelope, operating_points

RPM = np.pi / 30
N_ANGLES, N_TOP, N_ZOOM, ROUNDS, N_RADII = 2048, 6, 41, 14, 24

# --------------------------------------------------------------------------- the reference


def ray_interval(m: DQMachine, w, I, th):
    """Feasible radii [lo, hi] on the ray at angle th (NaN where none): |rho Z u + b|^2 <= V^2."""
    ux, uy = np.cos(th), np.sin(th)
    zx, zy = m.R_s * ux - w * m.L_q * uy, w * m.L_d * ux + m.R_s * uy
    a = zx**2 + zy**2
    beta = zy * w * m.psi_m
    c = (w * m.psi_m) ** 2 - m.V_max**2
    disc = beta**2 - a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        q = -(beta + np.copysign(np.sqrt(np.maximum(disc, 0.0)), beta))  # stable roots q / a, c / q
        r1, r2 = np.where(a > 0, q / a, -np.inf), np.where(q != 0, c / q, np.inf)
        r1, r2 = np.minimum(r1, r2), np.maximum(r1, r2)
        r1, r2 = np.where(a > 0, r1, -np.inf), np.where(a > 0, r2, np.inf)
    ok = np.where(a > 0, disc >= 0, c <= 0)
    lo, hi = np.maximum(r1, 0.0), np.minimum(r2, I)
    ok &= lo <= hi
    return np.where(ok, lo, np.nan), np.where(ok, hi, np.nan)


def ref_iron_torque(m: DQMachine, i_d, i_q, wm):
    """P_fe / w_m: k_h B^alpha f + k_e B^2 f^2 + k_a B^1.5 f^1.5 per kg (eq 3.92), teeth and yoke,
    B = B_0 |(psi_m + k_m L_d i_d, k_m L_q i_q)| / psi_m."""
    f = m.pole_pairs * wm / (2 * np.pi)
    km = m.magnetizing_fraction
    flux2 = ((m.psi_m + km * m.L_d * i_d) ** 2 + (km * m.L_q * i_q) ** 2) / m.psi_m**2
    p = 0.0
    for mass, B0 in ((m.mass_teeth, m.B_teeth), (m.mass_yoke, m.B_yoke)):
        B2 = B0**2 * flux2
        p = p + mass * (m.k_h * (B2 if m.alpha == 2 else B2 ** (m.alpha / 2)) * f + m.k_e * B2 * f**2)
        if m.k_a:
            p = p + mass * m.k_a * B2**0.75 * f**1.5
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(wm > 0, p / np.where(wm > 0, wm, 1.0), 0.0)


def ref_shaft_torque(m: DQMachine, i_d, i_q, wm):
    T = 1.5 * m.pole_pairs * (m.psi_m * i_q + (m.L_d - m.L_q) * i_d * i_q)
    return T - ref_iron_torque(m, i_d, i_q, wm) if m.mass_teeth + m.mass_yoke > 0 else T


def ray_best(m: DQMachine, wm, I, s, th):
    """max s * T_shaft along the ray at angle th within the limits (-inf where no point)."""
    w = m.pole_pairs * wm
    lo, hi = ray_interval(m, w, I, th)
    ux, uy = np.cos(th), np.sin(th)
    if m.mass_teeth + m.mass_yoke == 0:  # T = A1 rho + A2 rho^2: the ends or the vertex
        A1, A2 = 1.5 * m.pole_pairs * m.psi_m * uy, 1.5 * m.pole_pairs * (m.L_d - m.L_q) * ux * uy
        with np.errstate(invalid="ignore", divide="ignore"):
            rv = np.clip(-A1 / (2 * A2), lo, hi)
        cands = [lo, hi, np.where(np.isfinite(rv), rv, lo)]
        best = np.max([s * (A1 * r + A2 * r * r) for r in cands], axis=0)
    else:  # sampled radii, the best interior sample refined by golden sections
        x = np.linspace(0, 1, N_RADII)
        rho = lo[..., None] + (hi - lo)[..., None] * x
        F = s * ref_shaft_torque(m, rho * ux[..., None], rho * uy[..., None], np.asarray(wm)[..., None])
        k = np.clip(np.argmax(np.where(np.isfinite(F), F, -np.inf), axis=-1), 1, N_RADII - 2)
        a = np.take_along_axis(rho, (k - 1)[..., None], -1)[..., 0]
        b = np.take_along_axis(rho, (k + 1)[..., None], -1)[..., 0]
        g = (np.sqrt(5) - 1) / 2

        def val(r):
            return s * ref_shaft_torque(m, r * ux, r * uy, wm)

        c, d = b - g * (b - a), a + g * (b - a)
        fc, fd = val(c), val(d)
        for _ in range(32):  # the bracket to 2e-7 of two samples: the torque to rounding (smooth there)
            left = fc > fd  # keep [a, d], d <- c; else keep [c, b], c <- d
            a, b = np.where(left, a, c), np.where(left, d, b)
            new = np.where(left, b - g * (b - a), a + g * (b - a))
            fn = val(new)
            c, d = np.where(left, new, d), np.where(left, c, new)
            fc, fd = np.where(left, fn, fd), np.where(left, fc, fn)
        mid = val(0.5 * (a + b))
        best = np.fmax(np.fmax(F[..., 0], F[..., -1]), mid)
    return np.where(np.isfinite(lo), best, -np.inf)


def nearest_feasible(m: DQMachine, wm):
    """(angle, distance) of the voltage-feasible current nearest the origin (angle NaN, distance
    0 when the origin is feasible): (1 + mu Z'Z) i = -mu Z'b, |Z i + b| = V, one root in mu."""
    w = m.pole_pairs * wm
    Z = np.array([[m.R_s, -w * m.L_q], [w * m.L_d, m.R_s]])
    b = np.array([0.0, w * m.psi_m])
    if b @ b <= m.V_max**2:
        return np.nan, 0.0

    def point(mu):
        return np.linalg.solve(np.eye(2) + mu * Z.T @ Z, -mu * Z.T @ b)

    def excess(mu):
        v = Z @ point(mu) + b
        return v @ v - m.V_max**2

    hi = 1.0
    while excess(hi) > 0:
        hi *= 10
    i = point(brentq(excess, 0.0, hi, xtol=1e-300, rtol=1e-15, maxiter=1000))
    return np.arctan2(i[1], i[0]), np.hypot(*i)


def reference_envelope(m: DQMachine, speed, current, s):
    """Signed largest s * T_shaft at each (speed, current) pair (1-D arrays); NaN where no
    current within the limit meets the voltage limit."""
    speed, current = np.broadcast_arrays(np.asarray(speed, float), np.asarray(current, float))
    us, inv = np.unique(speed, return_inverse=True)
    near = np.array([nearest_feasible(m, w) for w in us])[inv.ravel()]
    off = np.logspace(-10, -0.5, 150)
    cluster = np.where(np.isfinite(near[:, :1]), near[:, :1], 0.0) + np.r_[-off[::-1], 0.0, off]
    uniform = np.broadcast_to(np.linspace(-np.pi, np.pi, N_ANGLES, endpoint=False), (speed.size, N_ANGLES))
    th = np.sort(np.concatenate([uniform, cluster], 1), 1)
    W, I = speed[:, None], current[:, None]
    F = ray_best(m, W, I, s, th)
    local = (F >= np.roll(F, 1, 1)) & (F >= np.roll(F, -1, 1)) & np.isfinite(F)
    top = np.argsort(np.where(local, -F, np.inf), axis=1)[:, :N_TOP]
    n = th.shape[1]
    a = np.take_along_axis(th, (top - 1) % n, 1) - np.where(top == 0, 2 * np.pi, 0)
    b = np.take_along_axis(th, (top + 1) % n, 1) + np.where(top == n - 1, 2 * np.pi, 0)
    best = np.max(np.where(np.isfinite(F), F, -np.inf), axis=1)
    x = np.linspace(0, 1, N_ZOOM)
    for _ in range(ROUNDS):
        t = a[..., None] + (b - a)[..., None] * x
        Ft = ray_best(m, W[..., None], I[..., None], s, t)
        j = np.argmax(Ft, axis=-1)
        best = np.maximum(best, np.max(Ft, axis=(1, 2)))
        a = np.take_along_axis(t, np.maximum(j - 2, 0)[..., None], -1)[..., 0]
        b = np.take_along_axis(t, np.minimum(j + 2, N_ZOOM - 1)[..., None], -1)[..., 0]
    empty = (near[:, 1] > current * (1 + 1e-12)) | ~np.isfinite(best)
    return np.where(empty, np.nan, s * best), near[:, 1]


# --------------------------------------------------------------------------- the checks


def machine(saliency, psi_ratio, r_ratio, pole_pairs=4, V=100.0, I=300.0, psi=0.05, **iron):
    """L_q / L_d = saliency, psi_m / (L_d i_max) = psi_ratio (above 1: a finite maximum speed),
    R_s i_max / V_max = r_ratio."""
    L_d = psi / (psi_ratio * I)
    return DQMachine(pole_pairs, r_ratio * V / I, L_d, saliency * L_d, psi, V, I, 10e6, 1000.0, **iron)


ROWS = np.array([0.025, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])  # seed Fig 3.23's J / J_peak


def check_envelope(m: DQMachine, speed, fractions, rel=1e-6):
    """Every row and both signs against the reference: 1e-6 relative where the reference exceeds 5 %
    of the row's peak, 1e-6 of that 5 % elsewhere; mode 0 exactly where the reference finds no
    current (thin-lens ties within 1e-9 of the limit aside); every reported point within both
    limits. Returns the reference envelopes {sign: (rows, speeds)}."""
    S, C = np.meshgrid(speed, m.i_max * np.asarray(fractions))
    refs = {}
    for s in (1, -1):
        e = envelope(m, S, C, sign=s)
        ref, r_near = (x.reshape(S.shape) for x in reference_envelope(m, S.ravel(), C.ravel(), s))
        refs[s] = ref
        w = m.pole_pairs * S
        vd, vq = m.R_s * e.i_d - w * m.L_q * e.i_q, m.R_s * e.i_q + w * (m.L_d * e.i_d + m.psi_m)
        on = e.mode > 0
        assert np.all(np.hypot(vd, vq)[on] <= m.V_max * (1 + 1e-9))
        assert np.all(np.hypot(e.i_d, e.i_q)[on] <= C[on] * (1 + 1e-9))
        np.testing.assert_allclose(e.torque[on], ref_shaft_torque(m, e.i_d, e.i_q, S)[on], rtol=1e-12, atol=1e-12 * m.i_max)
        clear = np.abs(r_near - C) > 1e-9 * C
        assert np.array_equal((e.mode == 0)[clear], np.isnan(ref)[clear]), "mode 0 <=> the reference finds no current"
        peak = np.nanmax(np.abs(ref), axis=1, keepdims=True)
        tol = rel * np.maximum(np.abs(ref), 0.05 * peak)
        both = on & np.isfinite(ref)
        err = np.abs(e.torque - ref)
        bad = both & (err > tol)
        assert not bad.any(), (
            f"sign {s}: {np.count_nonzero(bad)} points off, worst {np.max(err[both] / tol[both]):.3g} x tol, at "
            f"{S[bad][:3]} rad/s, {C[bad][:3]} A: {e.torque[bad][:3]} against {ref[bad][:3]} N m"
        )
    return refs


def check_operating_points(m: DQMachine, speed, lim, n_torque=41, band=1e-7, n_current=None, torque=None):
    """Every grid point is feasible exactly when the reference puts its torque between the
    generating and motoring envelopes of ``lim`` (points within ``band`` of the top torque of an
    envelope end are ties and skipped); a feasible point meets its torque and both limits with
    no less current reaching it (the reference at 1 - 1e-6 of its current does not; on
    ``n_current`` of them if given). ``torque``: the grid's torques (default: n_torque to 1.05 x
    the largest envelope torque)."""
    ref = {s: reference_envelope(m, speed, np.full(speed.size, lim), s)[0] for s in (1, -1)}
    top = np.nanmax(np.abs(np.r_[ref[1], ref[-1]]))
    torque = np.linspace(-1.05, 1.05, n_torque) * top if torque is None else np.asarray(torque, float)
    W, T = np.meshgrid(speed, torque, indexing="ij")
    op = operating_points(m, W, T, lim)
    hi, lo = ref[1][:, None], ref[-1][:, None]
    truth = (T <= hi) & (T >= lo)
    tie = (np.abs(T - hi) <= band * top) | (np.abs(T - lo) <= band * top)
    wrong = (op.feasible != truth) & ~tie
    assert not wrong.any(), (
        f"{np.count_nonzero(wrong & truth)} feasible points missed, {np.count_nonzero(wrong & ~truth)} infeasible "
        f"ones accepted, at {W[wrong][:4]} rad/s, {T[wrong][:4]} N m"
    )
    f = op.feasible
    assert np.all(np.isnan(op.i_d[~f])) and np.all(op.mode[~f] == 0) and np.all(np.isin(op.mode[f], (1, 2)))
    np.testing.assert_allclose(ref_shaft_torque(m, op.i_d, op.i_q, W)[f], T[f], rtol=1e-9, atol=1e-9 * top)
    w = m.pole_pairs * W
    v = np.hypot(m.R_s * op.i_d - w * m.L_q * op.i_q, m.R_s * op.i_q + w * (m.L_d * op.i_d + m.psi_m))
    assert np.all(v[f] <= m.V_max * (1 + 1e-9)) and np.all(op.current[f] <= lim * (1 + 1e-9))
    check = f & (op.current > 1e-6 * lim) & ~tie
    if n_current is not None and np.count_nonzero(check) > n_current:
        keep = np.random.default_rng(0).choice(np.flatnonzero(check), n_current, replace=False)
        check = np.isin(np.arange(check.size), keep).reshape(check.shape)
    if check.any():
        less = op.current[check] * (1 - 1e-6)
        up = reference_envelope(m, W[check], less, 1)[0]
        down = reference_envelope(m, W[check], less, -1)[0]
        reach = (T[check] <= up) & (T[check] >= down)
        where = f"{W[check][reach][:3]} rad/s, {T[check][reach][:3]} N m"
        assert not reach.any(), f"{np.count_nonzero(reach)} points reachable with less current: {where}"
    return op


def check_base_speed(m: DQMachine, fractions):
    """MTPA (mode 1) up to base_speed(current, sign), never just above it."""
    for s in (1, -1):
        for fr in fractions:
            wb = base_speed(m, fr * m.i_max, s)
            if wb == 0:
                continue
            e = envelope(m, wb * np.array([0.5, 1 - 1e-8, 1 + 1e-8, 1.001]), fr * m.i_max, s)
            assert e.mode[:2].tolist() == [1, 1] and 1 not in e.mode[2:], (s, fr, e.mode)


# --------------------------------------------------------------------------- the property test

machines = st.builds(
    machine,
    saliency=st.floats(1.0, 3.0),
    psi_ratio=st.floats(0.4, 3.0),
    r_ratio=st.one_of(st.just(0.0), st.floats(0.0, 0.5)),
    pole_pairs=st.integers(1, 8),
)


@settings(max_examples=16, deadline=None, phases=(Phase.explicit, Phase.reuse, Phase.generate))  # no shrinking: minutes
@given(m=machines, phase=st.floats(0.0, 1.0))
def test_random_machines_against_the_reference(m, phase):
    """Random SPM and IPM machines without iron (saliency 1-3, finite and infinite maximum
    speed, R_s i_max / V_max 0-0.5): every current-density row, both signs, speeds to 8 x base;
    the operating points of the grid at the peak and at a third of the current."""
    w_top = 8 * base_speed(m)
    speed = np.r_[0.0, (np.arange(1, 24) - phase) / 23 * w_top]
    check_envelope(m, speed, ROWS)
    for lim in (m.i_max, m.i_max / 3):
        check_operating_points(m, speed, lim)
    check_base_speed(m, ROWS[[0, 4, 11]])


STEEL = dict(k_h=0.0296, alpha=2.0, k_e=1.19e-4, k_a=0.0)  # M400-50A (motor_design.materials)
IRON = {
    "ipm": machine(2.5, 0.8, 0.1, 4, mass_teeth=3.0, mass_yoke=4.0, B_teeth=1.6, B_yoke=1.4,
                   magnetizing_fraction=0.6, **STEEL),
    "spm-finite-speed": machine(1.0, 1.3, 0.3, 3, mass_teeth=2.0, mass_yoke=3.0, B_teeth=1.7, B_yoke=1.5,
                                magnetizing_fraction=0.9, k_h=0.03, alpha=1.8, k_e=1.5e-4, k_a=2e-3),
    "ipm-saliency-3": machine(3.0, 0.5, 0.25, 2, mass_teeth=4.0, mass_yoke=4.0, B_teeth=1.8, B_yoke=1.6,
                              magnetizing_fraction=0.5, **STEEL),
}  # fmt: skip


@pytest.mark.parametrize("name", list(IRON))
def test_machines_with_iron_against_the_reference(name):
    """With the iron drag (the reference's own eq 3.92 and a search over the whole disc, so an
    interior maximum of T_em - T_fe would show): the envelope at the peak and a third of the
    current, the operating points of the grid, the base speed."""
    m = IRON[name]
    speed = np.r_[0.0, np.linspace(0.05, 8.0, 11) * base_speed(m)]
    check_envelope(m, speed, [1 / 3, 1.0])
    check_operating_points(m, speed, m.i_max, n_current=20)
    check_base_speed(m, [1 / 3, 1.0])
