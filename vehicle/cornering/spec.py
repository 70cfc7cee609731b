"""What the chapter-5 model adds to the car: the handling data and the manoeuvres.

The vehicle spec's ``chassis:`` section (``p4base.chassis.Chassis``) gives mass, road load,
rolling radius, wheel inertia, wheelbase, centre of gravity, friction and the friction-brake
split; the optional ``handling:`` section adds what the 8-DOF model of seed 5.2 needs. The
seed's car is confidential; the defaults below are a documented C-segment stand-in, each with
its source:

* track 1.50 m, sprung-mass roll radius of gyration (I_xx/m_s = 0.397 m^2) and the yaw
  dynamic index k_z^2 / (a b) = 1.01: BMW 330i (E90) chassis of Project Chrono
  (``src/chrono_models/vehicle/bmw/BMW_E90_Chassis.cpp``, BSD-3-Clause; Izz 2768 kg m^2 for
  1442 kg, a 1.371 m, b 1.386 m), applied to this car's mass and axle distances;
* unsprung mass 65.7 kg per axle: Ford Escort of the CommonRoad vehicle models
  (``parameters_vehicle1.yaml``, commonroad-vehicle-models 3.0.2, BSD-3-Clause, from US DOT
  report HS 807 956);
* roll-centre heights 0.05 m front, 0.10 m rear: mid-range of the usual passenger-car values
  (front 0-0.10 m, rear 0.05-0.15 m; an assumption, no measured car);
* roll stiffness for a roll gradient of 2.0 deg at 0.6 g (the E90's design target in
  Chrono), split 60/40 front/rear (assumed; front-biased as in front-engined cars), roll
  damping ratio 0.3 (assumed);
* steering ratio 15.6: the default of Volkswagen's MQB cars (Golf Mk7, a C-segment car) in
  comma.ai opendbc (``opendbc/car/volkswagen/values.py``).

Chapter 5's manoeuvres (seed 5.3-5.4): steady cornering, then a rear-axle braking torque down
to a reference speed: 70 km/h with 600 N m, 50 km/h with 1000 and 2000 N m, 40 degrees at the
steering wheel, 20 km/h reference speed, on dry (mu 1.0) and low (mu 0.3) friction.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from p4base.specio import SpecModel
from p4base.units import G, KmPerHour

from ..strategies import BRAKING_SPLITS

__all__ = ["DetectorThreshold", "HandlingSpec", "Manoeuvre", "THRESHOLDS", "derived_handling"]


class HandlingSpec(SpecModel):
    """Chassis data of the 8-DOF model beyond ``chassis:`` (seed 5.2, Figs 5.1-5.2)."""

    notes: str = Field("Documented C-segment stand-in; sources in vehicle/cornering/spec.py.", description="Where the numbers come from.")
    tyre_file: str = Field("PacejkaBook_Defaults.tir", description="A .tir file (MF 6.1), or a name shipped in vehicle/data/tyres.")
    track: float = Field(1.50, alias="track_m", gt=0.5, lt=3.0, description="t [m] (seed eq 5.3), both axles.")
    unsprung_mass: float = Field(131.4, alias="unsprung_mass_kg", ge=0, le=1000, description="Both axles together [kg].")
    yaw_dynamic_index: float = Field(1.01, gt=0.3, lt=3.0, description="k_z^2 / (a b): J_z = index M a b.")
    roll_gyration_sq: float = Field(0.397, alias="roll_gyration_sq_m2", gt=0, lt=2.0,
                                    description="I_xx / m_s of the sprung mass about its centre of gravity [m^2].")  # fmt: skip
    yaw_roll_product: float = Field(0.0, alias="yaw_roll_product_kg_m2", ge=-1000, le=1000, description="J_xz [kg m^2] (seed eq 5.3).")
    roll_centre_front: float = Field(0.05, alias="roll_centre_front_m", ge=0, lt=1.0, description="h_cr,f [m].")
    roll_centre_rear: float = Field(0.10, alias="roll_centre_rear_m", ge=0, lt=1.0, description="h_cr,r [m].")
    roll_gradient: float = Field(2.0 / 0.6, alias="roll_gradient_deg_per_g", gt=0.2, lt=20,
                                 description="Steady roll angle per g of lateral acceleration: sets chi_f + chi_r.")  # fmt: skip
    roll_stiffness_front_share: float = Field(0.6, gt=0, lt=1, description="chi_f / (chi_f + chi_r).")
    roll_damping_ratio: float = Field(0.3, gt=0, lt=2, description="Gamma / (2 sqrt(chi J_x)).")
    steering_ratio: float = Field(15.6, gt=1, lt=40, description="R_f: steering-wheel angle / road-wheel angle.")
    front_gear: int = Field(3, ge=1, le=6, description="Engaged gear of the 6-speed gearbox (seed eq 5.6: tau_gb tau_d).")
    load_transfer_lag: float = Field(0.01, alias="load_transfer_lag_s", gt=1e-4, le=0.2,
                                     description="First-order lag of the load transfer behind the accelerations [s].")  # fmt: skip
    tyre_road_friction_low: float = Field(0.3, gt=0.05, le=1.0, description="mu of the low-friction manoeuvres (wet or snowy road).")


class DetectorThreshold(SpecModel):
    """K_delta_alpha falls linearly from 1 at ``start`` to 0 at ``end`` (seed Figs 5.13, 5.18)."""

    name: str
    start_deg: float = Field(ge=-5, le=5)
    end_deg: float = Field(ge=-5, le=5)

    @model_validator(mode="after")
    def _order(self):
        if not self.end_deg < self.start_deg:
            raise ValueError(f"threshold {self.name}: end_deg = {self.end_deg:g} must be below start_deg = {self.start_deg:g}")
        return self


# Seed Fig 5.13: ramps 0.1 deg wide, threshold 1 from -0.2 to -0.3 deg ... threshold 4 from
# 0.1 to 0 deg (the text's values for 1 and 4; 2 and 3 between them, as the figure shows).
# Seed Fig 5.18: every ramp ends at -0.1 deg and starts closer (1) or farther (4) above it;
# the starts are read from the figure's description ("1 close to -0.1 ... 4 still positive").
THRESHOLDS = {
    t.name: t for t in (
        DetectorThreshold(name="fig5_13_1", start_deg=-0.2, end_deg=-0.3),
        DetectorThreshold(name="fig5_13_2", start_deg=-0.1, end_deg=-0.2),
        DetectorThreshold(name="fig5_13_3", start_deg=0.0, end_deg=-0.1),
        DetectorThreshold(name="fig5_13_4", start_deg=0.1, end_deg=0.0),
        DetectorThreshold(name="fig5_18_1", start_deg=-0.075, end_deg=-0.1),
        DetectorThreshold(name="fig5_18_2", start_deg=-0.05, end_deg=-0.1),
        DetectorThreshold(name="fig5_18_3", start_deg=0.0, end_deg=-0.1),
        DetectorThreshold(name="fig5_18_4", start_deg=0.05, end_deg=-0.1),
    )
}  # fmt: skip


class Manoeuvre(SpecModel):
    """Braking in a turn (seed 5.3.1): steady cornering, then an axle braking torque ramped
    to ``torque_Nm`` from ``brake_time_s`` until the car slows to ``reference_speed_kmh``."""

    speed: KmPerHour = Field(alias="speed_kmh", gt=5, le=200)
    torque: float = Field(alias="torque_Nm", ge=0, le=10000, description="Driver's braking torque at the wheels [N m].")
    mu: float = Field(1.0, gt=0.05, le=1.5, description="Road friction relative to the tyre data's.")
    steering_wheel_deg: float = Field(40.0, ge=-720, le=720)
    strategy: str = Field("limited_emp4", description="A registered braking split (vehicle.strategies.BRAKING_SPLITS).",
                          json_schema_extra={"enum": list(BRAKING_SPLITS)})  # fmt: skip
    threshold: str | None = Field(None, description="A Delta-alpha detector threshold (THRESHOLDS), or none.")
    reference_speed: KmPerHour = Field(20.0, alias="reference_speed_kmh", gt=1, le=200)
    brake_time: float = Field(2.0, alias="brake_time_s", ge=0, le=60)
    ramp_time: float = Field(1.0, alias="ramp_time_s", gt=0, le=10, description="The request rises linearly over this time (assumed).")
    max_time: float = Field(20.0, alias="max_time_s", gt=0, le=600)

    @model_validator(mode="after")
    def _check(self):
        if self.strategy not in BRAKING_SPLITS:
            raise ValueError(f"strategy = {self.strategy!r}: allowed {', '.join(BRAKING_SPLITS)}")
        if self.threshold is not None and self.threshold not in THRESHOLDS:
            raise ValueError(f"threshold = {self.threshold!r}: allowed {', '.join(THRESHOLDS)} or null")
        if self.reference_speed >= self.speed:
            raise ValueError(f"reference_speed_kmh = {self.reference_speed * 3.6:g} must be below speed_kmh = {self.speed * 3.6:g}")
        return self


def derived_handling(chassis, handling: HandlingSpec) -> dict:
    """The 8-DOF model's inertias, roll-axis lever and roll stiffness and damping [SI] from
    the chassis and handling data (the relations are written in :class:`HandlingSpec`)."""
    m = chassis.mass
    a, b = chassis.cg_to_front, chassis.cg_to_rear
    l = chassis.wheelbase
    m_s = m - handling.unsprung_mass
    if m_s <= 0.2 * m:
        raise ValueError(f"unsprung_mass_kg = {handling.unsprung_mass:g}: must be below 80 % of mass_kg = {m:g}")
    h_axis = handling.roll_centre_front + (handling.roll_centre_rear - handling.roll_centre_front) * a / l
    h = chassis.cg_height - h_axis  # centre of gravity above the roll axis
    if h <= 0:
        raise ValueError(f"cg_height_m = {chassis.cg_height:g} must be above the roll axis ({h_axis:g} m at the centre of gravity)")
    j_x = m_s * (handling.roll_gyration_sq + h * h)  # about the roll axis
    gain = np.radians(handling.roll_gradient) / G  # roll angle per m/s^2
    chi = m_s * h / gain + m_s * G * h  # steady state: (chi - m_s g h) phi = m_s h a_y
    gamma = handling.roll_damping_ratio * 2.0 * np.sqrt((chi - m_s * G * h) * j_x)
    f = handling.roll_stiffness_front_share
    return {
        "sprung_mass": m_s, "roll_lever": h, "roll_axis_height": h_axis, "yaw_inertia": handling.yaw_dynamic_index * m * a * b,
        "roll_inertia": j_x, "roll_stiffness_front": f * chi, "roll_stiffness_rear": (1 - f) * chi,
        "roll_damping_front": f * gamma, "roll_damping_rear": (1 - f) * gamma,
    }  # fmt: skip
