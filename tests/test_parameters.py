"""Electrical parameters (seed 3.5.3) against Tables 3.10 and 3.14 and exact identities."""

import numpy as np
import pytest

from motor_design import seed_reference as seed
from motor_design.geometry import build_meshes
from motor_design.parameters import (
    base_speed,
    current_limit,
    electrical_parameters,
    inductance_parts,
    magnet_flux_linkage,
    optimise_magnet_length,
    phase_resistance,
    voltage_at,
)
from motor_design.sizing import machine_geometry, sizing_inputs_from_spec
from motor_design.spec import phase_voltage_peak

RPM = np.pi / 30


@pytest.fixture(scope="module")
def table_3_14(seed_spec):
    """The seed's final machine: D_so 144 mm, D_ro 72 mm, L 200 mm, the Table 3.7
    parameters, magnet lengthened for eq 3.88 as the seed does."""
    inp = sizing_inputs_from_spec(seed_spec.motor)
    g0 = machine_geometry(inp, 0.036)
    inp, g = optimise_magnet_length(inp, g0, inp.layout)
    return inp, g0, g


def _params(spec, inp, g, turns):
    m = spec.motor
    return electrical_parameters(
        g, inp.layout, turns, m.conductor_material(), inp.magnet.recoil_permeability,
        m.current_density_peak, m.current_density_continuous, spec.supply.phase_voltage_peak,
        20.0, 4244 * RPM,
    )  # fmt: skip


def test_phase_resistance_of_table_3_14(seed_spec, table_3_14):
    """R_ph = 0.87 mOhm with N = 2 (Table 3.14). We get 0.894 mOhm at 20 degC (+2.7 %);
    the seed states no temperature; the 15 % bound covers the end-turn model (a half circle
    around the tooth, 57 mm per end, where the seed's figure is not given)."""
    inp, _, g = table_3_14
    e = _params(seed_spec, inp, g, 2)
    assert e.R_s == pytest.approx(seed.TABLE_3_14["R_ph"], rel=0.15)


def test_current_of_table_3_14(seed_spec, table_3_14):
    """779 A rms at 20 A/mm^2 and 251 A rms continuous (Table 3.14): the slot area of the
    calibrated alpha_sd gives 791 A and 237 A at 6 A/mm^2 (the seed's 251 A corresponds to
    6.4 A/mm^2). 3 % and 7 % bounds: what alpha_sd = 0.1 reproduces."""
    inp, _, g = table_3_14
    e = _params(seed_spec, inp, g, 2)
    assert e.i_max / np.sqrt(2) == pytest.approx(779.0, rel=0.03)
    assert e.i_cont / np.sqrt(2) == pytest.approx(251.0, rel=0.07)


def test_flux_linkage_and_inductance_against_table_3_10(seed_spec, table_3_14):
    """Table 3.10 (COMSOL, converted to amplitude-invariant: L' = 3/2 L): psi_m 28.1 mWb,
    L_d = L_q = 25.5 uH. The analytical values are 17 % (psi_m) and 16 % (L) higher: the
    linear magnetic circuit ignores the saturation of 1.7 T teeth that the FEM model sees,
    and the end winding is outside a 2D FEM model. 20 % bounds them; the ratio of the two,
    which sets the field-weakening behaviour, is i_max by construction in both."""
    inp, _, g = table_3_14
    e = _params(seed_spec, inp, g, 2)
    assert e.psi_m == pytest.approx(seed.TABLE_3_10["psi_m"], rel=0.20)
    assert e.L_d == pytest.approx(seed.TABLE_3_10["L_d"], rel=0.20)
    assert e.L_d == e.L_q  # SPM


def test_magnet_length_optimum_eq_3_88(seed_spec, table_3_14):
    """psi_m / L_d = i_max after the magnet is lengthened, for any N."""
    inp, g0, g = table_3_14
    assert g.l_m > g0.l_m
    assert g.A_s == g0.A_s and g.w_tb == g0.w_tb  # the stator is kept (seed Fig 3.21)
    for n in (1, 2, 5):
        e = _params(seed_spec, inp, g, n)
        assert e.characteristic_current == pytest.approx(e.i_max, rel=1e-9)


def test_seed_base_speed_from_table_3_10():
    """An independent check of the voltage limit: the seed's own Table 3.10 machine with
    i_max = sqrt(2) 779 A and the seed's voltage, (48/2)/sqrt(3/2) = 19.6 V peak, reaches the
    limit at 2350 rpm (Table 3.14 'base speed at transient mode') when R_s is neglected as
    in the seed's eq 3.73 (1 %: the seed rounds). With its 0.87 mOhm (eq 3.71) the base speed
    is 3.4 % lower: the resistive drop is 1 V of 19.6 V."""
    args = (2, seed.PEAK_CURRENT_TRANSIENT, phase_voltage_peak(48, "seed"))
    L, psi = seed.TABLE_3_10["L_q"], seed.TABLE_3_10["psi_m"]
    assert base_speed(*args, 0.0, L, psi) / RPM == pytest.approx(2350, rel=0.01)
    assert base_speed(*args, 0.87e-3, L, psi) / RPM == pytest.approx(2272, rel=1e-3)


def test_base_speed_is_on_the_voltage_limit():
    for R in (0.0, 1e-3, 0.05):
        w = base_speed(3, 150.0, 200.0, R, 3e-4, 0.08)
        assert voltage_at(3 * w, 0.0, 150.0, R, 3e-4, 3e-4, 0.08) == pytest.approx(200.0, rel=1e-12)


def test_turns_scale_every_voltage_term_linearly(seed_spec, table_3_14):
    """psi ~ N, L ~ N^2, R ~ N^2, i_max ~ 1/N: the voltage at (0, i_max) is N times that of
    one turn, so N_exact puts the base speed exactly on target and integer N moves it by
    N_exact / N."""
    inp, _, g = table_3_14
    one = _params(seed_spec, inp, g, 1)
    for n in (2, 3, 7):
        e = _params(seed_spec, inp, g, n)
        v1 = voltage_at(2 * 3000 * RPM, 0.0, one.i_max, one.R_s, one.L_d, one.L_q, one.psi_m)
        vn = voltage_at(2 * 3000 * RPM, 0.0, e.i_max, e.R_s, e.L_d, e.L_q, e.psi_m)
        assert vn == pytest.approx(n * v1, rel=1e-12)
    v = voltage_at(2 * 4244 * RPM, 0.0, one.i_max / one.turns_exact, one.R_s * one.turns_exact**2,
                   one.L_d * one.turns_exact**2, one.L_q * one.turns_exact**2, one.psi_m * one.turns_exact)  # fmt: skip
    assert v == pytest.approx(seed_spec.supply.phase_voltage_peak, rel=1e-12)


def test_resistance_agrees_with_the_copper_of_the_mesh(seed_spec, table_3_14):
    """R = rho l^2 / V for a conductor of length l and volume V: the phase's copper volume
    from the trimesh coils (a third of the coils, times k_cp) and the turn length 2 (L +
    l_et) give an independent R. Within 5 %: eq 3.44 overstates the drawn slot by 2.5 %
    (parallel-tooth approximation) and the end turns are drawn with the coil-side width at
    mid-slot."""
    inp, _, g = table_3_14
    m = seed_spec.motor
    e = _params(seed_spec, inp, g, 2)
    mesh = build_meshes(g, inp.magnet, m.steel_material(), m.conductor_material())
    v_cu = mesh.meshes["coils"].volume * g.packing_factor / 3
    length = e.turns_series * 2 * (g.L + e.end_turn_length)
    assert m.conductor_material().resistivity(20.0) * length**2 / v_cu == pytest.approx(e.R_s, rel=0.05)


def test_inductance_parts_scale_and_are_positive(seed_spec, table_3_14):
    inp, _, g = table_3_14
    a = inductance_parts(g, inp.layout, 1, 1.05)
    b = inductance_parts(g, inp.layout, 3, 1.05)
    for name in ("air_gap_fundamental", "air_gap_harmonic", "slot", "end_winding"):
        assert getattr(a, name) > 0
        assert getattr(b, name) == pytest.approx(9 * getattr(a, name), rel=1e-12)
    # 6 slots / 4 poles: harmonic leakage is (pi^2/6)(8/9) - 1 of the fundamental
    assert a.air_gap_harmonic / a.air_gap_fundamental == pytest.approx(np.pi**2 / 6 * 8 / 9 - 1, rel=1e-12)


def test_resistance_temperature_and_current_limit(seed_spec, table_3_14):
    inp, _, g = table_3_14
    cu = seed_spec.motor.conductor_material()
    r20 = phase_resistance(g, inp.layout, 2, cu, 20.0)
    r120 = phase_resistance(g, inp.layout, 2, cu, 120.0)
    assert r120 / r20 == pytest.approx(1 + 0.00393 * 100, rel=1e-12)
    assert current_limit(g, 2, 20e6) * 2 * 2 == pytest.approx(np.sqrt(2) * 20e6 * 0.4 * g.A_s, rel=1e-12)
    assert magnet_flux_linkage(g, 4) == pytest.approx(2 * magnet_flux_linkage(g, 2), rel=1e-12)


def test_turns_and_parallel_paths_rule():
    """N / a is the largest ratio not above n_exact, a dividing gcd(slots, p) (2 for 6/4)."""
    from motor_design.parameters import turns_for_base_speed
    from motor_design.winding import winding_layout

    w64, w1210 = winding_layout(6, 4), winding_layout(12, 10)
    assert turns_for_base_speed(0.892, w64) == (1, 2)
    assert turns_for_base_speed(2.7, w64) == (5, 2)
    assert turns_for_base_speed(3.0, w64) == (3, 1)
    assert turns_for_base_speed(6.637, w1210) == (6, 1)  # gcd(12, 5) = 1: one path only
    assert turns_for_base_speed(0.3, w64) == (1, 2)  # cannot reach: the most paths, flagged by the pipeline


def test_parallel_paths_scale_like_fewer_turns(seed_spec, table_3_14):
    """N = 2 on a = 2 paths is electrically N = 1 on one path."""
    inp, _, g = table_3_14
    a = _params(seed_spec, inp, g, 1)
    m = seed_spec.motor
    b = electrical_parameters(
        g, inp.layout, 2, m.conductor_material(), inp.magnet.recoil_permeability, m.current_density_peak,
        m.current_density_continuous, seed_spec.supply.phase_voltage_peak, 20.0, 4244 * RPM, parallel_paths=2,
    )  # fmt: skip
    for name in ("psi_m", "L_d", "R_s", "i_max", "base_speed", "turns_series"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-12)


@pytest.mark.parametrize("ratio, beta", [(1.0, 0.141), (1.5, 0.196), (2.0, 0.229), (3.0, 0.263), (4.0, 0.281), (5.0, 0.291), (10.0, 0.312)])
def test_rectangle_factor_is_the_torsion_constant_ratio(ratio, beta):
    """The eddy stream function of a rectangular magnet piece in a uniform normal field is
    Prandtl's torsion function, so its loss over the infinite strip's is the torsion constant
    beta a^3 c over a^3 c / 3. beta from Timoshenko and Goodier, Theory of Elasticity (1951),
    table of the torsion of rectangular bars (three digits: tolerance 0.002 / beta)."""
    from motor_design.parameters import rectangle_factor

    assert rectangle_factor(ratio) == pytest.approx(3 * beta, abs=3 * 0.0006)
    with pytest.raises(ValueError, match="long side"):
        rectangle_factor(0.5)


@pytest.fixture(scope="module")
def seed_winding(seed_result):
    w = seed_result.stage_results["winding"]
    return w.geometry, w.layout, w.parameters, w.inputs.magnet


def test_cutting_the_magnets_divides_the_loss_as_the_piece_formula_says(seed_winding):
    """At low speed (piece much narrower than the skin depth: F = 1) halving every piece's width
    divides each harmonic's loss by 4 times the ratio of the rectangle factors, while no
    harmonic's half wavelength is narrower than the pieces; cutting along the stack changes only
    the factor. Checked on the seed machine's winding at 100 rad/s against the formula's
    scaling, not its code: a uniform 1/n^2 below both limits."""
    from motor_design.parameters import magnet_eddy_loss, rectangle_factor

    g, layout, e, mag = seed_winding
    args = (g, layout, e.turns_series, mag.resistivity, mag.recoil_permeability, 100.0, 300.0)
    b = g.alpha_m * g.theta_p * g.R_ro
    n_c = 8  # b / 8 = 6.5 mm, below the half wavelength pi R / nu of every harmonic up to nu = 17
    kept = 30 * layout.pole_pairs  # the harmonics summed; those narrower than b/16 fall back to their own width
    one = magnet_eddy_loss(*args, harmonics=kept // layout.pole_pairs, segments_circumferential=n_c)
    two = magnet_eddy_loss(*args, harmonics=kept // layout.pole_pairs, segments_circumferential=2 * n_c)
    # ratio of the low harmonics' part: (1/4) k(L / (b/2n)) / k(L / (b/n)); the high harmonics'
    # (half wavelength below b/2n) do not change, so the total falls between 1/4 and 1
    low = 0.25 * rectangle_factor(g.L / (b / (2 * n_c))) / rectangle_factor(g.L / (b / n_c))
    assert low * 0.999 < float(two / one) < 1.0
    # along the stack: pieces 10 mm long and b / 8 wide, the factor of that aspect ratio alone
    # on the harmonics wide enough (all of them for the first few orders)
    base = magnet_eddy_loss(*args, harmonics=2, segments_circumferential=n_c)
    cut = magnet_eddy_loss(*args, harmonics=2, segments_circumferential=n_c, segments_axial=20)
    a, l = b / n_c, g.L / 20
    expect = rectangle_factor(max(a, l) / min(a, l)) * min(a, l) ** 2 / (a**2 * rectangle_factor(g.L / a))
    assert float(cut / base) == pytest.approx(expect, rel=1e-9)
