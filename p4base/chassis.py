"""The chassis: one type for the car, and its longitudinal relations (seed 2.2, 3.2).

:class:`Chassis` is the car both sides see: the design spec's ``vehicle:`` section (through
``motor_design.spec.VehicleSpec``, which adds what the motor sizing assumes) and the vehicle
spec's ``chassis:`` section. Keys carry their units; the object holds SI values.

The relations are written once, as functions of plain numbers: each takes scalars or numpy
arrays (branch-free arithmetic, numpy ufuncs), and the compiled vehicle kernel compiles
these same functions (``numba.extending.register_jitable``: plain Python when called
from Python, compiled inline when called from numba code), so the requirements, the
studies and the time-step loop share one definition:

* :func:`road_load`: coast-down resistance f0 cos(alpha) + f1 V + f2 V^2 (seed eq 2.9, f0 in
  newtons, seed-guide erratum 8), zero at rest;
* :func:`grade_force`: M g sin(alpha);
* :func:`reflected_inertia` and :func:`equivalent_mass`: rotating inertias seen at the
  wheels (seed eq 3.8);
* :func:`axle_loads` and :func:`adhesion_limits`: static loads with the longitudinal load
  transfer M a h / l, and mu F_z of each axle (seed eqs 2.7, 2.14);
* :func:`brake_torques`: friction-brake torque K_p beta_p split by K_sr (seed 2.2.4).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable
from pydantic import Field, model_validator

from .specio import SpecModel
from .units import G

__all__ = [
    "Chassis", "adhesion_limits", "axle_loads", "brake_torques", "equivalent_mass", "grade_force",
    "reflected_inertia", "road_load",
]  # fmt: skip


# ---------------------------------------------------------------- relations (scalars or arrays)
@register_jitable
def road_load(speed, f0, f1, f2, alpha=0.0):
    """Coast-down resistance [N] at ``speed`` [m/s] on a slope of angle ``alpha`` [rad]:
    f0 cos(alpha) + f1 V + f2 V^2 (seed eq 2.9; f0 taken as rolling resistance), zero at
    rest. The grade force is :func:`grade_force`, booked apart."""
    return (speed > 0.0) * (f0 * np.cos(alpha) + f1 * speed + f2 * speed * speed)


@register_jitable
def grade_force(mass, alpha):
    """Weight component along a slope of angle ``alpha`` [rad], M g sin(alpha) [N]."""
    return mass * G * np.sin(alpha)


@register_jitable
def reflected_inertia(inertia, ratio, radius, efficiency=1.0):
    """Mass [kg] equivalent to a rotating ``inertia`` [kg m^2] turning ``ratio`` times the
    wheel speed on wheels of ``radius`` [m]: J eta tau^2 / R^2 (seed eq 3.8 takes eta_t; the
    exact kinetic energy has eta = 1)."""
    return inertia * efficiency * (ratio / radius) ** 2


@register_jitable
def equivalent_mass(mass, radius, wheel_inertia, rotor_inertia=0.0, ratio=0.0, efficiency=1.0):
    """M + J_w / R^2 + J_m eta tau^2 / R^2 [kg] (seed eq 3.8)."""
    return mass + reflected_inertia(wheel_inertia, 1.0, radius, 1.0) + reflected_inertia(rotor_inertia, ratio, radius, efficiency)


@register_jitable
def axle_loads(mass, wheelbase, cg_to_front, cg_height, acceleration):
    """Front and rear vertical loads [N] with the load transfer M a h / l (seed eqs 2.7,
    2.14); braking (a < 0) loads the front axle."""
    m_g = mass * G
    transfer = acceleration * cg_height / G
    front = m_g / wheelbase * (wheelbase - cg_to_front - transfer)
    rear = m_g / wheelbase * (cg_to_front + transfer)
    return front, rear


@register_jitable
def adhesion_limits(mass, wheelbase, cg_to_front, cg_height, friction, acceleration):
    """Largest longitudinal tyre forces [N] of the front and rear axles, mu max(F_z, 0)
    (seed eqs 2.7, 2.14)."""
    front, rear = axle_loads(mass, wheelbase, cg_to_front, cg_height, acceleration)
    return friction * np.maximum(front, 0.0), friction * np.maximum(rear, 0.0)


@register_jitable
def brake_torques(pressure, gain, rear_share):
    """Friction-brake torques [N m] of the front and rear axles for a brake pressure [bar]:
    K_p beta_p, the share K_sr on the rear axle (seed 2.2.4)."""
    total = gain * np.maximum(pressure, 0.0)
    return total * (1.0 - rear_share), total * rear_share


# ---------------------------------------------------------------- the one chassis type
class Chassis(SpecModel):
    """Mass, road load, tyres and geometry of the car (seed 2.2.3, 3.2; the seed's car is
    confidential: the shipped values are a stand-in, with their sources in the spec file)."""

    notes: str = Field("", description="Where the numbers come from.")
    mass: float = Field(alias="mass_kg", gt=0, le=10000, description="Test mass [kg].")
    road_load_f0: float = Field(alias="road_load_f0_N", ge=0, le=5000, description="Coast-down f0 [N] (seed eq 2.9).")
    road_load_f1: float = Field(0.0, alias="road_load_f1_N_per_mps", ge=0, le=200, description="Coast-down f1 [N/(m/s)].")
    road_load_f2: float = Field(alias="road_load_f2_N_per_mps2", ge=0, le=10, description="Coast-down f2 [N/(m/s)^2].")
    rolling_radius: float = Field(alias="rolling_radius_m", gt=0.1, lt=1.0, description="Tyre rolling radius [m].")
    wheel_inertia: float = Field(alias="wheel_inertia_kg_m2", ge=0, le=100, description="All four wheels together [kg m^2].")
    wheelbase: float = Field(2.64, alias="wheelbase_m", gt=0.5, lt=6, description="l [m].")
    cg_to_front: float = Field(1.056, alias="cg_to_front_axle_m", gt=0, lt=6,
                               description="a [m]; the default puts 60 % of the static load on the front axle.")  # fmt: skip
    cg_height: float = Field(0.60, alias="cg_height_m", gt=0, lt=3, description="h [m].")
    friction: float = Field(1.0, alias="tyre_road_friction", gt=0, le=2, description="mu (1.0: dry asphalt).")
    brake_split_rear: float = Field(0.3, ge=0, le=1, description="K_sr: rear share of the friction-brake torque (assumed).")
    brake_gain: float = Field(40.0, alias="brake_gain_Nm_per_bar", gt=0, le=1000, description="K_p [N m/bar] (assumed).")

    @model_validator(mode="after")
    def _cg(self):
        if self.cg_to_front >= self.wheelbase:
            raise ValueError(f"cg_to_front_axle_m = {self.cg_to_front:g} must be < wheelbase_m = {self.wheelbase:g}")
        return self

    @property
    def cg_to_rear(self) -> float:
        return self.wheelbase - self.cg_to_front

    def road_load(self, speed, grade=0.0):
        """Coast-down resistance plus the grade force [N] on a slope ``grade`` = tan(alpha)."""
        alpha = np.arctan(np.asarray(grade, dtype=float))
        v = np.asarray(speed, dtype=float)
        return road_load(v, self.road_load_f0, self.road_load_f1, self.road_load_f2, alpha) + grade_force(self.mass, alpha)

    def axle_loads(self, acceleration):
        return axle_loads(self.mass, self.wheelbase, self.cg_to_front, self.cg_height, np.asarray(acceleration, float))

    def adhesion_limits(self, acceleration):
        a = np.asarray(acceleration, float)
        return adhesion_limits(self.mass, self.wheelbase, self.cg_to_front, self.cg_height, self.friction, a)

    def brake_torques(self, pressure):
        return brake_torques(np.asarray(pressure, float), self.brake_gain, self.brake_split_rear)
