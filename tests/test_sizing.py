"""Hanselman sizing (seed 3.4) against Table 3.8, closed forms and its own definitions."""

from dataclasses import replace

import numpy as np
import pytest

from motor_design.magnetic_circuit import air_gap_flux_density, carter_coefficient, magnet_leakage_factor
from motor_design.sizing import DesignError, machine_geometry, size_rotor, sizing_inputs_from_spec


@pytest.fixture(scope="module")
def inputs(seed_spec):
    return sizing_inputs_from_spec(seed_spec.motor)


def test_table_3_8_rotor_diameter(inputs):
    """Table 3.7 parameters, 90 Nm at 20 A/mm^2 rms and L = 200 mm: the seed's Hanselman
    procedure gave D_ro = 82 mm (Table 3.8). We get 74.2 mm, 9.5 % smaller, with the
    shoe-depth fraction 0.1 that reproduces the final machine's current (779 A rms, see
    test_parameters). The gap is the seed's missing alpha_sd and its eq 3.53:

    * alpha_sd is blank in Table 3.7 and the result hinges on it (the 6-slot teeth are
      24 mm wide, so the shoe takes alpha_sd x 24 mm of slot depth): 82 mm lies between
      alpha_sd = 0.1 and 0.5, asserted below;
    * eq 3.53 gives k_p = 0 for N_spp = 1/2, so the seed's winding factor is unknown; we use
      the layout's 0.866.
    """
    g = size_rotor(inputs, 90.0)
    assert g.L == pytest.approx(0.200)
    assert 2 * g.R_ro == pytest.approx(0.082, rel=0.10)
    assert 2 * g.R_so == pytest.approx(0.164, rel=0.10)
    d_ro = [2 * size_rotor(replace(inputs, shoe_depth_fraction=a), 90.0).R_ro for a in (0.1, 0.5)]
    assert d_ro[0] < 0.082 < d_ro[1]


def test_root_found_torque_and_iron_at_b_max(inputs):
    """The root is the target to 1e-9, and by construction of eqs 3.46-3.47 the teeth and
    back iron run at exactly B_max."""
    g = size_rotor(inputs, 90.0)
    assert g.torque == pytest.approx(90.0, rel=1e-9)
    assert g.B_tooth == pytest.approx(1.6, rel=1e-12)
    assert g.B_back_iron == pytest.approx(1.6, rel=1e-12)
    assert g.R_si == pytest.approx(g.R_ro + g.g, rel=1e-15)  # eq 3.38 corrected
    assert g.tau_s == pytest.approx(g.R_si * 2 * np.pi / 6, rel=1e-15)  # eq 3.39 corrected
    assert g.R_ro / g.R_so == pytest.approx(0.5)
    # eq 3.44 against the slot as drawn: dimensions close up
    assert g.R_sb - g.R_si == pytest.approx(g.d_1 + g.d_2 + g.d_3, rel=1e-12)
    assert g.R_so - g.R_sb == pytest.approx(g.w_bi, rel=1e-12)


def test_torque_equation_by_hand(inputs):
    """Eq 3.52 for the seed machine: T = 3/2 N_m k_w B_g L N_spp sqrt(2) J k_cp A_s R_ro;
    with N_m = 4 and N_spp = 1/2 that is 3 k_w B_g L I_s R_ro."""
    g = machine_geometry(inputs, 0.036)
    I_s = np.sqrt(2) * 20e6 * 0.4 * g.A_s
    assert g.torque == pytest.approx(3 * np.sqrt(3) / 2 * g.B_g * 0.2 * I_s * 0.036, rel=1e-12)


def test_air_gap_flux_density_closed_forms():
    """Eq 3.35 limits: with k_c = k_ml = 1 it is C_phi B_r / (1 + mu_r / P_c); an infinitely
    long magnet gives C_phi B_r; alpha_m -> 1 gives C_phi = 1."""
    B, Pc = air_gap_flux_density(1.25, 1.05, 2.5e-3, 0.5e-3, 0.9, 1.0, 1.0)
    c_phi = 2 * 0.9 / 1.9
    assert Pc == pytest.approx(2.5e-3 / (0.5e-3 * c_phi))
    assert B == pytest.approx(c_phi * 1.25 / (1 + 1.05 / Pc), rel=1e-14)
    B_inf, _ = air_gap_flux_density(1.25, 1.05, 1e6, 0.5e-3, 0.9, 1.0, 1.0)
    assert B_inf == pytest.approx(c_phi * 1.25, rel=1e-9)


def test_carter_and_leakage_limits():
    """k_c -> 1 for a closed slot, grows with the opening; k_ml -> 1 for a thin magnet."""
    assert carter_coefficient(0.04, 1e-9, 0.5e-3) == pytest.approx(1.0, abs=1e-9)
    k = [carter_coefficient(0.04, w, 0.5e-3) for w in (1e-3, 2e-3, 4e-3, 8e-3)]
    assert np.all(np.diff(k) > 0) and k[0] > 1
    assert magnet_leakage_factor(1e-12, 1.05, 0.9, 0.06, 0.5e-3) == pytest.approx(1.0, abs=1e-9)


def test_length_to_diameter_and_shear_stress_modes(inputs):
    g = size_rotor(replace(inputs, stack_length=None, length_to_diameter=2.5), 90.0)
    assert g.L == pytest.approx(2.5 * 2 * g.R_ro, rel=1e-12) and g.torque == pytest.approx(90.0, rel=1e-9)
    g = size_rotor(replace(inputs, stack_length=None, shear_stress=30e3), 90.0)
    assert g.shear_stress == pytest.approx(30e3, rel=1e-9)  # eq 3.15 holds at the root
    assert g.torque == pytest.approx(90.0, rel=1e-9)


def test_unreachable_torque_is_a_design_error(inputs):
    """A 200 mm stack cannot give 10^9 N m with any rotor up to 1 m in radius."""
    with pytest.raises(DesignError, match="design_torque_Nm = 1e\\+09"):
        size_rotor(inputs, 1e9)


def test_slot_that_closes_is_a_design_error(inputs):
    with pytest.raises(DesignError, match="leaves no slot"):
        machine_geometry(replace(inputs, shoe_depth_fraction=0.99), 0.02)
