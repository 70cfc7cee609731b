"""The 2D finite-element check (issue 17) against problems with a known answer.

Reference 1 (closed form, worked here independently of the FE code): a slotless rotor in a
smooth stator, every material linear, magnetised radially with B_rem = B_0 cos(p theta) r.
In each annular layer A = f(r) sin(p theta) with f = a r^p + b r^-p (+ c r in the magnet,
c = p B_0 / (p^2 - 1), the particular solution of f'' + f'/r - p^2 f / r^2 = -p B_0 / r);
f and nu f' are continuous at each interface (a radial B_rem has no tangential part, so no
surface current), f is bounded at the centre and zero at the stator's outer radius. Then
B_r = (p / r) f(r) cos(p theta).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from motor_design.fem import post
from motor_design.fem.magnetostatics import MU_0, Problem, solve
from motor_design.fem.mesh import sector_mesh
from motor_design.pipeline import run_design
from motor_design.spec import load_spec

from .conftest import EXAMPLES


@pytest.fixture(scope="module")
def seed_design():
    spec, _ = load_spec(EXAMPLES / "seed_48V.yaml")
    return run_design(spec, stop_after="geometry")


def layered_field(radii, nu, p, b0, magnet_layer):
    """f(r) coefficients (a_i, b_i) of A = f(r) sin(p theta) for annular layers between
    ``radii`` (0 = r_0 < r_1 < ... < r_n, A = 0 at r_n), reluctivities ``nu``, the magnet in
    layer ``magnet_layer``. Returns a function r -> (f, f')."""
    n = len(nu)
    c = np.zeros(n)
    c[magnet_layer] = p * b0 / (p * p - 1)
    # unknowns: a_0 (b_0 = 0), then a_i, b_i for i >= 1
    idx = {(0, "a"): 0}
    for i in range(1, n):
        idx[(i, "a")], idx[(i, "b")] = 2 * i - 1, 2 * i
    m = 2 * n - 1
    M, rhs = np.zeros((m, m)), np.zeros(m)

    def basis(i, r):
        """(f, f') of the unknowns of layer i at r, and the particular part."""
        row, drow = np.zeros(m), np.zeros(m)
        row[idx[(i, "a")]] = r**p
        drow[idx[(i, "a")]] = p * r ** (p - 1)
        if i > 0:
            row[idx[(i, "b")]] = r**-p
            drow[idx[(i, "b")]] = -p * r ** (-p - 1)
        return row, drow, c[i] * r, c[i]

    k = 0
    for i in range(n - 1):
        r = radii[i + 1]
        f0, d0, pf0, pd0 = basis(i, r)
        f1, d1, pf1, pd1 = basis(i + 1, r)
        M[k], rhs[k] = f0 - f1, pf1 - pf0
        M[k + 1], rhs[k + 1] = nu[i] * d0 - nu[i + 1] * d1, nu[i + 1] * pd1 - nu[i] * pd0
        k += 2
    f, _, pf, _ = basis(n - 1, radii[n])
    M[k], rhs[k] = f, -pf
    x = np.linalg.solve(M, rhs)

    def field(r):
        i = int(np.searchsorted(radii, r) - 1)
        row, drow, pf, pd = basis(min(max(i, 0), n - 1), r)
        return row @ x + pf, drow @ x + pd

    return field


@pytest.fixture(scope="module")
def slotless(seed_design):
    g = dataclasses.replace(seed_design.geometry, alpha_m=1.0)
    return g, sector_mesh(g, gap_layers=3, slotless=True)


def _closed_form_error(g, mesh, mu_iron, mu_rec, b0):
    """The largest relative difference of B_r's fundamental on two circles in the gap between
    the field solution and the closed form."""
    import matplotlib.tri as mtri

    p = g.poles // 2

    def rem(x, y, _j):
        r = np.hypot(x, y)
        br = b0 * np.cos(p * np.arctan2(y, x))
        return np.array([br * x / r, br * y / r])

    sol = solve(mesh, Problem(curve=None, mu_iron=mu_iron, mu_rec=mu_rec, b_rem_field=rem))
    radii = [0.0, g.R_ri, g.R_ro - g.l_m, g.R_ro, g.R_si, g.R_so]
    nu = np.array([1 / mu_iron, 1 / mu_iron, 1 / mu_rec, 1.0, 1 / mu_iron]) / MU_0
    field = layered_field(radii, nu, p, b0, magnet_layer=2)
    worst = 0.0
    for rc in (g.R_ro + 0.25 * g.g, g.R_ro + 0.75 * g.g):
        keep = mesh.rotor[mesh.triangles].all(axis=0) == (rc < mesh.r_band)
        used, inv = np.unique(mesh.triangles[:, keep], return_inverse=True)
        tri = mtri.Triangulation(sol.points[0, used], sol.points[1, used], inv.reshape(3, -1).T)
        th = (np.arange(2000) + 0.5) / 2000 * mesh.angle
        e = np.flatnonzero(keep)[tri.get_trifinder()(rc * np.cos(th), rc * np.sin(th))]
        br = sol.B[0, e] * np.cos(th) + sol.B[1, e] * np.sin(th)
        fem = 2 * np.mean(br * np.cos(p * th))  # the fundamental's amplitude over whole periods
        ref = p / rc * field(rc)[0]
        worst = max(worst, abs(fem / ref - 1))
    return worst


@pytest.mark.parametrize("mu_iron", [1000.0, 50.0])
def test_slotless_rotor_matches_the_closed_form(slotless, mu_iron):
    """B_r's fundamental on circles in the gap within 1 % of the closed form (linear iron of
    relative permeability ``mu_iron``: 1000 a well-designed machine's unsaturated steel, 50 a
    deeply saturated one, where the iron's reluctance counts). 1 % is the issue's bound; this
    mesh (3 elements across the gap) gives 0.01 % and 0.03 %, and a magnet term with air's
    reluctivity instead of the recoil permeability's fails it by 5 %."""
    g, mesh = slotless
    assert _closed_form_error(g, mesh, mu_iron, 1.05, 1.2) < 0.01


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(log_mu=st.floats(np.log(3.0), np.log(1e5)), mu_rec=st.floats(1.0, 1.3), b0=st.floats(-1.5, 1.5).filter(lambda b: abs(b) > 0.05))
def test_slotless_closed_form_over_random_materials(slotless, log_mu, mu_rec, b0):
    """The same over random linear iron (mu_r 3 ... 1e5), recoil permeability and remanence
    of either sign: within 1 %."""
    g, mesh = slotless
    assert _closed_form_error(g, mesh, float(np.exp(log_mu)), mu_rec, b0) < 0.01


# --------------------------------------------------------------------------- the machine


@pytest.fixture(scope="module")
def seed_fem(seed_design):
    """The seed design's sector, shipped mesh (2 elements across the gap), at 20 degC."""
    from motor_design.fem.magnetostatics import steel_curve
    from motor_design.fem.study import FEMSettings, _band_segments, _Machine, _problem
    from motor_design.materials import STEELS

    g, lay, e = seed_design.geometry, seed_design.layout, seed_design.parameters
    mesh = sector_mesh(g, gap_layers=2, n_band=_band_segments(g, lay, FEMSettings()))
    curve = steel_curve(STEELS["M400-50A"], seed_design.sizing_inputs.stacking_factor)
    problem = _problem(seed_design.sizing_inputs.magnet, 20.0, curve)
    # phase A's axis: -60 deg electrical from the d axis at position 0 for this layout (the
    # no-load sweep of run_fem finds it; test_run_fem_finds_the_frame checks that)
    return _Machine(mesh, problem, lay, e.turns_per_coil, e.parallel_paths, np.radians(-60.0)), e


def _torque_and_psi(m, position, i_d, i_q):
    sol, dq, t = m.point(position, i_d, i_q)
    return sol, dq, t


@pytest.mark.parametrize("example", ["seed_48V", "p4_400V_12s10p"])
def test_the_sector_is_the_whole_machine(example):
    """The sector's (anti)periodic sides and the sliding interface's wrap: the seed machine's
    180-degree periodic sector and the 400 V 12-slot/10-pole machine's 180-degree
    anti-periodic one give the whole machine's phase flux linkages and torque, for a rotor
    turned off its symmetric position and an unbalanced current (what a wrong sign at a side
    or at the wrap would spoil). 0.5 %: the two meshes differ (measured 0.1 %)."""
    from motor_design.fem.magnetostatics import steel_curve
    from motor_design.fem.study import _problem
    from motor_design.materials import STEELS

    spec, _ = load_spec(EXAMPLES / f"{example}.yaml")
    res = run_design(spec, stop_after="geometry")
    g, lay, e = res.geometry, res.layout, res.parameters
    problem = _problem(res.sizing_inputs.magnet, 20.0, steel_curve(STEELS["M400-50A"]))
    out = []
    for whole in (False, True):
        mesh = sector_mesh(g, gap_layers=2, whole=whole)
        k = int(round(np.radians(7.0) / mesh.band_step))
        from motor_design.fem.magnetostatics import element_areas

        J = post.current_density(mesh, lay, e.turns_per_coil, e.parallel_paths, np.array([1.0, -0.2, -0.8]) * e.i_cont,
                                 element_areas(mesh))  # fmt: skip
        sol = solve(mesh, problem, J, position=k)
        out.append((post.flux_linkage(mesh, sol, lay, e.turns_per_coil, e.parallel_paths), post.torque_arkkio(mesh, sol),
                    k * mesh.band_step))  # fmt: skip
    (psi_s, t_s, a_s), (psi_w, t_w, a_w) = out
    assert a_s == pytest.approx(a_w, abs=np.radians(0.2))  # the same rotor position to a band step
    assert psi_s == pytest.approx(psi_w, rel=0.005, abs=0.005 * np.max(np.abs(psi_w)))
    assert t_s == pytest.approx(t_w, rel=0.005)
    assert abs(t_w) > 1.0  # a loaded point, not a cogging zero


def test_mesh_convergence_of_flux_linkage_and_rated_torque(seed_design, seed_fem):
    """The shipped mesh (2 elements across the gap, a slot pitch / 12 elsewhere) against one
    with 6 across and a slot pitch / 24 (about 7 times the elements): the no-load d-axis flux
    linkage and the torque at the continuous current within 1 % (the issue's bound; measured
    0.05 % and 0.1 %, and an 8-layer mesh of 195,000 elements moves neither by more)."""
    from motor_design.fem.study import FEMSettings, _band_segments, _Machine

    m, e = seed_fem
    g, lay = seed_design.geometry, seed_design.layout
    st = FEMSettings(gap_layers=6, size=g.tau_s / 24)
    fine = _Machine(sector_mesh(g, size=st.size, gap_layers=6, n_band=_band_segments(g, lay, st)), m.problem, lay, m.turns,
                    m.paths, m.theta_a)  # fmt: skip
    for machine in (m, fine):
        machine.result = (machine.solve(0)[2][0], machine.point(0, 0.0, e.i_cont)[2])
    assert fine.mesh.triangles.shape[1] > 5 * m.mesh.triangles.shape[1]
    assert m.result[0] == pytest.approx(fine.result[0], rel=0.01)
    assert m.result[1] == pytest.approx(fine.result[1], rel=0.01)


def test_arkkio_maxwell_and_the_flux_linkage_torque_agree(seed_fem):
    """At the continuous and the peak current on the q axis: Arkkio's torque against the
    Maxwell stress on four circles in the gap (within 2 %, the issue's bound; measured
    0.05 %), and against 1.5 p (psi_d i_q - psi_q i_d) from the same field's flux linkages,
    averaged over a sixth of an electrical period (the ripple's period, which the
    flux-linkage torque does not carry; within 2 %, measured 0.7 %); the torque is odd in i_q
    where the rotor is symmetric (position 0: no cogging)."""
    m, e = seed_fem
    steps = int(round(2 * np.pi / m.p / 6 / m.mesh.band_step))
    for current in (e.i_cont, e.i_max):
        sol, dq, t = m.point(0, 0.0, current)
        assert post.torque_maxwell(m.mesh, sol) == pytest.approx(t, rel=0.02)
        ark, flux = [], []
        for k in np.round(np.arange(4) * steps / 4).astype(int):
            sol, dq, t = m.point(int(k), 0.0, current)
            ark.append(t)
            flux.append(1.5 * m.p * (dq[0] * current - dq[1] * 0.0))
        assert np.mean(flux) == pytest.approx(np.mean(ark), rel=0.02)
        assert m.point(0, 0.0, -current)[2] == pytest.approx(-m.point(0, 0.0, current)[2], rel=0.01)


def test_linear_iron_gives_the_analytic_inductance(seed_design, seed_fem):
    """With linear iron (mu_r 1e4), the analytic model's assumption, the field solution's L_d
    and L_q equal the winding-function air-gap inductance plus the slot leakage (the analytic
    L_d less its end winding, which 2D has not): an independent check of both. 5 %: the
    slot-leakage permeance is a rectangular-slot formula for a slot with a shoe and a taper
    (measured 0.3 %); with saturating steel the same mesh gives about 40 % less, the gap the
    report explains."""
    import dataclasses

    from motor_design.fem.study import _Machine

    m, e = seed_fem
    lin = _Machine(m.mesh, dataclasses.replace(m.problem, curve=None, mu_iron=1e4), m.layout, m.turns, m.paths, m.theta_a)
    half = 0.5 * e.i_max
    psi0 = lin.solve(0)[2]
    L_d = (lin.solve(0, -half, 0.0)[2][0] - psi0[0]) / -half
    L_q = (lin.solve(0, 0.0, half)[2][1] - psi0[1]) / half
    analytic = e.L_d - e.inductance.end_winding
    assert L_d == pytest.approx(analytic, rel=0.05)
    assert L_q == pytest.approx(analytic, rel=0.05)


def test_design_motor_fem_writes_the_comparison(tmp_path, seed_spec_text):
    """`design-motor --fem` (coarse sweeps, to keep the test's time): fem.json with each
    compared quantity as {fem, analytic, rel_diff} in SI, the frame run_fem found (phase A's
    axis 60 degrees electrical behind the d axis for this layout, from the star of slots:
    coil 0 round tooth 1 at 60 degrees mechanical, 120 electrical, less the half-pitch of the
    double layer), the seed's Table 3.14 machine beside Table 3.10, the report's section and
    the figures; the torque against the current angle peaks at the q axis (an SPM) within one
    angle step."""
    import json

    import yaml

    from motor_design.cli import main

    data = yaml.safe_load(seed_spec_text)
    data["fem"] = {"no_load_positions": 12, "cogging_positions": 6, "current_angles": 7, "ripple_positions": 3,
                   "map_points": 5, "map_positions": 1, "seed_reference": True, "operating_maps": True,
                   "magnetisation": "parallel"}  # fmt: skip
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "out"
    assert main([str(spec), "-o", str(out), "-q", "--fem"]) == 0
    fem = json.loads((out / "fem.json").read_text())
    assert fem["magnetisation"] == "parallel"  # the spec's choice reaches the field solution
    for name, v in fem["compared"].items():
        assert set(v) == {"fem", "analytic", "rel_diff"}, name
        assert np.isfinite(v["fem"]) and np.isfinite(v["analytic"]), name
    assert np.degrees(fem["no_load"]["theta_a"]) == pytest.approx(-60.0, abs=0.5)
    assert fem["compared"]["torque_maxwell_vs_arkkio"]["rel_diff"] == pytest.approx(0.0, abs=0.02)
    seed = fem["seed_table_3_14"]
    assert seed["geometry"]["D_ro_mm"] == pytest.approx(72.0) and seed["geometry"]["D_so_mm"] == pytest.approx(144.0)
    assert seed["psi_m"]["seed_table_3_10"] == 0.0281 and seed["L_d"]["seed_table_3_10"] == pytest.approx(25.5e-6)
    for curve in fem["torque_angle"].values():
        beta = np.degrees(curve["beta"])
        assert abs(beta[int(np.argmax(curve["torque"]))]) <= 30.0 + 1e-9
    report = (out / "report.md").read_text()
    assert "## Finite-element check" in report and "Table 3.14 machine" in report
    for fig in ("fem_field.png", "fem_no_load.png", "fem_torque.png", "fem_flux_maps.png", "fem_envelope.png"):
        assert (out / fig).stat().st_size > 10_000 and f"]({fig})" in report
    # the operating maps of the field solution: a valid map file that says its model, beside the analytic one
    from maps.io import read_map_file
    from maps.validate import check_map_file

    assert check_map_file(out / "maps_fem.h5") == []
    fm, lin = read_map_file(out / "maps_fem.h5"), read_map_file(out / "maps.h5")
    assert fm.model == "flux_map" and lin.model == "dq_linear"
    assert fm.flux_map["psi_d"].shape == (5, 5) and "2D field solution" in fm.flux_map["source"]
    # the tables are the field solution's plus the analytic end winding (which a 2D field has not)
    L_ew = json.loads((out / "design.json").read_text())["parameters"]["inductance"]["end_winding"]
    D = np.meshgrid(fem["flux_maps"]["i_d"], fem["flux_maps"]["i_q"], indexing="ij")[0]
    np.testing.assert_allclose(fm.flux_map["psi_d"], np.array(fem["flux_maps"]["psi_d"]) + L_ew * D, rtol=1e-12)
    ops = fem["operating_maps"]["compared"]
    assert ops["peak_torque"]["analytic"] == pytest.approx(float(np.nanmax(lin.envelope["torque_max"])), rel=1e-12)
    assert ops["peak_torque"]["fem"] == pytest.approx(float(np.nanmax(fm.envelope["torque_max"])), rel=1e-12)
    # the flux-map machine's standstill torque is its tables' 1.5 p (psi_d i_q - psi_q i_d) at i_max, the
    # best angle: within the tables' own torque at (0, i_max) and the saturating machine's analytic value
    k = int(np.argmax(fm.flux_map["i_q"]))
    p = int(fm.machine["pole_pairs"])
    t_q_axis = 1.5 * p * fm.flux_map["psi_d"][-1, k] * fm.flux_map["i_q"][k]
    assert t_q_axis * (1 - 1e-9) <= ops["peak_torque"]["fem"] < ops["peak_torque"]["analytic"]
    # the base speeds lie where each map's peak envelope leaves MTPA on its own speed grid
    for name, mm in (("fem", fm), ("analytic", lin)):
        kp = int(np.argmin(np.abs(mm.current_density - mm.current_density_peak)))
        first = int(np.flatnonzero(mm.envelope["mode"][kp] != 1)[0])
        assert mm.envelope_speed[first - 1] <= ops["base_speed"][name] <= mm.envelope_speed[first], name
    assert "Operating maps from the field solution" in report


def test_a_solve_that_does_not_converge_is_no_result(seed_fem):
    """Newton stopped before it converges (one iteration of a saturated machine) raises,
    naming the position, rather than handing back a field that is not a solution."""
    m, e = seed_fem
    with pytest.raises(RuntimeError, match="did not converge at rotor position 3"):
        solve(m.mesh, m.problem, position=3, max_iter=1)


def test_fem_settings_the_machine_cannot_take_are_one_line_exit_2(tmp_path, capsys):
    """The 12-slot/10-pole machine's 180-degree sector holds 2.5 electrical periods: 25
    no-load positions per period do not fall on whole interface steps. `design-motor --fem`
    says so in one line naming the section, exit 2, and writes nothing; --fem on a machine
    given by its parameters (no cross-section) likewise."""
    import yaml

    from motor_design.cli import main

    data = yaml.safe_load((EXAMPLES / "p4_400V_12s10p.yaml").read_text())
    data["fem"] = {"no_load_positions": 25}
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(data, sort_keys=False).replace("from: vehicle/", f"from: {EXAMPLES}/vehicle/"))
    out = tmp_path / "out"
    capsys.readouterr()
    assert main([str(spec), "-o", str(out), "-q", "--fem"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fem: 25 rotor positions" in err[0], err
    assert not out.exists()
    assert main([str(EXAMPLES / "seed_table_3_10.yaml"), "-o", str(out), "-q", "--fem"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--fem:" in err[0] and "machine:" in err[0], err
    assert not out.exists()
    # operating maps from tables too small for bicubic splines: refused when the spec is read
    data["fem"] = {"operating_maps": True, "map_points": 3}
    spec.write_text(yaml.safe_dump(data, sort_keys=False).replace("from: vehicle/", f"from: {EXAMPLES}/vehicle/"))
    assert main([str(spec), "-o", str(out), "-q", "--fem"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fem" in err[0] and "map_points = 3 with operating_maps" in err[0], err
    assert not out.exists()


def test_parallel_magnetisation_turns_with_the_rotor(seed_fem, seed_design):
    """fem.magnetisation: parallel gives each magnet one remanence direction, its centre line,
    turned with the rotor (radial: the radius at each element); both of the same magnitude B_r,
    so the no-load flux linkage differs (a few tenths of a percent to a few percent for this
    81-degree arc) and the spec's choice reaches the field solution."""
    import dataclasses

    from motor_design.fem.magnetostatics import _remanence, rotor_points
    from motor_design.fem.study import _Machine

    m, e = seed_fem
    par = dataclasses.replace(m.problem, magnetisation="parallel")
    mesh, g = m.mesh, seed_design.geometry
    for position in (0, 7):
        p = rotor_points(mesh, position)  # the rotor turned, as the solve does
        Br_r, Br_p = _remanence(mesh, m.problem, p, position), _remanence(mesh, par, p, position)
        for i, (kind, j) in enumerate(mesh.regions):
            if kind != "magnet":
                continue
            el = mesh.region == i
            np.testing.assert_allclose(np.hypot(*Br_p[:, el]), m.problem.b_rem, rtol=1e-12)
            np.testing.assert_allclose(np.hypot(*Br_r[:, el]), m.problem.b_rem, rtol=1e-12)
            ang = np.arctan2(Br_p[1, el], Br_p[0, el])
            centre = j * g.theta_p + position * mesh.band_step
            s = 1.0 if j % 2 == 0 else -1.0
            np.testing.assert_allclose(np.cos(ang - centre), s, atol=1e-12)  # one direction: the centre line
            spread = np.ptp(np.unwrap(np.arctan2(Br_r[1, el], Br_r[0, el])))
            assert spread > 0.1  # radial: the direction sweeps the (sector's part of the) arc, 0.7 rad here
    m_par = _Machine(mesh, par, m.layout, m.turns, m.paths, m.theta_a)
    psi_r, psi_p = m.point(0, 0.0, 0.0)[1][0], m_par.point(0, 0.0, 0.0)[1][0]
    assert psi_p != pytest.approx(psi_r, rel=1e-3) and psi_p == pytest.approx(psi_r, rel=0.1)
