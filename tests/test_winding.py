"""Star-of-slots layout and winding factors against closed forms and published values."""

from math import gcd

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motor_design.winding import WindingError, winding_layout


def test_6_slots_4_poles_is_0866():
    """The seed's machine: 120 electrical degrees per slot, tooth coils, k_w1 = sqrt(3)/2
    (seed-guide erratum 3; eq 3.53 would give 0)."""
    w = winding_layout(6, 4)
    assert w.coil_pitch == 1
    assert float(w.winding_factor()) == pytest.approx(np.sqrt(3) / 2, rel=1e-12)


# Fractional-slot tooth-coil windings: published fundamental winding factors, e.g. the
# tables of F. Magnussen, C. Sadarangani, "Winding factors and Joule losses of permanent
# magnet machines with concentrated windings", IEMDC 2003 (4 digits).
@pytest.mark.parametrize(
    "slots, poles, kw",
    [(12, 10, 0.933), (9, 8, 0.945), (12, 8, 0.866), (9, 6, 0.866), (12, 14, 0.933), (18, 16, 0.945), (24, 22, 0.949)],
)
def test_tooth_coil_winding_factors(slots, poles, kw):
    assert float(winding_layout(slots, poles).winding_factor()) == pytest.approx(kw, abs=6e-4)


@pytest.mark.parametrize("q", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("chording", [0, 1])
def test_distributed_windings_match_distribution_and_pitch_factors(q, chording):
    """Integral-slot windings: k_w = k_d k_p with k_d = sin(q g/2) / (q sin(g/2)),
    g = 2 pi p / N_s, and k_p = sin(y pi / (2 tau)) for a coil pitch y of a pole pitch tau
    (slots). A closed form independent of the star of slots."""
    p = 2
    slots = 2 * p * 3 * q
    tau = slots // (2 * p)
    y = tau - chording
    w = winding_layout(slots, 2 * p, coil_pitch=y)
    g = 2 * np.pi * p / slots
    kd = np.sin(q * g / 2) / (q * np.sin(g / 2))
    kp = np.sin(y / tau * np.pi / 2)
    assert float(w.winding_factor()) == pytest.approx(kd * kp, rel=1e-12)


@pytest.mark.parametrize(
    "slots, poles",
    [(6, 6), (8, 6), (9, 9), (6, 2 * 3 * 1), (10, 8), (3, 6), (12, 12), (7, 4)],
)
def test_unbalanced_combinations_are_rejected(slots, poles):
    with pytest.raises(WindingError, match=f"slots = {slots}|poles = {poles}"):
        winding_layout(slots, poles)


def test_odd_poles_rejected():
    with pytest.raises(WindingError, match="even"):
        winding_layout(6, 5)


@settings(max_examples=200, deadline=None)
@given(st.integers(3, 60), st.integers(1, 30))
def test_every_accepted_layout_is_balanced(slots, pole_pairs):
    """Property: with the default coil pitch a layout is accepted exactly when slots is a
    multiple of 3 gcd(slots, p); then each phase has slots/3 coils and the phase EMFs are
    equal and 120 electrical degrees apart."""
    rule = slots % (3 * gcd(slots, pole_pairs)) == 0
    try:
        w = winding_layout(slots, 2 * pole_pairs)
    except WindingError:
        assert not rule
        return
    assert rule
    assert np.all(np.bincount(w.coil_phase, minlength=3) == slots // 3)
    e = w.phase_emf_phasors()
    np.testing.assert_allclose(np.abs(e), np.abs(e[0]), rtol=1e-9)
    np.testing.assert_allclose(e[1] / e[0], np.exp(-2j * np.pi / 3), atol=1e-9)
    np.testing.assert_allclose(e[2] / e[0], np.exp(2j * np.pi / 3), atol=1e-9)
    assert 0 < float(w.winding_factor()) <= 1 + 1e-12


def test_winding_function_inductance_matches_fourier_series():
    """L_aa - L_ab from the winding functions (step integral) against the same quantity
    summed over the space harmonics of the conductor distribution, an independent route:
    int N_i N_j dtheta = 2 pi sum_{n>=1} 2 Re(C_i(n) conj C_j(n)) / n^2 / (2 pi)^2 with
    C(n) = sum_k c_k exp(-j n theta_k). The series converges as 1/n, so 200,000 harmonics
    leave about 1e-5 relative."""
    for slots, poles in [(6, 4), (12, 10), (36, 4)]:
        w = winding_layout(slots, poles)
        W = w.winding_function()
        step = (2 * np.pi / slots) * (W.T @ W)
        theta = 2 * np.pi * np.arange(slots) / slots
        c = w.slot_conductors()
        n = np.arange(1, 200_001)
        C = np.exp(-1j * np.outer(n, theta)) @ c  # (n, phases)
        four = 2 * np.pi * 2 * np.einsum("n,ni,nj->ij", 1 / n**2, C, C.conj()).real / (2 * np.pi) ** 2
        assert step[0, 0] - step[0, 1] == pytest.approx(four[0, 0] - four[0, 1], rel=2e-5)


def test_harmonic_leakage_of_6_slots_4_poles():
    """For 6/4 every non-triplen harmonic k t (t = 2) has the same winding factor, so
    L_gap / L_fundamental = sum over k not divisible by 3 of 1/k^2 = (pi^2/6)(8/9)."""
    w = winding_layout(6, 4)
    W = w.winding_function()
    M = (2 * np.pi / 6) * (W.T @ W)
    L_gap = M[0, 0] - M[0, 1]
    N_ph, p, kw = w.coils_per_phase, 2, float(w.winding_factor())
    L_1 = 1.5 * (2 / np.pi) * 2 * (kw * N_ph) ** 2 / p**2  # same units: mu_0 R L / g_e = 1, D = 2
    assert L_gap / L_1 == pytest.approx(np.pi**2 / 6 * 8 / 9, rel=1e-12)


@pytest.mark.parametrize("slots, poles, kw", [(9, 16, 0.3284), (12, 22, 0.25), (24, 46, 0.125)])
def test_regression_winding_factor_with_cancelling_coil_sides(slots, poles, kw):
    """Regression: the factor was divided by the net conductors of the phase, so where two
    coil sides of one phase cancel in a slot it came out too high (9s/16p gave 0.492). It
    is divided by the number of coil sides: the coil-by-coil phasor sum |sum s_k E_k| /
    (2 n_coils), computed here independently."""
    w = winding_layout(slots, poles)
    p = poles // 2
    theta = 2 * np.pi * np.arange(slots) / slots
    coil = np.exp(-1j * p * theta) - np.exp(-1j * p * np.roll(theta, -w.coil_pitch))
    a = w.coil_phase == 0
    expect = np.abs((w.coil_sign[a] * coil[a]).sum()) / (2 * a.sum())
    assert float(w.winding_factor()) == pytest.approx(expect, rel=1e-12)
    assert float(w.winding_factor()) == pytest.approx(kw, abs=6e-4)
