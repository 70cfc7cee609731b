"""Longitudinal vehicle relations of seed 2.2 (eqs 2.7-2.14), vectorised.

Pure functions over arrays, to be composed by the forward model: road load with grade,
axle loads with longitudinal load transfer, the adhesion limits of the front and rear
axles, and the friction-brake split.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CHASSIS_C_SUV", "Chassis", "G", "adhesion_limits", "axle_loads", "brake_torques", "road_load"]

G = 9.80665  # m/s^2


@dataclass(frozen=True)
class Chassis:
    """The stand-in C-segment SUV (seed chapter 2; values are assumptions, stated).

    Mass and road load as in ``examples/seed_48V.yaml`` (calibrated to seed Table 3.4);
    wheelbase 2.64 m, centre of gravity 0.60 m high and 1.06 m behind the front axle (60 %
    of the static load on the front axle, typical of a front-engined C-SUV); tyre-road
    friction 1.0 (dry asphalt).
    """

    mass: float = 1600.0  # kg
    f0: float = 250.0  # N
    f1: float = 0.0  # N/(m/s)
    f2: float = 0.65  # N/(m/s)^2
    wheelbase: float = 2.64  # m, l
    cg_to_front: float = 1.056  # m, a (so b = l - a = 1.584 m carries 60 % on the front axle)
    cg_height: float = 0.60  # m, h
    friction: float = 1.0  # mu
    rolling_radius: float = 0.300  # m
    brake_gain: float = 40.0  # N m per bar of brake pressure, K_p (assumed)
    brake_split_rear: float = 0.3  # K_sr: share of the friction-brake torque on the rear axle (assumed)

    @property
    def cg_to_rear(self) -> float:
        return self.wheelbase - self.cg_to_front


CHASSIS_C_SUV = Chassis()


def road_load(ch: Chassis, speed, grade=0.0):
    """Resistance [N]: coast-down f0 + f1 V + f2 V^2 (seed eq 2.9, f0 in newtons, erratum
    8) with f0 taken as rolling resistance scaled by cos(alpha), plus M g sin(alpha) on a
    grade tan(alpha); zero coast-down force at rest."""
    v = np.asarray(speed, dtype=float)
    alpha = np.arctan(np.asarray(grade, dtype=float))
    coast = np.where(v > 0, ch.f0 * np.cos(alpha) + ch.f1 * v + ch.f2 * v**2, 0.0)
    return coast + ch.mass * G * np.sin(alpha)


def axle_loads(ch: Chassis, acceleration):
    """Front and rear vertical loads [N] with load transfer M a_x h / l (seed eqs 2.7, 2.14)."""
    a = np.asarray(acceleration, dtype=float)
    m_g = ch.mass * G
    front = m_g / ch.wheelbase * (ch.cg_to_rear - a * ch.cg_height / G)
    rear = m_g / ch.wheelbase * (ch.cg_to_front + a * ch.cg_height / G)
    return front, rear


def adhesion_limits(ch: Chassis, acceleration):
    """Largest longitudinal tyre forces [N] of the front and rear axles, mu F_z (seed eqs
    2.7 and 2.14); braking (a < 0) loads the front and unloads the rear."""
    front, rear = axle_loads(ch, acceleration)
    return ch.friction * np.maximum(front, 0.0), ch.friction * np.maximum(rear, 0.0)


def brake_torques(ch: Chassis, pressure):
    """Friction-brake torques [N m] at the front and rear axles for a brake pressure [bar]:
    K_p beta_p split by K_sr (seed 2.2.4)."""
    total = ch.brake_gain * np.maximum(np.asarray(pressure, dtype=float), 0.0)
    return total * (1 - ch.brake_split_rear), total * ch.brake_split_rear
