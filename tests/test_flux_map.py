"""Field weakening of a machine given by flux-linkage tables (issue 17, item 4).

Independent references:

- **Linear tables.** Bicubic splines reproduce a linear table exactly, so the tables of a linear
  dq machine are that machine. Its envelope is compared with the ray-by-ray reference of
  ``test_field_weakening_reference`` (which shares no code with either solver), to the same
  1e-6 it holds the linear solver to. Its minimum-current points are compared with the linear
  solver's (a different algorithm: ellipse parametrisation and closed-form loci, itself checked
  against that reference and a grid search), and their feasibility with the reference's
  envelopes.
- **A saturated machine** with cross-saturation, its flux linkages the gradient of a co-energy
  (so reciprocal, d psi_d / d i_q = d psi_q / d i_d): against a brute-force search of the same
  tables over 2.5e5 currents of the half disc. A grid point within the limits bounds the best
  torque from below (and the least current of a request from above, see the test), and the
  solver's answer is verified to meet both limits (so it cannot beat the truth): the checks are
  one-sided and need no tolerance but rounding (1e-9). At standstill the MTPA torque is checked
  against a 2e5-angle search of each circle (1e-8).
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st

from maps.io import read_map_file, write_map_file
from maps.validate import check_map_file
from motor_design import field_weakening as fw
from motor_design import flux_map as fm
from motor_design.operating_maps import build_maps

from .test_field_weakening import MACHINE_IDS, MACHINES
from .test_field_weakening_reference import IRON, machine, reference_envelope

ROWS = np.array([0.1, 1 / 3, 0.7, 1.0])


def _speeds(m, phase=0.37, n=13, top=8.0):
    return np.r_[0.0, (np.arange(1, n) - phase) / (n - 1) * top * fw.base_speed(m)]


def check_against_reference(m: fw.DQMachine, f: fm.FluxMapMachine, speed, rows=ROWS, rel=1e-6):
    """The flux-map envelope of the linear machine's tables against the independent reference:
    1e-6 relative above 5 % of a row's peak, 1e-6 of that 5 % below (as the linear solver is
    held); every reported point within both limits (evaluated on the linear model)."""
    S, C = np.meshgrid(speed, m.i_max * rows)
    for s in (1, -1):
        e = fm.envelope(f, S, C, sign=s)
        ref, _ = (x.reshape(S.shape) for x in reference_envelope(m, S.ravel(), C.ravel(), s))
        got = np.where(e.mode > 0, e.torque, np.nan)
        peak = np.nanmax(np.abs(ref), axis=1, keepdims=True)
        err = np.abs(np.nan_to_num(got, nan=1e9) - np.nan_to_num(ref, nan=1e9)) / np.maximum(np.abs(np.nan_to_num(ref)), 0.05 * peak)
        both_empty = np.isnan(got) & np.isnan(ref)
        bad = (err > rel) & ~both_empty
        assert not bad.any(), (s, S[bad][:3], C[bad][:3], got[bad][:3], ref[bad][:3])
        vd, vq = fw.dq_voltage(m.R_s, m.L_d, m.L_q, m.psi_m, m.pole_pairs * S, e.i_d, e.i_q)
        on = e.mode > 0
        assert np.all(vd[on] ** 2 + vq[on] ** 2 <= m.V_max**2 * (1 + 1e-9))
        assert np.all(np.hypot(e.i_d, e.i_q)[on] <= C[on] * (1 + 1e-9))


def check_points_against_linear(m: fw.DQMachine, f: fm.FluxMapMachine, speed, n_torque=41):
    """Minimum-current points: feasibility identical to the linear solver's and the current
    equal to 1e-9 of i_max, over torques to 1.05 x the peak, both signs."""
    top = float(np.max(fw.envelope(m, speed).torque))
    W, T = np.meshgrid(speed, np.linspace(-1.05, 1.05, n_torque) * top, indexing="ij")
    a, b = fw.operating_points(m, W, T), fm.operating_points(f, W, T)
    assert np.array_equal(a.feasible, b.feasible), (W[a.feasible != b.feasible][:3], T[a.feasible != b.feasible][:3])
    ok = a.feasible
    np.testing.assert_allclose(b.current[ok], a.current[ok], rtol=0, atol=1e-9 * m.i_max)
    np.testing.assert_allclose(b.torque_em[ok], a.torque_em[ok], rtol=1e-9, atol=1e-9 * top)
    np.testing.assert_allclose(b.p_iron[ok], a.p_iron[ok], rtol=1e-9, atol=1e-12)


LINEAR = dict(zip(MACHINE_IDS, MACHINES)) | {f"iron-{k}": v for k, v in IRON.items()}
LINEAR["reverse-saliency"] = machine(0.6, 1.5, 0.2, 3)  # L_q < L_d: MTPA at i_d > 0


@pytest.mark.parametrize("name", list(LINEAR))
def test_linear_tables_give_the_linear_machine(name):
    """Tables over the whole disc (i_d to +i_max): the envelope of every row and both signs
    against the independent reference, the minimum-current points against the linear solver."""
    m = LINEAR[name]
    f = fm.flux_map_from_dq(m, positive_d=1.0)
    speed = _speeds(m)
    check_against_reference(m, f, speed)
    check_points_against_linear(m, f, speed)


machines = st.builds(
    machine,
    saliency=st.floats(0.6, 3.0),
    psi_ratio=st.floats(0.4, 3.0),
    r_ratio=st.one_of(st.just(0.0), st.floats(0.0, 0.5)),
    pole_pairs=st.integers(1, 8),
)


@settings(max_examples=12, deadline=None, phases=(Phase.explicit, Phase.reuse, Phase.generate))
@given(m=machines, phase=st.floats(0.0, 1.0))
def test_random_linear_tables_against_the_reference(m, phase):
    """Random machines (saliency 0.6-3, finite and infinite maximum speed, R_s i_max / V_max
    0-0.5, 1-8 pole pairs), their tables over the whole disc."""
    f = fm.flux_map_from_dq(m, positive_d=1.0)
    speed = _speeds(m, phase, n=9)
    check_against_reference(m, f, speed)
    check_points_against_linear(m, f, speed, n_torque=21)


# --------------------------------------------------------------------------- a saturated machine

P, R_S, V_MAX, I_MAX, PSI_A, L_D, L_Q = 4, 0.02, 100.0, 300.0, 0.05, 0.25e-3, 0.50e-3
K_SAT = 0.35  # inductances down by 35 % at i_max
C_CROSS = 0.3 * PSI_A / I_MAX**2  # psi_d down by 15 % of the magnet's at i_q = i_max


def coenergy_flux(i_d, i_q, k_sat=K_SAT, c_cross=C_CROSS, L_d=L_D, L_q=L_Q):
    """psi = grad W of the co-energy W = psi_a i_d + P/2 - k P^2 / (4 P0) - c i_d i_q^2 / 2,
    P = L_d i_d^2 + L_q i_q^2, P0 = (L_d + L_q) i_max^2 / 2: saturating, cross-coupled,
    reciprocal."""
    P_ = L_d * i_d**2 + L_q * i_q**2
    P0 = 0.5 * (L_d + L_q) * I_MAX**2
    psi_d = PSI_A + L_d * i_d * (1 - k_sat * P_ / P0) - 0.5 * c_cross * i_q**2
    psi_q = L_q * i_q * (1 - k_sat * P_ / P0) - c_cross * i_d * i_q
    return psi_d, psi_q


def saturated_machine(R=R_S, n_table=(31, 61), n_grid=401, source="co-energy test model", **flux):
    """The co-energy machine's tables (``flux``: coenergy_flux's parameters) and the brute force:
    its torque and voltage coefficients on a grid of the half disc |i| <= i_max, i_d <= 0,
    evaluated on the machine's own tables."""
    i_d, i_q = np.linspace(-I_MAX, 0.0, n_table[0]), np.linspace(-I_MAX, I_MAX, n_table[1])
    D, Q = np.meshgrid(i_d, i_q, indexing="ij")
    f = fm.FluxMapMachine(P, R, V_MAX, I_MAX, 10e6, 1000.0, i_d, i_q, *coenergy_flux(D, Q, **flux), source=source)
    gd, gq = np.meshgrid(np.linspace(-I_MAX, 0.0, n_grid), np.linspace(-I_MAX, I_MAX, 2 * n_grid - 1), indexing="ij")
    keep = np.hypot(gd, gq) <= I_MAX
    gd, gq = gd[keep], gq[keep]
    pd, pq = f.flux(gd, gq)
    v0 = fw.voltage_from_flux(R, 0.0, pd, pq, gd, gq)
    v1 = fw.voltage_from_flux(R, 1.0, pd, pq, gd, gq)
    return f, {"i": np.hypot(gd, gq), "T": fw.torque_from_flux(P, pd, pq, gd, gq), "v0": v0,
               "v1": (v1[0] - v0[0], v1[1] - v0[1])}  # fmt: skip


@pytest.fixture(scope="module")
def saturated():
    return saturated_machine()


def _feasible(grid, w, I):
    vd = grid["v0"][0] + w * grid["v1"][0]
    vq = grid["v0"][1] + w * grid["v1"][1]
    return (vd**2 + vq**2 <= V_MAX**2) & (grid["i"] <= I)


def _grid_bound(grid, w, I, T_req):
    """An upper bound of the least current that gives T_req at speed w within I: the smallest
    disc holding a grid point within the limits at or beyond the request and one at or short of
    it (the feasible set within a disc is connected, so its torques form an interval). inf where
    the grid holds no such pair."""
    s = 1.0 if T_req >= 0 else -1.0
    ok = _feasible(grid, P * w, I)
    high, low = ok & (s * grid["T"] >= s * T_req), ok & (s * grid["T"] <= s * T_req)
    if not (high.any() and low.any()):
        return np.inf
    return max(np.min(grid["i"][high]), np.min(grid["i"][low]))


def check_points_against_grid(grid, W, T, op):
    """Each feasible point has no more current than the grid's bound (1e-9: rounding); an
    infeasible one has no pair of grid points around its request."""
    for (k, j), w in np.ndenumerate(W):
        bound = _grid_bound(grid, w, I_MAX, T[k, j])
        if op.feasible[k, j]:
            assert op.current[k, j] <= min(bound, I_MAX) * (1 + 1e-9), (w, T[k, j], op.current[k, j], bound)
        else:
            assert bound == np.inf, (w, T[k, j])


def test_the_tables_are_reciprocal(saturated):
    f, _ = saturated
    d, q = np.meshgrid(np.linspace(-280, -10, 7), np.linspace(-280, 280, 9), indexing="ij")
    j = f._jets(d.ravel(), q.ravel())
    np.testing.assert_allclose(j[3], j[4], rtol=2e-3, atol=1e-9)  # d psi_d/d i_q = d psi_q/d i_d (spline of a reciprocal map)


def test_saturated_mtpa_at_standstill_is_the_best_of_each_circle(saturated):
    """At zero speed only the current binds: the MTPA torque of each circle, to 1e-8 of a
    2e5-angle search on the same tables (the half plane the tables cover)."""
    f, _ = saturated
    I = np.array([30.0, 100.0, 200.0, 300.0])
    e = fm.envelope(f, np.zeros(I.size), I)
    th = np.linspace(np.pi / 2, np.pi, 200001)
    for k, r in enumerate(I):
        pd, pq = f.flux(r * np.cos(th), r * np.sin(th))
        best = np.max(fw.torque_from_flux(P, pd, pq, r * np.cos(th), r * np.sin(th)))
        assert e.torque[k] == pytest.approx(best, rel=1e-8)
        assert e.mode[k] == 1


@pytest.mark.parametrize("sign", [1, -1])
def test_saturated_envelope_against_a_brute_force_search(saturated, sign):
    """Speeds through all three regimes and four currents: the solver's torque is at least the
    best grid point's (1e-9 of the peak) and its point meets both limits; where a grid point is
    within the limits the envelope is not empty."""
    f, grid = saturated
    speed = np.r_[0.0, np.linspace(50.0, 2400.0, 24)]
    for I in (0.1 * I_MAX, I_MAX / 3, 0.7 * I_MAX, I_MAX):
        e = fm.envelope(f, speed, I, sign=sign)
        peak = np.max(np.abs(e.torque))
        for k, w in enumerate(speed):
            ok = _feasible(grid, P * w, I)
            if not ok.any():
                continue  # a lens thinner than the grid: nothing to compare
            best = sign * np.max(sign * grid["T"][ok])
            assert e.mode[k] > 0, (I, w)
            assert sign * e.torque[k] >= sign * best - 1e-9 * peak, (I, w, e.torque[k], best)
            pd, pq = f.flux(e.i_d[k], e.i_q[k])
            vd, vq = fw.voltage_from_flux(R_S, P * w, pd, pq, e.i_d[k], e.i_q[k])
            assert vd**2 + vq**2 <= V_MAX**2 * (1 + 1e-9) and np.hypot(e.i_d[k], e.i_q[k]) <= I * (1 + 1e-9)
    assert {1, 2, 3} <= set(np.unique(fm.envelope(f, speed, I_MAX).mode))  # all three regimes occur


def test_saturated_minimum_current_against_a_brute_force_search(saturated):
    """Minimum-current points of a speed-torque grid. Within a disc |i| <= r the feasible
    currents are connected, so their torques form an interval, and the minimum current of a
    request is the least r whose interval holds it: two grid points within the limits, one at or
    beyond the request and one at or short of it, bound it from above (``_grid_bound``). So:
    each feasible point meets its torque and both limits (verified here) with no more current
    than that bound (1e-9: rounding), and a request the solver calls infeasible has no such
    pair of grid points."""
    f, grid = saturated
    speed = np.array([0.0, 200.0, 600.0, 1000.0, 1500.0, 2200.0])
    top = float(np.max(fm.envelope(f, speed).torque))
    W, T = np.meshgrid(speed, np.linspace(-1.0, 1.0, 21) * top, indexing="ij")
    op = fm.operating_points(f, W, T)
    assert op.feasible.mean() > 0.5 and {1, 2} <= set(np.unique(op.mode))
    pd, pq = f.flux(np.nan_to_num(op.i_d), np.nan_to_num(op.i_q))
    t = fw.torque_from_flux(P, pd, pq, op.i_d, op.i_q)
    np.testing.assert_allclose(t[op.feasible], T[op.feasible], rtol=0, atol=1e-8 * top)
    vd, vq = fw.voltage_from_flux(R_S, P * W, pd, pq, op.i_d, op.i_q)
    assert np.all((vd**2 + vq**2)[op.feasible] <= V_MAX**2 * (1 + 1e-9))
    check_points_against_grid(grid, W, T, op)


def test_an_optimum_on_the_tables_edge(saturated):
    """Reverse saliency (L_q < L_d) puts the MTPA point at i_d > 0, outside tables that end at
    i_d = 0: the answer is the best point of the tables (on their edge, i_d = 0), never a value
    the splines would give beyond it."""
    m = machine(0.6, 1.5, 0.0, 3)
    f = fm.flux_map_from_dq(m)  # i_d <= 0 only
    e = fm.envelope(f, np.zeros(3), m.i_max * np.array([0.3, 0.6, 1.0]))
    np.testing.assert_allclose(e.i_d, 0.0, atol=1e-9 * m.i_max)
    np.testing.assert_allclose(e.torque, 1.5 * m.pole_pairs * m.psi_m * m.i_max * np.array([0.3, 0.6, 1.0]), rtol=1e-12)
    op = fm.operating_points(f, 0.0, 0.5 * e.torque[-1])
    assert op.i_d == pytest.approx(0.0, abs=1e-9 * m.i_max) and op.current == pytest.approx(0.5 * m.i_max, rel=1e-9)


# --------------------------------------------------------------------------- maps and the map file


def test_maps_from_tables_conserve_power_and_say_their_model(saturated, tmp_path):
    """build_maps on a flux-map machine: P_el = T w + p_loss at every feasible point, the map
    file's /machine model is flux_map, /flux_map holds the tables, and the file reads back."""
    f, _ = saturated
    mp = build_maps(f, 150.0, [5e6, 10e6], 5e6, n_speed=21, n_torque=21)
    g, ok = mp.grid, mp.feasible
    W = np.broadcast_to(mp.speed[:, None], ok.shape)
    T = np.broadcast_to(mp.torque[None, :], ok.shape)
    p_el = 1.5 * (g["v_d"] * g["i_d"] + g["v_q"] * g["i_q"])
    np.testing.assert_allclose(p_el[ok], (T * W + g["p_loss"])[ok], rtol=1e-9, atol=1e-6)
    path = write_map_file(tmp_path / "maps.h5", mp, "spec: test\n", "test")
    assert check_map_file(path) == []
    mm = read_map_file(path)
    assert mm.model == "flux_map" and mm.machine["flux_map_source"] == "co-energy test model"
    np.testing.assert_array_equal(mm.flux_map["psi_d"], f.psi_d)
    with h5py.File(path, "r+") as h:
        h["flux_map/psi_q"][0, 0] = np.nan
    assert any("/flux_map/psi_q" in p for p in check_map_file(path))


def test_a_linear_map_file_says_dq_linear(tmp_path):
    m = MACHINES[0]
    mp = build_maps(m, 2 * m.V_max, [m.current_density_max], m.current_density_max / 2, n_speed=11, n_torque=11)
    mm = read_map_file(write_map_file(tmp_path / "maps.h5", mp, "", "test"))
    assert mm.model == "dq_linear" and mm.flux_map is None


# --------------------------------------------------------------------------- bad tables


def _table(**kw):
    i_d, i_q = np.linspace(-300, 0, 7), np.linspace(-300, 300, 9)
    D, Q = np.meshgrid(i_d, i_q, indexing="ij")
    args = dict(pole_pairs=4, R_s=0.01, V_max=100.0, i_max=300.0, current_density_max=10e6, speed_max=1000.0,
                i_d=i_d, i_q=i_q, psi_d=0.05 + 1e-4 * D, psi_q=2e-4 * Q)  # fmt: skip
    args.update(kw)
    return fm.FluxMapMachine(**args)


@pytest.mark.parametrize(
    "kw, message",
    [
        (dict(i_max=400.0), "does not cover the half disc"),
        (dict(i_d=np.linspace(0, -300, 7)), "strictly increasing"),
        (dict(psi_d=np.full((7, 9), np.nan)), "psi_d holds 63 non-finite"),
        (dict(psi_q=np.zeros((9, 7))), "psi_q has shape (9, 7)"),
        (dict(i_q=np.linspace(-300, 300, 3), psi_d=np.zeros((7, 3)), psi_q=np.zeros((7, 3))), "at least 4"),
        (dict(psi_d=np.full((7, 9), -0.05)), "psi_d at zero current"),
        (dict(V_max=float("inf")), "V_max = inf"),
        (dict(R_s=-1.0), "R_s = -1.0"),
        (dict(psi_d=np.full((7, 9), 3e4)), "psi_d reaches 3e+04 Wb"),
        (dict(i_d=np.linspace(-3e6, 0, 7)), "i_d reaches 3e+06 A"),
    ],
)
def test_bad_tables_are_refused_in_one_line(kw, message):
    with pytest.raises(ValueError, match=None) as exc:
        _table(**kw)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_both_machines_have_the_iron_fields():
    """IRON_FIELDS names every iron field of DQMachine and FluxMapMachine (the constructors that
    copy a machine's iron from one to the other use it)."""
    import dataclasses

    def iron(cls):
        names = {f.name for f in dataclasses.fields(cls)}
        return {n for n in names if n in fw.IRON_FIELDS or n.startswith(("mass_", "B_", "k_"))} | {"alpha", "magnetizing_fraction"}

    assert iron(fw.DQMachine) == iron(fm.FluxMapMachine) == set(fw.IRON_FIELDS)


def test_currents_beyond_the_tables_are_refused():
    f = _table()
    with pytest.raises(ValueError, match="beyond the table's reach"):
        fm.envelope(f, [0.0], 301.0)
    with pytest.raises(ValueError, match="beyond the table's reach"):
        fm.operating_points(f, 0.0, 1.0, current_limit=400.0)


# --------------------------------------------------------------------------- imported tables and the machine spec


def _saturated_grid(n_d=16, n_q=31, q_min=-I_MAX):
    i_d = np.linspace(-I_MAX, 0.0, n_d)
    i_q = np.linspace(q_min, I_MAX, n_q)
    D, Q = np.meshgrid(i_d, i_q, indexing="ij")
    return (D, Q, *coenergy_flux(D, Q))


def test_a_syre_file_in_its_own_axes_reads_as_the_machine(tmp_path):
    """SyR-e's FluxMap_dq (meshgrid matrices, SR axes: the magnet on -q, only i_q >= 0 in PM
    axes) written by scipy from the co-energy model: read back turned to PM axes (i_d = -Iq,
    i_q = Id, psi_d = -Fq, psi_q = Fd, worked from SyR-e's convention) and mirrored to i_q < 0
    by the symmetry, it equals the model's tables."""
    from scipy.io import savemat

    from motor_design.flux_tables import read_flux_tables

    D, Q, Pd, Pq = _saturated_grid(q_min=0.0)
    # SR axes: Id_sr = i_q, Iq_sr = -i_d, Fd_sr = psi_q, Fq_sr = -psi_d; MATLAB meshgrid: Id_sr along columns
    sr = {"Id": Q.T, "Iq": -D.T, "Fd": Pq.T, "Fq": -Pd.T, "T": 1.5 * P * (Pd * Q - Pq * D).T}
    savemat(tmp_path / "fm.mat", {"motorModel": {"FluxMap_dq": sr}})
    t = read_flux_tables(tmp_path / "fm.mat")
    assert "SR axes" in t["source"]
    D2, Q2 = np.meshgrid(t["i_d"], t["i_q"], indexing="ij")
    pd, pq = coenergy_flux(D2, Q2)
    assert t["i_q"][0] == pytest.approx(-I_MAX) and t["i_d"][-1] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(t["psi_d"], pd, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(t["psi_q"], pq, rtol=1e-12, atol=1e-15)
    # the top-level variables of SyR-e's idiq_fdfq_n256.mat, in PM axes
    savemat(tmp_path / "pm.mat", {"Id": D.T, "Iq": Q.T, "Fd": Pd.T, "Fq": Pq.T})
    t2 = read_flux_tables(tmp_path / "pm.mat")
    assert "PM axes" in t2["source"]
    np.testing.assert_allclose(t2["psi_d"], t["psi_d"], rtol=1e-12)


def test_motulator_npz_and_csv_layouts(tmp_path):
    from motor_design.flux_tables import read_flux_tables

    D, Q, Pd, Pq = _saturated_grid()
    np.savez(tmp_path / "mm.npz", i_s_dq=D + 1j * Q, psi_s_dq=Pd + 1j * Pq)
    rows = "\n".join(",".join(repr(float(x)) for x in r) + ",0" for r in zip(D.ravel(), Q.ravel(), Pd.ravel(), Pq.ravel()))
    (tmp_path / "fm.csv").write_text("# co-energy model\ni_d_A,i_q_A,psi_d_Wb,psi_q_Wb,torque_Nm\n" + rows + "\n")
    for name in ("mm.npz", "fm.csv"):
        t = read_flux_tables(tmp_path / name)
        np.testing.assert_allclose(t["psi_d"], Pd, rtol=1e-15)
        np.testing.assert_allclose(t["psi_q"], Pq, rtol=1e-15)


@pytest.mark.parametrize(
    "content, message",
    [
        (b"i_d_A,i_q_A,psi_d_Wb\n0,0,0.05\n", "no column 'psi_q_Wb'"),
        (b"i_d_A,i_q_A,psi_d_Wb,psi_q_Wb\n0,0,0.05,x\n", "row 2 is not numbers"),
        (b"i_d_A,i_q_A,psi_d_Wb,psi_q_Wb\n0,0,0.05,0\n-1,0,0.05,0\n-1,1,0.05,0\n", "not the full grid"),
        (b"i_d_A,i_q_A,psi_d_Wb,psi_q_Wb\n0,0,nan,0\n0,1,0.05,0\n1,0,0.05,0\n1,1,0.05,0\n", "non-finite"),
        (b"\xff\xfe\x00garbage", "not UTF-8"),
    ],
)
def test_broken_tables_are_one_line_errors(tmp_path, content, message):
    from motor_design.flux_tables import read_flux_tables
    from motor_design.spec import SpecError

    (tmp_path / "bad.csv").write_bytes(content)
    with pytest.raises(SpecError) as exc:
        read_flux_tables(tmp_path / "bad.csv")
    assert message in str(exc.value) and "\n" not in str(exc.value)
    (tmp_path / "bad.mat").write_bytes(b"MATLAB 5.0 MAT-file, not really")
    with pytest.raises(SpecError, match="not a readable syre flux map"):
        read_flux_tables(tmp_path / "bad.mat")


def test_design_motor_on_a_machine_given_by_its_flux_map(tmp_path, capsys):
    """A machine spec with machine.flux_map: design-motor builds its maps on the tables, the map
    file says flux_map and carries them, the report's circle diagram is drawn; a spec that also
    gives L_d, or tables short of the current limit, is a one-line exit-2 error, nothing written."""
    import yaml

    from motor_design.cli import main

    D, Q, Pd, Pq = _saturated_grid()
    np.savez(tmp_path / "tables.npz", i_d=D[:, 0], i_q=Q[0], psi_d=Pd, psi_q=Pq)
    spec = {
        "name": "saturated-test", "machine": {
            "pole_pairs": P, "frame": "amplitude_invariant", "R_s_mOhm": 1e3 * R_S, "current_rms_peak_A": float(I_MAX / np.sqrt(2)),
            "current_rms_continuous_A": float(I_MAX / np.sqrt(2) / 3), "current_density_peak_A_mm2": 10, "speed_max_rpm": 12000,
            "flux_map": {"file": "tables.npz", "end_winding_inductance_uH": 5.0}},
        "supply": {"dc_voltage_V": 200, "modulation": "seed"}, "maps": {"n_speed": 41, "n_torque": 41},
    }  # fmt: skip
    path = tmp_path / "machine.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    out = tmp_path / "out"
    assert main([str(path), "-o", str(out), "-q"]) == 0
    mm = read_map_file(out / "maps.h5")
    assert mm.model == "flux_map" and "end winding 5 uH added" in mm.machine["flux_map_source"]
    np.testing.assert_allclose(mm.flux_map["psi_d"], Pd + 5e-6 * D, rtol=1e-12)
    np.testing.assert_allclose(mm.flux_map["psi_q"], Pq + 5e-6 * Q, rtol=1e-12)
    assert (out / "fig_3_22_circle_diagram.png").stat().st_size > 10_000
    capsys.readouterr()
    for change, message in ((dict(L_d_uH=100.0), "with flux_map"), (dict(current_rms_peak_A=400.0), "does not cover the half disc")):
        bad = yaml.safe_load(yaml.safe_dump(spec))
        bad["machine"].update(change)
        path.write_text(yaml.safe_dump(bad, sort_keys=False))
        out2 = tmp_path / f"out-{len(message)}"
        assert main([str(path), "-o", str(out2), "-q"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err
        assert not out2.exists()


def test_the_shipped_flux_map_example(tmp_path):
    """examples/seed_48V_flux_map.yaml: the seed design given by its field solution's flux maps.
    Its standstill peak torque, from the tables' 1.5 p (psi_d i_q - psi_q i_d), agrees with the
    field solution's own Arkkio torque at the q-axis point of the peak current (the CSV's torque
    column, an independent computation from the air-gap field) within 1.5 %; and the report warns
    that the saturated machine does not reach 14000 rpm."""
    import json

    from motor_design.cli import main

    from .conftest import EXAMPLES

    out = tmp_path / "out"
    assert main([str(EXAMPLES / "seed_48V_flux_map.yaml"), "-o", str(out), "-q"]) == 0
    mm = read_map_file(out / "maps.h5")
    assert mm.model == "flux_map" and "seed_48V_fem.csv" in mm.machine["flux_map_source"]
    text = (EXAMPLES / "flux_maps" / "seed_48V_fem.csv").read_text().splitlines()
    data = np.array([[float(x) for x in ln.split(",")] for ln in text if ln and not ln.startswith(("#", "i_d"))])
    k = np.argmin(np.abs(data[:, 0]) + np.abs(data[:, 1] - data[:, 1].max()))
    i_max = np.sqrt(2) * 840.5
    arkkio = data[k, 4] * i_max / data[k, 1]  # the table's q-axis point is at the design's i_max, 0.01 % above
    peak = float(np.nanmax(mm.envelope["torque_max"]))
    # the dq torque is 0.7 % above Arkkio at this point (fem.json), and the MTPA angle's gain over
    # the q axis is a few tenths of a percent: 1.5 % bounds both, the q axis bounds it below
    assert arkkio * (1 - 0.015) <= peak <= arkkio * (1 + 0.015)
    design = json.loads((out / "design.json").read_text())
    assert any("no operating point above" in w for w in design["warnings"])
    assert design["speed_reach"]["last_speed_with_a_current"] < design["speed_reach"]["speed_max"]


@pytest.mark.parametrize("name", ["iron-spm-finite-speed", "spm-R-inner"])
def test_the_last_speeds_a_current_reaches(name):
    """Just below the highest speed each current reaches, the feasible arc of the current circle
    is thinner than the rays' spacing (a thin lens around the circle's point deepest inside the
    voltage limit): the envelope there still matches the independent reference (regression: it
    reported no current at 2925 rad/s where the linear machine gives -5.45 N m)."""
    m = LINEAR[name]
    f = fm.flux_map_from_dq(m, positive_d=1.0)
    for frac in (1 / 3, 1.0):
        I = frac * m.i_max
        lo, hi = fw.base_speed(m, I), 100 * fw.base_speed(m, I)
        if fw.envelope(m, hi, I).mode > 0:
            continue  # this current reaches every speed
        for _ in range(60):  # the highest speed with a current, by bisection on the linear solver
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if fw.envelope(m, mid, I).mode > 0 else (lo, mid)
        speed = lo * (1 - np.array([1e-6, 1e-4, 1e-3, 1e-2]))
        check_against_reference(m, f, speed, rows=np.array([frac]))


@settings(max_examples=8, deadline=None, phases=(Phase.explicit, Phase.reuse, Phase.generate))
@given(k_sat=st.floats(0.0, 0.5), c_cross=st.floats(0.0, 0.4), saliency=st.floats(1.0, 3.0),
       r_ratio=st.one_of(st.just(0.0), st.floats(0.0, 0.3)), phase=st.floats(0.0, 1.0))  # fmt: skip
def test_random_saturated_machines_against_brute_force(k_sat, c_cross, saliency, r_ratio, phase):
    """Random saturation (inductances down by 0-50 % at i_max), cross-coupling, saliency and
    resistive drop: the envelope at least the grid's best, the minimum current at most any grid
    point's that reaches the request, infeasible only where no grid point reaches it (the
    one-sided bounds of the fixed saturated machine's tests, no tolerance but rounding)."""
    f, grid = saturated_machine(R=r_ratio * V_MAX / I_MAX, n_table=(21, 41), n_grid=201, k_sat=k_sat,
                                c_cross=c_cross * PSI_A / I_MAX**2, L_q=saliency * L_D)  # fmt: skip
    w_b = fm.base_speed(f)
    speed = np.r_[0.0, (np.arange(1, 7) - phase) / 6 * 6 * max(w_b, 10.0)]
    for sign in (1, -1):
        e = fm.envelope(f, speed, sign=sign)
        for k, w in enumerate(speed):
            ok = _feasible(grid, P * w, I_MAX)
            if ok.any():
                assert e.mode[k] > 0 and sign * e.torque[k] >= np.max(sign * grid["T"][ok]) - 1e-9 * abs(e.torque).max()
    top = float(np.max(np.abs(fm.envelope(f, speed).torque)))
    W, T = np.meshgrid(speed, np.linspace(-1.0, 1.0, 9) * top, indexing="ij")
    op = fm.operating_points(f, W, T)
    check_points_against_grid(grid, W, T, op)


def test_regression_both_limits_of_one_sign():
    """With a large resistive drop (R_s i_max = 0.46 V_max) the motoring limit turns negative
    at high speed: at 426 rad/s this machine's torques span -145.2 to -60.1 N m, so -57 N m is
    out of reach though the generating side reaches 57 N m of braking. Found by the property
    test (it raised: the samples' check looked at one end of the interval only)."""
    m = machine(saliency=1.3, psi_ratio=2.7751410937843253, r_ratio=0.46075288462240704, pole_pairs=8)
    f = fm.flux_map_from_dq(m, positive_d=1.0)
    speed = _speeds(m, 0.7105312321611831, n=9)
    check_points_against_linear(m, f, speed, n_torque=21)


def test_regressions_of_the_review():
    """Found by an independent review: (1) a call whose every request is infeasible raised
    IndexError instead of returning mode 0; (2) with iron, requests within 1e-6 of the zero-current
    shaft torque -T_fe(0) (currents below a milliampere) raised or took 87 A: the Newton's step
    test had no floor, and the drag's rounding is ~1e-16 A; (3) a request at the MTPV envelope's
    own torque was infeasible (the crossings either side of the MTPV point were Newton roots from
    estimated starts, now bisected along the voltage limit)."""
    m = machine(0.6, 1.5, 0.2, 3)
    f = fm.flux_map_from_dq(m, positive_d=1.0)
    for args in ((4 * fw.base_speed(m), 9.0), (0.0, 1.0, 1e-3)):
        a, b = fw.operating_points(m, *args), fm.operating_points(f, *args)
        assert b.mode == a.mode == 0 and np.isnan(b.current)
    m = IRON["ipm"]
    f = fm.flux_map_from_dq(m, positive_d=1.0)
    for w, T in ((91.65544983549036, -0.36097325933501445), (183.31089967098072, -0.42966848820297054),
                 (366.62179934196143, -0.5668789459381607)):  # fmt: skip
        a, b = fw.operating_points(m, w, T), fm.operating_points(f, w, T)
        assert b.mode == 1 and b.current == pytest.approx(a.current, abs=1e-9 * m.i_max)
    m = fw.DQMachine(6, 0.06912353617929873, 0.00019823722878211845, 0.0006277999021527764, 0.05, 100, 300, 1e7, 1000)
    f = fm.flux_map_from_dq(m, positive_d=1.0)
    e = fm.envelope(f, 547.6967557988195)
    assert e.mode == 3
    a, b = fw.operating_points(m, 547.6967557988195, e.torque), fm.operating_points(f, 547.6967557988195, e.torque)
    # at the MTPV point the current is ill-conditioned in the torque (its torque is stationary
    # along the limit): the 1e-9 torque tolerance of both solvers allows ~1e-8 of i_max
    assert b.feasible and b.current == pytest.approx(a.current, abs=1e-7 * m.i_max)
