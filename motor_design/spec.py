"""The design spec: a YAML file validated into typed objects.

Keys carry their units (``air_gap_mm``, ``max_electric_speed_kmh``); the validated objects
hold SI values under the unit-free names (``spec.motor.air_gap`` is in metres), so physics
code never sees a unit suffix. Unknown keys are rejected with the list of expected ones.
``Spec.model_json_schema(by_alias=True)`` is the JSON Schema (``design-motor --schema``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    Field,
    PrivateAttr,
    TypeAdapter,
    ValidationError,
    field_validator,
    model_validator,
)

from p4base.chassis import Chassis
from p4base.cycles import available_cycles
from p4base.specio import SpecError, load_yaml_mapping, read_spec_text
from p4base.specio import SpecModel as _Model
from p4base.specio import format_validation_error as _format_validation_error
from p4base.specio import si_unit as _si
from p4base.units import AmperePerMm2, KiloPascal, KmhPerSecond, KmPerHour, LitrePerMinute, Millimetre, Percent

from .materials import CONDUCTORS, MAGNETS, STEELS, Conductor, Magnet, Steel
from .winding import WindingError, winding_layout

__all__ = [
    "MachineSpec",
    "Spec",
    "SpecError",
    "format_validation_error",
    "load_spec",
    "parse_spec",
    "schema",
]




class VehicleSpec(Chassis):
    """The vehicle seen by the rear motor (seed 2.2 and 3.2): the chassis, and what the
    requirements assume of the rear path before the motor exists."""

    motor_inertia: float = Field(
        alias="motor_inertia_estimate_kg_m2",
        ge=0, le=1,
        description="Rotor inertia assumed for the requirements, before the motor exists [kg m^2].",
    )
    rear_transmission_efficiency: float = Field(
        gt=0, le=1, description="Motor-to-wheel efficiency eta_t [-]."
    )


class DutySpec(_Model):
    """What the motor must do (seed 3.2)."""

    cycle: str = Field(
        "wltc_seed_variant", description="Cycle name or path to a time_s,speed_kmh CSV."
    )
    rear_ratio_candidates: list[Annotated[float, Field(gt=0, le=40)]] = Field(min_length=1)
    rear_ratio: float = Field(gt=0, le=40, description="Selected motor-to-wheel ratio tau_em.")
    max_electric_speed: KmPerHour = Field(alias="max_electric_speed_kmh", gt=0, le=200)
    hill_start_grade: Percent = Field(alias="hill_start_grade_percent", ge=0, lt=100)
    hill_start_acceleration: KmhPerSecond = Field(
        alias="hill_start_acceleration_kmh_s", ge=0, le=30
    )
    top_speed_check: KmPerHour = Field(
        alias="top_speed_check_kmh",
        gt=0,
        le=300,
        description="Speed of the torque-at-max-speed check.",
    )
    time_0_50_max: float = Field(
        alias="time_0_50_max_s", gt=0, le=60, description="Longest allowed 0-50 km/h time."
    )
    nominal_power_fraction: float = Field(
        1 / 3, gt=0, le=1, description="Nominal / peak power (seed: 1/3)."
    )

    @field_validator("cycle")
    @classmethod
    def _known_cycle(cls, v: str) -> str:
        if v in available_cycles():
            return v
        if v.lower().endswith(".csv") and Path(v).exists():
            from p4base.cycles import load_cycle

            load_cycle(v)  # a malformed file is refused here, in one line, not in the requirements stage
            return v
        raise ValueError(
            f"unknown cycle {v!r}; allowed: {', '.join(available_cycles())} or an existing .csv path"
        )


class MagnetSpec(_Model):
    name: str = "custom magnet"
    remanence_T: float = Field(gt=0, le=2)
    recoil_permeability: float = Field(ge=1, le=2)
    density_kg_m3: float = Field(gt=0, le=12000)
    temp_coeff_Br_percent_per_K: float = Field(le=0)
    coercivity_intrinsic_kA_m: float = Field(gt=0, le=5000)
    temp_coeff_HcJ_percent_per_K: float = Field(le=0)
    resistivity_uOhm_m: float = Field(gt=0, le=1e+12)
    source: str = Field(min_length=1)

    def material(self) -> Magnet:
        return Magnet(
            self.name, self.remanence_T, self.recoil_permeability, self.density_kg_m3,
            self.temp_coeff_Br_percent_per_K / 100, self.coercivity_intrinsic_kA_m * 1e3,
            self.temp_coeff_HcJ_percent_per_K / 100, self.resistivity_uOhm_m * 1e-6, self.source,
        )  # fmt: skip


def _named(registry: dict, kind: str):
    def check(v):
        if isinstance(v, str) and v not in registry:
            raise ValueError(
                f"unknown {kind} {v!r}; allowed: {', '.join(sorted(registry))} or an inline table"
            )
        return v

    return check


class MotorSpec(_Model):
    """The motor family and the sizing choices (seed Tables 3.5 and 3.7)."""

    topology: Literal["spm"] = Field(
        description="Surface-mounted PM machine (the only family sized here)."
    )
    poles: int = Field(ge=2, le=64)
    slots: int = Field(ge=3, le=144)
    phases: Literal[3] = 3
    magnet: Annotated[str | MagnetSpec, AfterValidator(_named(MAGNETS, "magnet"))] = (
        "NdFeB-seed"
    )
    steel: Annotated[str, AfterValidator(_named(STEELS, "steel"))] = "M400-50A"
    conductor: Annotated[str, AfterValidator(_named(CONDUCTORS, "conductor"))] = (
        "copper"
    )
    current_density_peak: AmperePerMm2 = Field(
        alias="current_density_peak_A_mm2",
        gt=0,
        le=60,
        description="rms current density of the peak (transient) rating.",
    )
    current_density_continuous: AmperePerMm2 = Field(
        alias="current_density_continuous_A_mm2",
        gt=0,
        le=60,
        description="rms current density of the continuous rating.",
    )
    stack_length: Millimetre | None = Field(
        None, alias="stack_length_mm", gt=0, le=2000
    )
    length_to_diameter: float | None = Field(
        None, gt=0, le=10, description="L / D_ro, instead of a length."
    )
    shear_stress: KiloPascal | None = Field(
        None,
        alias="shear_stress_kN_m2",
        gt=0,
        le=200,
        description="Air-gap shear stress sigma (seed eq 3.15).",
    )
    rotor_to_stator_radius_ratio: float = Field(gt=0, lt=1, description="R_ro / R_so.")
    air_gap: Millimetre = Field(alias="air_gap_mm", gt=0, le=20)
    magnet_fraction: float = Field(gt=0, lt=1, description="alpha_m = tau_m / tau_p.")
    magnet_segments_circumferential: int = Field(
        1, ge=1, le=64, description="Pieces each pole's magnet is cut into across its width (magnet eddy loss)."
    )
    magnet_segments_axial: int = Field(
        1, ge=1, le=500, description="Pieces each magnet is cut into along the stack (magnet eddy loss)."
    )
    packing_factor: float = Field(
        gt=0, lt=1, description="Conductor packing factor k_cp."
    )
    stacking_factor: float = Field(
        gt=0, le=1, description="Lamination stacking factor k_st."
    )
    slot_opening: Millimetre = Field(alias="slot_opening_mm", gt=0, le=50)
    shoe_depth_fraction: float = Field(
        ge=0, lt=1, description="alpha_sd: shoe depth / tooth width (eq 3.42)."
    )
    permeance_coefficient: float = Field(
        gt=0, le=50, description="PC; sets the initial magnet length l_m = PC g."
    )
    design_torque: float | None = Field(
        None,
        alias="design_torque_Nm",
        gt=0,
        le=2000,
        description="Sizing torque; default: the derived peak torque.",
    )
    sizing_torque_model: Literal["hanselman", "fundamental"] = Field(
        "hanselman",
        description="Torque equation of the sizing: seed eq 3.52 ('hanselman') or the dq fundamental ('fundamental').",
    )
    turns_per_coil: int | None = Field(
        None, ge=1, le=1000, description="Fix N instead of choosing it."
    )
    parallel_paths: int | None = Field(
        None,
        ge=1,
        le=64,
        description="Parallel paths a (a divisor of gcd(slots, pole pairs)); default 1 when N is fixed.",
    )
    optimise_magnet_length: bool = Field(
        True, description="Lengthen l_m until psi_m / L_d = i_max (eq 3.88)."
    )
    resistance_temperature_C: float = Field(
        20.0, ge=-40, le=250, description="Copper temperature of R_s [degC]."
    )

    @model_validator(mode="after")
    def _check(self):
        given = [
            n
            for n in ("stack_length", "length_to_diameter", "shear_stress")
            if getattr(self, n) is not None
        ]
        if len(given) != 1:
            raise ValueError(
                "give exactly one of stack_length_mm, length_to_diameter, shear_stress_kN_m2 "
                f"(got {len(given)}: {', '.join(given) or 'none'})"
            )
        if self.current_density_continuous > self.current_density_peak:
            raise ValueError(
                f"current_density_continuous_A_mm2 = {self.current_density_continuous / 1e6:g} must not "
                f"exceed current_density_peak_A_mm2 = {self.current_density_peak / 1e6:g}"
            )
        try:
            winding_layout(self.slots, self.poles, self.phases, coil_pitch=1)
        except WindingError as e:
            raise ValueError(f"slots/poles: {e}") from None
        t = math.gcd(self.slots, self.poles // 2)
        if self.parallel_paths is not None and t % self.parallel_paths:
            raise ValueError(
                f"parallel_paths = {self.parallel_paths}: allowed values divide gcd(slots, pole pairs) = {t}"
            )
        q = self.slots / (self.poles * self.phases)
        if not 0.25 - 1e-12 <= q <= 0.5 + 1e-12:
            raise ValueError(
                f"slots = {self.slots}, poles = {self.poles}: the sizing assumes tooth-coil windings; "
                f"allowed: 1/4 <= slots / (poles x phases) <= 1/2 (here {q:.3g})"
            )
        return self

    def magnet_material(self) -> Magnet:
        return (
            MAGNETS[self.magnet]
            if isinstance(self.magnet, str)
            else self.magnet.material()
        )

    def steel_material(self) -> Steel:
        return STEELS[self.steel]

    def conductor_material(self) -> Conductor:
        return CONDUCTORS[self.conductor]


class SupplySpec(_Model):
    dc_voltage: float = Field(alias="dc_voltage_V", gt=0, le=1500)
    modulation: Literal["seed", "sine", "svpwm"] = Field(
        description=(
            "Peak phase voltage available: 'sine' V_DC/2, 'svpwm' V_DC/sqrt(3), 'seed' the "
            "seed's (V_DC/2)/sqrt(3/2) (eq 3.69 applied to its power-invariant dq vector)."
        )
    )

    @property
    def phase_voltage_peak(self) -> float:
        """Largest peak phase voltage [V] in the amplitude-invariant frame."""
        return phase_voltage_peak(self.dc_voltage, self.modulation)


def phase_voltage_peak(dc_voltage: float, modulation: str) -> float:
    """Largest peak phase voltage [V] for a DC link and a modulation (seed-guide erratum 7)."""
    return {
        "sine": dc_voltage / 2,
        "svpwm": dc_voltage / math.sqrt(3),
        "seed": dc_voltage / 2 / math.sqrt(1.5),
    }[modulation]


class CoolingSpec(_Model):
    """Cooling and temperature limits (seed Tables 3.11 and 3.12)."""

    coolant_inlet_C: float = Field(ge=-40, le=150)
    coolant_flow: LitrePerMinute = Field(alias="coolant_flow_l_min", gt=0, le=500)
    ambient_air_C: float = Field(ge=-40, le=150)
    winding_limit_C: float = Field(gt=0, le=300)
    magnet_limit_C: float = Field(gt=0, le=300)
    # constructional values of the thermal network (defaults: see thermal.network.CoolingData)
    housing_thickness: Millimetre = Field(
        10.0, alias="housing_thickness_mm", gt=0, le=100
    )
    jacket_channel_width: Millimetre = Field(
        10.0, alias="jacket_channel_width_mm", gt=0, le=100
    )
    jacket_channel_height: Millimetre = Field(
        6.0, alias="jacket_channel_height_mm", gt=0, le=100
    )
    jacket_coverage: float = Field(
        0.8, gt=0, le=1, description="Share of the stack length the jacket covers."
    )
    air_speed_m_s: float = Field(
        5.0, gt=0, le=100, description="Air speed along the housing."
    )
    emissivity: float = Field(0.9, ge=0, le=1)
    resin_conductivity_W_mK: float = Field(
        0.2, gt=0, le=10, description="Impregnation resin."
    )
    liner_thickness: Millimetre = Field(0.3, alias="liner_thickness_mm", gt=0, le=5)
    liner_conductivity_W_mK: float = Field(0.2, gt=0, le=10)
    interface_gap: Millimetre = Field(
        0.03,
        alias="interface_gap_mm",
        gt=0,
        le=1,
        description="Equivalent air gap of press fits.",
    )
    bearing_resistance_K_W: float = Field(
        0.5, gt=0, le=100, description="Thermal resistance of one bearing."
    )
    magnet_loss_model: Literal["harmonic_estimate", "none"] = Field(
        "harmonic_estimate",
        description="Magnet eddy loss from the MMF harmonics (an upper estimate) or none.",
    )
    start_temperature_C: float | None = Field(
        None,
        ge=-40,
        le=200,
        description="Uniform start temperature of the peak-hold times; default: the no-load state.",
    )

    @model_validator(mode="after")
    def _limits_above_inlet(self):
        for name in ("winding_limit_C", "magnet_limit_C"):
            if getattr(self, name) <= max(self.coolant_inlet_C, self.ambient_air_C):
                raise ValueError(
                    f"{name} = {getattr(self, name):g} must be above the coolant inlet "
                    f"({self.coolant_inlet_C:g}) and the ambient air ({self.ambient_air_C:g})"
                )
        return self


Rpm = _si(np.pi / 30)
Milliohm = _si(1e-3)
Microhenry = _si(1e-6)
Milliweber = _si(1e-3)

_DEFAULT_J = [0.5, 1, 2, 3, 4, 5, 6, 8, 10, 12, 14, 16, 18, 20]


class MapsSpec(_Model):
    """The operating maps (seed 3.5.4) and their grid."""

    speed_max: Rpm | None = Field(
        None,
        alias="speed_max_rpm",
        gt=0,
        le=100000,
        description="Top of the speed axis; default: the required maximum speed.",
    )
    copper_temperature_C: float | None = Field(
        None, ge=-40, le=250,
        description="Winding temperature of the maps' resistance (losses, DC current, efficiency); default: the motor's resistance_temperature_C.",
    )  # fmt: skip
    n_speed: int = Field(201, ge=3, le=2001)
    n_torque: int = Field(
        201,
        ge=3,
        le=2001,
        description="Signed torque points from generating to motoring limit.",
    )
    current_densities: list[_si(1e6, Field(gt=0))] | None = Field(
        None, alias="current_densities_A_mm2", min_length=1,
        description=(
            "rms current densities of the envelopes (Fig 3.23); the peak and continuous ones are added. "
            "Default: 0.5, 1, 2, 3, 4, 5, 6, 8, 10 ... 20 up to the peak."
        ),
    )  # fmt: skip

    def check_peak(self, peak: float, section: str) -> None:
        """The envelopes' current densities must not exceed the peak that sets i_max."""
        if self.current_densities is not None and max(self.current_densities) > peak * (
            1 + 1e-12
        ):
            raise ValueError(
                f"maps.current_densities_A_mm2 = {max(self.current_densities) / 1e6:g}: allowed up to "
                f"{section}.current_density_peak_A_mm2 = {peak / 1e6:g}"
            )

    def current_density_list(self, peak: float) -> list[float]:
        """The envelope current densities [A/m^2]: as given, or the default up to ``peak``."""
        if self.current_densities is not None:
            return list(self.current_densities)
        return [j * 1e6 for j in _DEFAULT_J if j * 1e6 <= peak * (1 + 1e-12)]


class FemSpec(_Model):
    """The 2D finite-element check of the designed machine (``motor_design.fem``): off unless
    ``enabled`` (or ``design-motor --fem``); about a minute on 2 cores with these defaults."""

    enabled: bool = False
    mesh_size: Millimetre | None = Field(
        None, alias="mesh_size_mm", ge=0.1, le=50,
        description="Element size in the iron and the slots; default: a slot pitch / 12 (the gap's is the gap / gap_layers).",
    )  # fmt: skip
    gap_layers: int = Field(2, ge=1, le=12, description="Elements across the air gap (the mesh-convergence study: 2 is within 0.1 % of 8).")
    no_load_positions: int = Field(24, ge=6, le=720, description="Rotor positions over an electrical period, no load.")
    cogging_positions: int = Field(24, ge=4, le=720, description="Rotor positions over a cogging period.")
    current_angles: int = Field(13, ge=3, le=181, description="Current angles from -90 to 90 degrees (the torque curves).")
    ripple_positions: int = Field(12, ge=2, le=360, description="Rotor positions over a sixth of an electrical period (the ripple).")
    map_points: int = Field(11, ge=3, le=41, description="Currents per axis of the flux-linkage maps (odd: i_q = 0 on the grid).")
    map_positions: int = Field(2, ge=1, le=24, description="Rotor positions averaged per map point.")
    magnet_temperature_C: float = Field(20.0, ge=-40, le=250, description="Magnet temperature of the field solution (the analytic psi_m is at 20 degC).")
    seed_reference: bool = Field(False, description="Also solve the seed's Table 3.14 geometry and compare with its Table 3.10.")
    magnetisation: Literal["radial", "parallel"] = Field(
        "radial", description="The magnets' magnetisation: radial (the magnetic circuit's assumption) or parallel to each magnet's centre line."
    )  # fmt: skip
    operating_maps: bool = Field(
        False,
        description="Also build the operating maps from the field solution's flux-linkage maps (maps_fem.h5, the saturated "
        "machine; the analytic maps.h5 stays the design's), with the analytic end-winding inductance added.",
    )

    @field_validator("map_points")
    @classmethod
    def _odd(cls, v: int) -> int:
        if v % 2 == 0:
            raise ValueError("must be odd (i_q = 0 on the grid)")
        return v

    @model_validator(mode="after")
    def _tables_for_maps(self):
        if self.operating_maps and self.map_points < 5:
            raise ValueError(f"map_points = {self.map_points} with operating_maps: at least 5 (bicubic tables need 4 per axis)")
        return self


class Spec(_Model):
    """A complete design spec."""

    name: str = Field(min_length=1)
    description: str = ""
    vehicle: VehicleSpec
    duty: DutySpec
    motor: MotorSpec
    supply: SupplySpec
    cooling: CoolingSpec
    maps: MapsSpec = MapsSpec()
    fem: FemSpec = FemSpec()

    @model_validator(mode="after")
    def _ratio_in_candidates(self):
        if self.duty.rear_ratio not in self.duty.rear_ratio_candidates:
            raise ValueError(
                f"duty.rear_ratio = {self.duty.rear_ratio:g} must be one of rear_ratio_candidates "
                f"{self.duty.rear_ratio_candidates}"
            )
        self.maps.check_peak(self.motor.current_density_peak, "motor")
        return self


class IronSpec(_Model):
    """Iron of a machine given by its parameters, for the iron loss (seed eq 3.92)."""

    steel: Annotated[str, AfterValidator(_named(STEELS, "steel"))] = "M400-50A"
    teeth_mass_kg: float = Field(gt=0, le=500)
    yoke_mass_kg: float = Field(gt=0, le=500)
    B_teeth_T: float = Field(gt=0, le=3, description="Tooth flux density at no load.")
    B_yoke_T: float = Field(gt=0, le=3, description="Yoke flux density at no load.")
    magnetizing_fraction: float = Field(
        gt=0, le=1, description="Air-gap share of L_d and L_q."
    )
    source: str = Field(min_length=1, description="Where these numbers come from.")


class FluxMapFile(_Model):
    """The flux-linkage tables of a machine (``motor_design.flux_tables``): the maps are then
    solved on them (``motor_design.flux_map``) instead of on L_d, L_q, psi_m."""

    file: str = Field(min_length=1, max_length=1000, description="SyR-e .mat, .npz (numpy or motulator layout) or .csv; relative to the spec's folder.")
    format: Literal["auto", "syre", "npz", "csv"] = "auto"
    axes: Literal["auto", "SR", "PM"] = Field(
        "auto", description="SyR-e files: SR puts the magnet on -q (turned to PM axes here), PM on +d; auto decides by the flux at zero current."
    )  # fmt: skip
    end_winding_inductance: Microhenry = Field(
        0.0, alias="end_winding_inductance_uH", ge=0, le=100000,
        description="Added to both axes: a 2D field solution has no end winding.",
    )  # fmt: skip
    _tables: object = PrivateAttr(None)  # the tables read when the spec is parsed

    @property
    def tables(self) -> dict:
        if self._tables is None:
            raise ValueError("machine.flux_map: the tables are read by parse_spec with the spec's folder")
        return self._tables


class MachineParams(_Model):
    """A machine given directly by its dq parameters (for an existing motor), or by its
    flux-linkage tables (``flux_map``, then without L_d, L_q, psi_m)."""

    notes: str = ""
    pole_pairs: int = Field(ge=1, le=64)
    frame: Literal["amplitude_invariant", "seed_power_invariant"] = Field(
        description="dq frame of L_d, L_q: 'seed_power_invariant' multiplies them by 3/2 (seed-guide erratum 7)."
    )
    R_s: Milliohm = Field(alias="R_s_mOhm", ge=0, le=10000, description="Phase resistance.")
    L_d: Microhenry | None = Field(None, alias="L_d_uH", gt=0, le=100000)
    L_q: Microhenry | None = Field(None, alias="L_q_uH", gt=0, le=100000)
    psi_m: Milliweber | None = Field(
        None, alias="psi_m_mWb", gt=0, le=5000, description="Peak magnet flux linkage of a phase."
    )
    flux_map: FluxMapFile | None = None
    current_rms_peak_A: float = Field(
        gt=0, le=5000, description="Peak (transient) rating, rms phase current."
    )
    current_rms_continuous_A: float = Field(
        gt=0, le=5000, description="Continuous rating, rms phase current."
    )
    current_density_peak: AmperePerMm2 = Field(
        alias="current_density_peak_A_mm2",
        gt=0,
        le=60,
        description="rms current density at current_rms_peak_A.",
    )
    speed_max: Rpm = Field(alias="speed_max_rpm", gt=0, le=100000)
    mass_kg: float | None = Field(None, gt=0, le=1000)
    inertia_kg_m2: float | None = Field(None, gt=0, le=10)
    iron: IronSpec | None = None

    @model_validator(mode="after")
    def _check(self):
        given = [k for k, v in (("L_d_uH", self.L_d), ("L_q_uH", self.L_q), ("psi_m_mWb", self.psi_m)) if v is not None]
        if self.flux_map is not None:
            if given:
                raise ValueError(f"{', '.join(given)} with flux_map: give the machine by its tables or by its parameters, not both")
            if self.frame != "amplitude_invariant":
                raise ValueError(f"frame = {self.frame!r} with flux_map: the tables must be amplitude-invariant peak values")
        elif len(given) < 3:
            missing = [k for k in ("L_d_uH", "L_q_uH", "psi_m_mWb") if k not in given]
            raise ValueError(f"{', '.join(missing)} missing: a machine needs L_d_uH, L_q_uH and psi_m_mWb, or a flux_map")
        if self.current_rms_continuous_A > self.current_rms_peak_A:
            raise ValueError(
                f"current_rms_continuous_A = {self.current_rms_continuous_A:g} must not exceed "
                f"current_rms_peak_A = {self.current_rms_peak_A:g}"
            )
        return self

    @property
    def inductance_scale(self) -> float:
        return 1.5 if self.frame == "seed_power_invariant" else 1.0


class MachineSpec(_Model):
    """A spec that gives the machine by its parameters: only the maps stages run."""

    name: str = Field(min_length=1)
    description: str = ""
    machine: MachineParams
    supply: SupplySpec
    maps: MapsSpec = MapsSpec()
    cooling: CoolingSpec | None = None

    @model_validator(mode="after")
    def _check(self):
        self.maps.check_peak(self.machine.current_density_peak, "machine")
        return self


AnySpec = Spec | MachineSpec


_JSON_BOUNDS = {"gt": "exclusiveMinimum", "ge": "minimum", "lt": "exclusiveMaximum", "le": "maximum"}


def _standard_bounds(node):
    """pydantic leaves the bounds of some annotated optional floats as ``gt``/``le`` keys,
    which no JSON Schema validator knows: rename them to the standard keywords."""
    if isinstance(node, dict):
        return {_JSON_BOUNDS.get(k, k): _standard_bounds(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_standard_bounds(v) for v in node]
    return node


def schema() -> dict:
    """JSON Schema of a spec file as written: a design spec (whose ``vehicle`` section is
    either the vehicle itself or ``{from: vehicle spec file, ...overrides}``) or a machine
    given by its parameters. Every bound the loader checks on a single value is in it."""
    out = _standard_bounds(TypeAdapter(AnySpec).json_schema(by_alias=True))
    vehicle = out["$defs"]["VehicleSpec"]
    from_file = {
        "type": "object",
        "description": "The chassis and rear-path efficiency of a vehicle spec (a path relative to this spec's folder); "
        "keys given beside `from` override the file's.",
        "properties": {"from": {"type": "string"}, **vehicle["properties"]},
        "required": ["from"],
        "additionalProperties": False,
    }
    props = out["$defs"]["Spec"]["properties"]
    props["vehicle"] = {"anyOf": [{"$ref": "#/$defs/VehicleSpec"}, from_file]}
    return out


def format_validation_error(exc: ValidationError, root: type[BaseModel] = None) -> str:
    """One line for the first error: the field, the value, what is allowed."""
    return _format_validation_error(exc, root or Spec)


def parse_spec(text: str, where: str = "spec") -> Spec | MachineSpec:
    """Validate YAML text into a :class:`Spec` (or a :class:`MachineSpec` when it has a
    ``machine`` section); raise :class:`SpecError` on bad input."""
    data = load_yaml_mapping(text, where)
    if isinstance(data.get("vehicle"), dict) and "from" in data["vehicle"]:
        data["vehicle"] = _vehicle_from_file(data["vehicle"], Path(where).parent)
    model = MachineSpec if "machine" in data else Spec
    try:
        spec = model.model_validate(data)
    except ValidationError as e:
        raise SpecError(format_validation_error(e, model)) from None
    if model is MachineSpec and spec.machine.flux_map is not None:
        from .flux_tables import read_flux_tables

        fm = spec.machine.flux_map
        path = Path(fm.file)
        path = path if path.is_absolute() else Path(where).parent / path
        fm._tables = read_flux_tables(path, fm.format, fm.axes)
    return spec


_FROM_CHASSIS = ("notes", "mass_kg", "road_load_f0_N", "road_load_f1_N_per_mps", "road_load_f2_N_per_mps2",
                 "rolling_radius_m", "wheel_inertia_kg_m2")  # fmt: skip


def _vehicle_from_file(section: dict, base: Path) -> dict:
    """``vehicle: {from: file.yaml, ...}``: the chassis and rear-path efficiency of a vehicle
    spec (``vehicle.spec``), so motor design and vehicle studies share one description of
    the car; keys given beside ``from`` override the file's."""
    path = Path(str(section["from"]))
    path = path if path.is_absolute() else base / path
    if not path.is_file():
        raise SpecError(f"vehicle.from = {str(section['from'])!r}: cannot read {path} (no such file; a relative path is "
                        f"relative to the spec's folder {base})")  # fmt: skip
    doc = load_yaml_mapping(read_spec_text(path, "the vehicle spec"), str(path))
    chassis, rear = doc.get("chassis") or {}, doc.get("rear_axle") or {}
    for name, value in (("chassis", chassis), ("rear_axle", rear)):
        if not isinstance(value, dict):
            raise SpecError(f"{path}: {name} = {str(value)[:40]!r}: must be a section (a mapping of keys)")
    out = {k: chassis[k] for k in _FROM_CHASSIS if k in chassis}
    if "efficiency" in rear:
        out["rear_transmission_efficiency"] = rear["efficiency"]
    out.update({k: v for k, v in section.items() if k != "from"})
    return out


def load_spec(path: str | Path) -> tuple[Spec, str]:
    """Read and validate a spec file; returns the spec and its text. A ``vehicle: {from:
    ...}`` section comes back inlined in the text, so the text alone (stored in the map
    file) reproduces the design."""
    path = Path(path)
    text = read_spec_text(path)
    spec = parse_spec(text, str(path))
    return spec, _inline_vehicle(text, path)


def _inline_vehicle(text: str, path: Path) -> str:
    data = load_yaml_mapping(text, str(path))
    section = data.get("vehicle")
    if not (isinstance(section, dict) and "from" in section):
        return text
    block = yaml.safe_dump({"vehicle": _vehicle_from_file(section, path.parent)}, sort_keys=False, width=100)
    lines = text.splitlines(keepends=True)
    start = next(i for i, line in enumerate(lines) if line.startswith("vehicle:"))
    end = next((i for i in range(start + 1, len(lines)) if lines[i][:1] not in (" ", "\t", "\n", "#", "")), len(lines))
    note = f"# vehicle: inlined from {section['from']} (relative to the spec's folder)\n"  # no path as typed: the text, and its hash, are the same however the spec was named
    return "".join(lines[:start]) + note + block + "\n" + "".join(lines[end:])


def spec_to_dict(spec: Spec) -> dict[str, Any]:
    """The spec as it would be written in YAML (keys with units)."""
    return spec.model_dump(by_alias=True, mode="json")
