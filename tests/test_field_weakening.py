"""Field weakening (seed 3.5.2): closed forms, brute force and the seed's machine."""

import numpy as np
import pytest

from motor_design.field_weakening import DQMachine, base_speed, envelope, operating_points, voltage_ellipse
from motor_design.pipeline import dq_machine_from_design, dq_machine_from_params, run_design
from motor_design.spec import load_spec

from .conftest import EXAMPLES
from .test_field_weakening_reference import (
    ROWS, check_base_speed, check_envelope, check_operating_points, machine, reference_envelope,
)  # fmt: skip

RPM = np.pi / 30


def spm(R=0.0, psi=0.0281, L=2.55e-5, i_max=1101.67, **kw):
    return DQMachine(2, R, L, L, psi, 19.596, i_max, 20e6, 14000 * RPM, **kw)


def ipm(R=0.0):
    """A salient machine (L_q = 2.5 L_d) with the centre of its ellipses inside the current
    circle, so all three modes appear."""
    return DQMachine(4, R, 0.12e-3, 0.30e-3, 0.045, 180.0, 450.0, 15e6, 16000 * RPM)


def spm_closed_form(m: DQMachine, speed):
    """Isotropic machine, R_s = 0 (seed eqs 3.73-3.77): mode I below the base speed, mode II
    on the intersection i_d = ((V/w)^2 - psi^2 - L^2 I^2) / (2 psi L), mode III at
    (-psi/L, V/(w L)) once that point is inside the circle; zero beyond a finite maximum."""
    w = m.pole_pairs * np.asarray(speed, float)
    psi, L, I, V = m.psi_m, m.L_d, m.i_max, m.V_max
    k = 1.5 * m.pole_pairs * psi
    with np.errstate(divide="ignore", invalid="ignore"):
        flux = V / w
        i_d2 = (flux**2 - psi**2 - (L * I) ** 2) / (2 * psi * L)
        i_q2 = np.sqrt(I**2 - i_d2**2)
        i_q3 = flux / L
    T = np.where(np.hypot(psi, L * I) <= flux, k * I, np.nan)
    mode3 = (np.hypot(psi / L, i_q3) <= I) & np.isnan(T)
    T = np.where(mode3, k * i_q3, T)
    mode2 = np.isnan(T) & (np.abs(i_d2) <= I)
    T = np.where(mode2, k * i_q2, T)
    return np.nan_to_num(T, nan=0.0)


@pytest.mark.parametrize("psi", [0.0281, 0.035, 0.020])
def test_spm_without_resistance_equals_the_closed_form(psi):
    """psi = 0.0281 puts C on the circle (eq 3.88), 0.035 outside (finite maximum speed),
    0.020 inside (modes I, II, III). To 1e-6 at every speed: Newton's residual is 1e-9."""
    m = spm(psi=psi)
    speed = np.linspace(1.0, 20000 * RPM, 400)
    e = envelope(m, speed)
    np.testing.assert_allclose(e.torque, spm_closed_form(m, speed), rtol=1e-6, atol=1e-6 * 93)
    g = envelope(m, speed, sign=-1)
    np.testing.assert_allclose(g.torque, -spm_closed_form(m, speed), rtol=1e-6, atol=1e-6 * 93)
    if psi < 0.0281:
        assert {1, 2, 3} <= set(np.unique(e.mode))
        assert np.all(np.diff(e.mode[e.mode > 0]) >= 0)  # I, then II, then III with speed
    if psi > 0.0281:
        assert (e.mode == 0).any()  # finite maximum speed


def brute_force_envelope(m: DQMachine, speed, sign=1, n=801):
    """Largest sign * T over a fine polar grid of the whole current disc (both signs of i_q:
    near the highest speeds the best motoring torque can be negative), voltage limit with R_s.
    n radii and 8n angles bracket the optimum to about pi / 4n of the angle, 0.1 % of the torque."""
    r = np.linspace(0, m.i_max, n)[:, None]
    th = np.linspace(-np.pi, np.pi, 8 * n)[None, :]
    i_d, i_q = r * np.cos(th), r * np.sin(th)
    out = []
    for s in np.atleast_1d(speed):
        w = m.pole_pairs * s
        v_d = m.R_s * i_d - w * m.L_q * i_q
        v_q = m.R_s * i_q + w * (m.L_d * i_d + m.psi_m)
        T = 1.5 * m.pole_pairs * (m.psi_m * i_q + (m.L_d - m.L_q) * i_d * i_q)
        ok = v_d**2 + v_q**2 <= m.V_max**2
        out.append(sign * np.max(np.where(ok, sign * T, -np.inf)) if ok.any() else np.nan)
    return np.array(out)


MACHINES = [ipm(0.0), ipm(0.02), spm(R=0.87e-3), spm(R=3e-3, psi=0.02)]
MACHINE_IDS = ["ipm", "ipm-R", "spm-R", "spm-R-inner"]


@pytest.mark.parametrize("machine", MACHINES, ids=MACHINE_IDS)
@pytest.mark.parametrize("sign", [1, -1])
def test_envelope_against_the_reference(machine, sign):
    """To 1e-6 of the exact ray-by-ray reference (R_s > 0, L_d != L_q), all modes feasible."""
    speed = np.linspace(200 * RPM, machine.speed_max, 12)
    e = envelope(machine, speed, sign=sign)
    ref = reference_envelope(machine, speed, np.full(speed.size, machine.i_max), sign)[0]
    assert np.all(e.mode > 0)
    np.testing.assert_allclose(e.torque, ref, rtol=1e-6, atol=1e-9 * abs(ref).max())


@pytest.mark.parametrize("machine", MACHINES[1::2], ids=MACHINE_IDS[1::2])
def test_reference_agrees_with_a_grid_search(machine):
    """The reference (and so the solver) is the optimum: a plain grid of the disc comes within
    its resolution (0.2 %) and never beats it."""
    speed = np.linspace(200 * RPM, machine.speed_max, 4)
    for sign in (1, -1):
        ref = reference_envelope(machine, speed, np.full(speed.size, machine.i_max), sign)[0]
        grid = brute_force_envelope(machine, speed, sign)
        np.testing.assert_allclose(ref, grid, rtol=2e-3)
        assert np.all(sign * ref >= sign * grid - 1e-12 * abs(ref).max())


def test_ipm_has_all_three_modes():
    m = ipm(0.02)
    e = envelope(m, np.linspace(0, m.speed_max, 300))
    assert set(np.unique(e.mode)) == {1, 2, 3}
    assert np.all(np.diff(e.mode) >= 0)
    # MTPA at low speed has negative i_d for a salient machine (L_q > L_d)
    assert e.i_d[0] < 0


@pytest.mark.parametrize("machine", [ipm(0.02), spm(R=0.87e-3)], ids=["ipm", "spm"])
def test_minimum_current_points(machine):
    """At every feasible point: the torque is met, the voltage limit holds, the current is
    within the limit, and no point of the same torque on a fine search of the voltage-feasible
    region has less current (brute force along the torque curve, 0.1 %)."""
    speed = np.linspace(0, machine.speed_max, 41)
    torque = np.linspace(-1, 1, 41) * 0.98 * np.nanmax(envelope(machine, 0.0).torque)
    W, T = np.meshgrid(speed, torque, indexing="ij")
    op = operating_points(machine, W, T)
    f = op.feasible
    assert f.mean() > 0.3
    shaft = op.torque_em - op.p_iron / np.where(W > 0, W, 1)
    np.testing.assert_allclose(shaft[f], T[f], rtol=1e-9, atol=1e-9 * abs(T).max())
    v = np.hypot(op.v_d, op.v_q)
    assert np.all(v[f] <= machine.V_max * (1 + 1e-9))
    assert np.all(op.current[f] <= machine.i_max * (1 + 1e-9))
    # brute force: on the torque curve i_q(i_d), the smallest current meeting the voltage limit
    rng = np.random.default_rng(1)
    for k in rng.choice(np.flatnonzero(f.ravel()), 40, replace=False):
        w, t = W.ravel()[k], T.ravel()[k]
        i_d = np.linspace(-machine.i_max * 1.2, machine.i_max * 0.2, 200001)
        den = 1.5 * machine.pole_pairs * (machine.psi_m + (machine.L_d - machine.L_q) * i_d)
        i_q = t / den
        we = machine.pole_pairs * w
        ok = (machine.R_s * i_d - we * machine.L_q * i_q) ** 2 + (machine.R_s * i_q + we * (machine.L_d * i_d + machine.psi_m)) ** 2 <= machine.V_max**2
        best = np.min(np.hypot(i_d, i_q)[ok])
        assert op.current.ravel()[k] == pytest.approx(best, rel=1e-3, abs=1e-3 * machine.i_max)


def test_points_beyond_the_envelope_are_infeasible():
    m = spm(R=0.87e-3)
    speed = np.linspace(0, m.speed_max, 30)
    e = envelope(m, speed)
    op = operating_points(m, speed, e.torque * 1.01)
    assert not op.feasible.any()
    op = operating_points(m, speed, e.torque * 0.99)
    assert op.feasible.all()


def test_voltage_ellipse_is_on_the_limit():
    m = ipm(0.02)
    for s in (1000 * RPM, 9000 * RPM):
        i_d, i_q = voltage_ellipse(m, s)
        w = m.pole_pairs * s
        v = np.hypot(m.R_s * i_d - w * m.L_q * i_q, m.R_s * i_q + w * (m.L_d * i_d + m.psi_m))
        np.testing.assert_allclose(v, m.V_max, rtol=1e-12)


@pytest.fixture(scope="module")
def seed_machine():
    spec, _ = load_spec(EXAMPLES / "seed_table_3_10.yaml")
    return dq_machine_from_params(spec)


def test_seed_table_3_10_reproduction(seed_machine):
    """Table 3.10 converted (L' = 3/2 x 0.017 mH, psi_m = 28.1 mWb), 48 V with the seed's
    (V_DC/2)/sqrt(3/2), R_s = 0.87 mOhm of Table 3.14:
    peak torque 93 N m within 1 %, torque at 14000 rpm 21 N m within 5 %, maximum power
    31 kW within 3 %, continuous torque at 251 A rms 30 N m within 2 %."""
    m = seed_machine
    speed = np.linspace(0, m.speed_max, 1401)
    e = envelope(m, speed)
    assert np.max(e.torque) == pytest.approx(93, rel=0.01)
    assert e.torque[-1] == pytest.approx(21, rel=0.05)  # 20.88
    assert np.max(e.power) == pytest.approx(31e3, rel=0.03)  # 30.6 kW
    cont = envelope(m, speed, np.sqrt(2) * 251)
    assert np.max(cont.torque) == pytest.approx(30, rel=0.02)


def test_seed_base_speed(seed_machine):
    """The transient base speed is 2350 rpm in the seed, read from its circle diagram, which
    neglects R_s (eq 3.73): 2355 rpm here with R_s = 0 (within 2 %). With the resistance
    (eq 3.71) the MTPA point meets the voltage limit at 2272 rpm, 3.3 % lower: the 1 V drop
    across 0.87 mOhm at 1102 A is 5 % of the 19.6 V available."""
    m0 = DQMachine(**{**seed_machine.__dict__, "R_s": 0.0})
    assert base_speed(m0) / RPM == pytest.approx(2350, rel=0.02)
    assert base_speed(seed_machine) / RPM == pytest.approx(2272, rel=2e-3)
    e = envelope(seed_machine, np.array([0.99, 1.01]) * base_speed(seed_machine))
    assert e.mode.tolist() == [1, 2]


def test_regression_no_iron_drag_at_standstill():
    """Regression (review): the hysteresis term made a drag torque at zero speed, so the
    standstill envelope was asymmetric (+122.1 / -123.3 N m)."""
    m = spm(R=0.87e-3, mass_teeth=5.0, mass_yoke=7.0, B_teeth=1.7, B_yoke=1.7, magnetizing_fraction=0.6,
            k_h=0.0296, k_e=1.19e-4)  # fmt: skip
    up, down = envelope(m, 0.0).torque, envelope(m, 0.0, sign=-1).torque
    assert up == pytest.approx(-down, rel=1e-12)
    assert envelope(m, 100.0).p_iron > 0


def test_regression_salient_machine_near_its_envelope():
    """Regression (review): with L_q = 6 L_d points within 0.5 % of the envelope were
    flagged infeasible (Newton converges only linearly near tangency); they are accepted on
    direct checks of voltage and torque."""
    m = DQMachine(4, 0.01, 20e-6, 120e-6, 0.008, 48.0, 400.0, 15e6, 12000 * RPM)
    speed = np.linspace(100 * RPM, m.speed_max, 60)
    for sign in (1, -1):
        e = envelope(m, speed, sign=sign)
        op = operating_points(m, speed, e.torque * 0.995)
        assert op.feasible.all()
        np.testing.assert_array_less(op.current, m.i_max * (1 + 1e-9))


@pytest.mark.parametrize("R", [0.02, 0.06])
@pytest.mark.parametrize("sign", [1, -1])
def test_large_resistive_drop_against_the_reference(R, sign):
    """Regression (review): with R_s i_max / V_max of 0.4 the Newton guesses (exact for R_s = 0)
    failed just above the base speed, and with R_s i_max > V_max (1.2 here) the standstill
    torque came out 0 instead of the MTPA torque at the current V / R_s. With 1.2 the best
    motoring torque turns negative above about 2800 rpm (the voltage limit is then met only
    while braking), which a search of the i_q > 0 half of the disc reported as 0."""
    m = DQMachine(2, R, 1e-4, 1e-4, 0.05, 20.0, 400.0, 10e6, 6000 * RPM)
    speed = np.r_[0.0, np.linspace(50 * RPM, m.speed_max, 15)]
    e = envelope(m, speed, sign=sign)
    ref = reference_envelope(m, speed, np.full(speed.size, m.i_max), sign)[0]
    np.testing.assert_allclose(e.torque, ref, rtol=1e-6, atol=1e-9 * abs(ref).max())
    if R * m.i_max > m.V_max:
        assert abs(e.torque[0]) == pytest.approx(1.5 * 2 * 0.05 * m.V_max / R, rel=1e-12)
        if sign == 1:
            assert e.torque[-1] < 0


# --------------------------------------------------------------------------- issue 12


def test_regression_envelope_rows_near_the_speed_limit():
    """Issue 12: with R_s i_max / V_max = 0.46 and L_q / L_d = 1.03 (psi_m / (L_d i_max) = 2.5: a
    finite maximum speed) the rows of 12 current densities missed values (mode 0) or came out
    up to 99 % low near the highest speeds each reaches: the intersection started from the
    R_s = 0 guess (8 Newton steps, short near tangency or on the other intersection),
    ``disc >= 0`` rejected intersections that exist only through R_s, the motoring search kept to
    i_q > 0, and the resistance guard switched on only above R i / V = 0.2 per row."""
    m = machine(1.03, 2.51, 0.46, 4)
    check_envelope(m, np.linspace(0.0, 3.2, 41) * base_speed(m), ROWS)


@pytest.fixture(scope="module")
def machine_400V():
    """The shipped 400 V design's dq model (iron included), sized by the pipeline."""
    spec, _ = load_spec(EXAMPLES / "p4_400V_12s10p.yaml")
    return dq_machine_from_design(run_design(spec, stop_after="geometry"))


def test_regression_400V_envelope_at_100_krpm(machine_400V):
    """Issue 12: at 100 krpm (7 x the spec's top speed) the envelope maximised T_em (6.30 N m,
    right without iron) and then took off the iron drag of that point (4.71 N m): 1.59 N m at
    the shaft. The shaft torque's own maximum moves to less flux and less drag: 1.609 N m
    (reference, eq 3.92 again and a search of the whole disc). Generating: -11.174 N m."""
    m = machine_400V
    speed = np.array([0.0, 5000, 10500, 13931, 30000, 100000]) * RPM
    ref = check_envelope(m, speed, [1.0])
    assert ref[1][0, -1] == pytest.approx(1.609, abs=1e-3) and ref[-1][0, -1] == pytest.approx(-11.174, abs=1e-3)


def test_regression_400V_generating_points_above_10500_rpm(machine_400V):
    """Issue 12: on the 400 V map grid (201 x 201) 32 feasible generating points above 10.5
    krpm were infeasible: the mode-2 guess ignored the iron drag and started at the ellipse's
    centre, and Newton went to the high-current root (245 A against 216 A). Every point of the
    grid above 10.5 krpm against the reference, the minimum current on a sample."""
    m = machine_400V
    speed = np.linspace(0, m.speed_max, 201)
    t_top = max(np.max(envelope(m, speed).torque), -np.min(envelope(m, speed, sign=-1).torque))
    op = check_operating_points(m, speed[speed > 10500 * RPM], m.i_max, torque=np.linspace(-t_top, t_top, 201), n_current=20)
    assert np.count_nonzero(op.feasible & (op.torque < 0)) > 1500


def test_regression_saliency_3_points_near_the_envelope():
    """Issue 12: L_q = 3 L_d with the ellipse centre deep inside the circle (psi_m / (L_d i_max)
    = 0.45), R_s i_max / V_max = 0.2: 28 feasible points of a 201 x 201 grid, within 2e-5 to
    2e-3 of the envelope, were infeasible: Newton converges only linearly near the tangency of
    the torque curve and the ellipse and the 1e-7 torque acceptance rejected its answer."""
    m = machine(3.0, 0.45, 0.2, 4)
    check_operating_points(m, np.linspace(0, 6 * base_speed(m), 201), m.i_max, n_torque=201, n_current=40)


@pytest.mark.parametrize("machine", MACHINES, ids=MACHINE_IDS)
def test_base_speed_is_where_the_envelope_leaves_mtpa(machine):
    """Mode 1 up to base_speed(m, current, sign) and not above, for every row and both signs;
    with R_s the generating base speed is the higher (the resistive drop opposes the EMF)."""
    check_base_speed(machine, ROWS)
    if machine.R_s > 0:
        assert base_speed(machine, sign=-1) > base_speed(machine)
