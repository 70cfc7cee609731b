"""Longitudinal relations (vehicle.longitudinal): load transfer, adhesion, road load, brakes."""

import numpy as np
import pytest

from vehicle.longitudinal import CHASSIS_C_SUV, G, adhesion_limits, axle_loads, brake_torques, road_load

C = CHASSIS_C_SUV


def test_axle_loads_sum_and_transfer():
    """F_zf + F_zr = M g for any acceleration; the transfer is M a h / l (eqs 2.7, 2.14)."""
    a = np.linspace(-8, 4, 25)
    f, r = axle_loads(C, a)
    np.testing.assert_allclose(f + r, C.mass * G, rtol=1e-12)
    np.testing.assert_allclose(r - axle_loads(C, 0.0)[1], C.mass * a * C.cg_height / C.wheelbase, rtol=1e-12, atol=1e-9)
    assert axle_loads(C, 0.0)[0] / (C.mass * G) == pytest.approx(0.60, rel=1e-3)


def test_rear_adhesion_shrinks_when_braking():
    """Braking at 0.8 g unloads the rear axle: the P4 machine's regenerative force is bounded
    by mu F_zr, which falls with the deceleration (the seed's chapter 5 concern)."""
    f0, r0 = adhesion_limits(C, 0.0)
    f1, r1 = adhesion_limits(C, -0.8 * G)
    assert r1 < r0 and f1 > f0
    assert r1 == pytest.approx(C.friction * C.mass * G / C.wheelbase * (C.cg_to_front - 0.8 * C.cg_height), rel=1e-12)
    assert np.all(np.asarray(adhesion_limits(C, -20 * G)) >= 0)


def test_road_load_and_grade():
    assert road_load(C, 0.0) == 0.0
    v = 130 / 3.6
    assert road_load(C, v) == pytest.approx(C.f0 + C.f2 * v**2)
    # on 15 % at rest only the grade force acts; moving, rolling scales with cos(alpha)
    alpha = np.arctan(0.15)
    assert road_load(C, 0.0, 0.15) == pytest.approx(C.mass * G * np.sin(alpha))
    assert road_load(C, 1.0, 0.15) == pytest.approx(C.f0 * np.cos(alpha) + C.f2 + C.mass * G * np.sin(alpha))


def test_brake_split():
    f, r = brake_torques(C, np.array([0.0, 10.0, -5.0]))
    np.testing.assert_allclose(f + r, [0.0, 400.0, 0.0])
    assert r[1] / (f[1] + r[1]) == pytest.approx(C.brake_split_rear)
