"""The driveline data of the chapter-6 model (seed Fig 6.2, 6.5): the ``driveline:`` section.

The seed's experimental parameters are confidential. The defaults are a documented C-segment
stand-in; where no open numeric source was found the value is an assumption, said so, chosen
in the usual range and checked against the seed's frequencies (shuffle about 4 Hz in 2nd
gear, engine-mount modes 10-15 Hz, unsprung modes 15-30 Hz):

* tyre belt inertia 0.489 kg m^2, wind-up stiffness 88,540 N m/rad and damping 21.5 N m s/rad
  (belt inertia x (2 pi 67.73 Hz)^2, damping ratio 0.0516), vertical stiffness 209,652 N/m,
  relaxation length 0.227 m (K_x / C_Fx at 4 kN): TNO's MF-Swift 6.2 file of a 205/60R15
  tyre (``TASS_car205_60R15.tir`` in Tencent/TAD_Sim, (c) TNO 2013);
* engine block 122.9 kg, pitch (crank-axis) inertia 3.458 kg m^2, mount stiffness at its
  centre 4.29e5 N/m fore-aft, 4.43e5 N/m vertical, 3.83e4 N m/rad in pitch: a three-mount
  transverse-engine data set (hojjatkarami/NVHteam ``InputParameters.m``; data only);
* body pitch radius of gyration squared 1.72 m^2 (Izz/m of the E90 in Project Chrono,
  BSD-3-Clause, from SAE 2007-01-0818), suspension element rates front 29,770 N/m and
  4,352 N s/m, rear 37,130 N/m and 5,810 N s/m per corner (the same model, fitted to SAE
  2007-01-0817);
* DMF arc-spring stage of about 300 N m over 60 degrees (Valeo's DMF guide, order of
  magnitude): 290 N m/rad; the second stage, the inertias, the hysteresis, the shafts and the
  fore-aft bushings are assumptions (GAP in the open literature), each stated below.

Tyre longitudinal stiffness b_w (slope of mu_x against slip) comes from the car's Magic
Formula tyre (``vehicle.tyre``), the same tyre as chapter 5.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from p4base.specio import SpecModel

__all__ = ["DrivelineSpec"]


class DrivelineSpec(SpecModel):
    """Inertias [kg m^2], stiffnesses [N m/rad, N/m] and dampings of seed Fig 6.2 (per car:
    the two driven wheels together where the model lumps them)."""

    notes: str = Field("Documented C-segment stand-in; sources in vehicle/driveline/spec.py.")
    engine_inertia: float = Field(0.11, alias="engine_inertia_kg_m2", gt=0, le=100,
                                  description="J_1: engine and DMF primary; with J_2 the engine parameter set's 0.15 (vehicle.parameter_sets).")  # fmt: skip
    dmf_secondary_inertia: float = Field(0.04, alias="dmf_secondary_inertia_kg_m2", gt=0, le=100,
                                         description="J_2 with the clutch (assumed share of the 0.15 kg m^2).")  # fmt: skip
    dmf_stiffness: float = Field(290.0, alias="dmf_stiffness_Nm_per_rad", gt=0, le=1e+08, description="k_1, first stage (Valeo: ~300 N m over ~60 deg).")
    dmf_stiffness_stage2: float = Field(1200.0, alias="dmf_stiffness_stage2_Nm_per_rad", gt=0, le=1e+08, description="Second stage (assumed).")
    dmf_stage_angle: float = Field(0.6, alias="dmf_stage_angle_rad", gt=0, le=2, description="Twist where the second stage starts (assumed).")
    dmf_damping: float = Field(1.0, alias="dmf_damping_Nms_per_rad", ge=0, le=100000, description="c_1, viscous (assumed).")
    dmf_friction: float = Field(8.0, alias="dmf_friction_Nm", ge=0, le=5000, description="C of eq 6.1 (assumed; hysteresis not published).")
    dmf_friction_speed: float = Field(1.0, alias="dmf_friction_speed_rad_s", gt=0, le=100, description="omega_ref,1 of eq 6.1 (assumed).")
    clutch_disc_inertia: float = Field(0.008, alias="clutch_disc_inertia_kg_m2", gt=0, le=100,
                                       description="J_d, the disc's part of J_2 (assumed); its own degree of freedom when the clutch slips.")  # fmt: skip
    clutch_faces: int = Field(2, ge=1, le=8, description="n of eq 6.2.")
    clutch_friction: float = Field(0.3, gt=0, le=1, description="f of eq 6.2 (organic facing, typical).")
    clutch_clamp_load: float = Field(4000.0, alias="clutch_clamp_load_N", gt=0, le=100000, description="F of eq 6.2, fully engaged (assumed).")
    clutch_radius: float = Field(0.1, alias="clutch_mean_radius_m", gt=0, lt=0.3, description="r_m of eq 6.2 (assumed, 240 mm disc).")
    clutch_stick_stiffness: float = Field(1.0e5, alias="clutch_stick_stiffness_Nm_per_rad", gt=0, le=1e+08,
                                          description="The stuck clutch's torsional stiffness: eq 6.3's steep branch c_c1 (assumed).")  # fmt: skip
    clutch_stiffness: float = Field(2.0e4, alias="clutch_stiffness_Nm_per_rad", gt=0, le=1e+08,
                                    description="k_ps: a disc without damper springs behind a DMF, stiff (assumed).")  # fmt: skip
    clutch_damping: float = Field(2.0, alias="clutch_damping_Nms_per_rad", ge=0, le=100000)
    gearbox_input_inertia: float = Field(0.005, alias="gearbox_input_inertia_kg_m2", gt=0, le=100, description="J_gin (assumed).")
    gearbox_output_inertia: float = Field(0.02, alias="gearbox_output_inertia_kg_m2", gt=0, le=100, description="J_gout (assumed).")
    shaft_stiffness: float = Field(1.0e5, alias="shaft_stiffness_Nm_per_rad", gt=0, le=1e+08, description="k_2 (assumed: short, far stiffer than the half shafts).")
    diff_input_inertia: float = Field(0.01, alias="diff_input_inertia_kg_m2", gt=0, le=100, description="J_din (assumed).")
    diff_output_inertia: float = Field(0.05, alias="diff_output_inertia_kg_m2", gt=0, le=100, description="J_dout (assumed).")
    half_shaft_stiffness: float = Field(6500.0, alias="half_shaft_stiffness_Nm_per_rad", gt=0, le=1e+08,
                                        description="k_s of one half shaft (G pi d^4 / 32 L for 26 mm, 0.45-0.70 m: 5000-8000).")  # fmt: skip
    half_shaft_damping: float = Field(5.0, alias="half_shaft_damping_Nms_per_rad", ge=0, le=100000, description="Per shaft (assumed).")
    hub_inertia: float = Field(0.51, alias="hub_inertia_kg_m2", gt=0, le=100, description="J_h per wheel: the chassis' 1.0 kg m^2 less the belt.")
    belt_inertia: float = Field(0.489, alias="belt_inertia_kg_m2", gt=0, le=100, description="J_c per wheel (TNO BELT_IYY).")
    tyre_torsional_stiffness: float = Field(88540.0, alias="tyre_torsional_stiffness_Nm_per_rad", gt=0, le=1e+08, description="k_t per tyre (TNO).")
    tyre_torsional_damping: float = Field(21.5, alias="tyre_torsional_damping_Nms_per_rad", ge=0, le=100000, description="c_t per tyre (TNO).")
    relaxation_length: float = Field(0.227, alias="relaxation_length_m", gt=0.01, lt=2,
                                     description="a_w of eq 6.5 read as the relaxation length (TNO: K_x / C_Fx).")  # fmt: skip
    tyre_vertical_stiffness: float = Field(209652.0, alias="tyre_vertical_stiffness_N_per_m", gt=0, le=1e+08, description="k_r per tyre (TNO).")
    tyre_vertical_damping: float = Field(100.0, alias="tyre_vertical_damping_Ns_per_m", ge=0, le=1e+06, description="c_r per tyre (assumed).")
    engine_mass: float = Field(122.9, alias="engine_mass_kg", gt=0, le=2000, description="m_m: engine and gearbox (NVHteam).")
    engine_pitch_inertia: float = Field(3.458, alias="engine_pitch_inertia_kg_m2", gt=0, le=100, description="J_ym (NVHteam, crank axis).")
    engine_x: float = Field(-0.15, alias="engine_ahead_of_front_axle_m", ge=-1, le=1, description="Block centre ahead of the front axle (assumed: just behind it).")
    engine_height: float = Field(0.50, alias="engine_height_m", gt=0, lt=2, description="Block centre above the ground (assumed).")
    mount_x: float = Field(4.29e5, alias="mount_stiffness_x_N_per_m", gt=0, le=1e+08, description="k_xm (NVHteam).")
    mount_z: float = Field(4.43e5, alias="mount_stiffness_z_N_per_m", gt=0, le=1e+08, description="k_zm (NVHteam).")
    mount_pitch: float = Field(3.83e4, alias="mount_stiffness_pitch_Nm_per_rad", gt=0, le=1e+08, description="k_tm (NVHteam).")
    mount_damping_ratio: float = Field(0.1, ge=0, lt=1, description="Of each mount on the block alone (assumed, rubber mounts).")
    pitch_gyration_sq: float = Field(1.72, alias="pitch_gyration_sq_m2", gt=0.1, lt=5, description="I_yy / m_s of the body (E90, Chrono).")
    suspension_front: float = Field(2 * 29770.0, alias="suspension_front_N_per_m", gt=0, le=1e+08, description="k_s1, both corners (E90 x 2).")
    suspension_rear: float = Field(2 * 37130.0, alias="suspension_rear_N_per_m", gt=0, le=1e+08, description="k_s2, both corners (E90 x 2).")
    damper_front: float = Field(2 * 4352.0, alias="damper_front_Ns_per_m", ge=0, le=1e+06, description="c_s1 (E90 x 2).")
    damper_rear: float = Field(2 * 5810.0, alias="damper_rear_Ns_per_m", ge=0, le=1e+06, description="c_s2 (E90 x 2).")
    bushing_x: float = Field(1.0e6, alias="bushing_stiffness_x_N_per_m", gt=0, le=1e+08,
                             description="k_sx per axle (assumed: puts the fore-aft wheel modes near 20 Hz, the seed's cluster D).")  # fmt: skip
    bushing_x_damping: float = Field(2000.0, alias="bushing_damping_x_Ns_per_m", ge=0, le=1e+06, description="c_sx per axle (assumed).")
    rear_gear_inertia: float = Field(0.002, alias="rear_gear_inertia_kg_m2", ge=0, le=100, description="Rear reduction at the motor shaft (assumed).")
    engine_lag: float = Field(0.15, alias="engine_torque_lag_s", gt=0, le=2,
                              description="First-order lag of the engine torque after a request (assumed: manifold and combustion).")  # fmt: skip
    motor_torque_rate: float = Field(5000.0, alias="motor_torque_rate_Nm_per_s", gt=0, le=1e+06,
                                     description="Slew limit of the P4 machine's torque at its shaft (assumed: 0 to peak in ~25 ms).")  # fmt: skip

    @model_validator(mode="after")
    def _stages(self):
        if self.clutch_disc_inertia >= self.dmf_secondary_inertia:
            raise ValueError(f"clutch_disc_inertia_kg_m2 = {self.clutch_disc_inertia:g} must be below dmf_secondary_inertia_kg_m2 = {self.dmf_secondary_inertia:g} (it is part of it)")
        if self.dmf_stiffness_stage2 < self.dmf_stiffness:
            raise ValueError(f"dmf_stiffness_stage2_Nm_per_rad = {self.dmf_stiffness_stage2:g} must be >= dmf_stiffness_Nm_per_rad = {self.dmf_stiffness:g}")
        return self
