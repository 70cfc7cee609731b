"""The vehicle spec: a YAML file validated into typed objects, and the compiled model's inputs.

One file describes the car the motor goes into: chassis and road load, the rear P4 path
(ratio, efficiency and the motor's map file), the P1f belt machine, the driver, the battery
and the energy-management thresholds. Keys carry their units; the objects hold SI values.
The motor design spec can point at the same file (``vehicle: path.yaml``), so the stand-in
vehicle has one source.

The engine (``vehicle.engine``), gearbox (``vehicle.gearbox``), belt (``vehicle.belt``) and
battery cell (``vehicle.battery``) defaults are documented where they are defined.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator

from maps.io import MapFileError, read_map_file
from p4base.chassis import Chassis
from p4base.units import RPM, Kilowatt, KmPerHour, Percent

from .battery import CellTable
from .belt import Belt
from .engine import GASOLINE_DENSITY, GASOLINE_LHV, Engine, EngineMap
from .gearbox import Gearbox
from .parameter_sets import BELT_BSG, CELL_4AH4_NMC, ENGINE_1_4_TURBO, GEARBOX_6AMT
from . import strategies
from .cornering.spec import HandlingSpec
from .driveline.spec import DrivelineSpec
from .tyre import is_shipped_tyre
from .model import Configs, Plant
from p4base.specio import SpecError, SpecModel, format_validation_error, load_yaml_mapping, read_spec_text

_Pct = Annotated[float, Field(ge=0, le=100)]  # a state of charge [%]
_Temp = Annotated[float, Field(ge=-40, le=250)]  # a derating threshold [deg C]; the hottest magnet grades stop near 250

__all__ = ["VehicleSpec", "build_configs", "build_plant", "ideal_motor_tables", "load_vehicle_spec", "parse_vehicle_spec"]



class RearAxleSpec(SpecModel):
    """The P4 path: motor, reduction and differential (seed eqs 2.11-2.13)."""

    ratio: float = Field(gt=0, le=40, description="Motor speed / wheel speed (seed Table 3.4: 12).")
    efficiency: float = Field(gt=0, le=1, description="Reduction and differential, each direction.")
    motor_map: str = Field("ideal", description="Map file (HDF5) of the motor, or 'ideal' (lossless, unlimited).")


class P1fSpec(SpecModel):
    """The belt starter-generator of the P1f architecture (seed 2.2.3, 2.3.1)."""

    max_torque: float = Field(60.0, alias="max_torque_Nm", gt=0, le=1000)
    max_power: Kilowatt = Field(12.0, alias="max_power_kW", gt=0, le=500)
    ideal: bool = Field(True, description="Lossless machine without torque or power limits (seed 2.3).")
    belt_ratio: float = Field(BELT_BSG.ratio, gt=0, le=10)
    belt_install_tension: float = Field(BELT_BSG.install_tension, alias="belt_install_tension_N", gt=0, le=5000)
    rotor_inertia: float = Field(0.003, alias="rotor_inertia_kg_m2", ge=0, le=1,
                                 description="BSG rotor and pulley at the machine shaft (assumed typical).")  # fmt: skip


class DriverSpec(SpecModel):
    kp: float = Field(1.0, alias="kp_per_s", ge=0, le=100, description="Proportional gain on the speed error.")
    ki: float = Field(0.1, alias="ki_per_s2", ge=0, le=100, description="Integral gain.")


class BatterySpec(SpecModel):
    cell: Literal["default"] = Field("default", description="The cell table (vehicle.battery).")
    n_parallel: int = Field(2, ge=1, le=100, description="Strings of 4.4 Ah cells in parallel.")
    soc_initial: Percent = Field(60.0, alias="soc_initial_percent", gt=0, le=100)
    temperature: float = Field(25.0, alias="temperature_C", ge=-40, le=60)


class EmsSpec(SpecModel):
    """Energy management (seed 4.3): strategy and the derating membership functions."""

    strategy: str = Field("simple_hybrid", description="A registered strategy (vehicle.strategies).",
                          json_schema_extra={"enum": list(strategies.STRATEGIES)})  # fmt: skip
    max_electric_speed: KmPerHour = Field(30.0, alias="max_electric_speed_kmh", ge=0, le=200)
    start_stop: bool = True
    clutch_open_braking: bool = True
    soc_traction: tuple[_Pct, _Pct] = Field((30.0, 20.0), alias="soc_traction_full_zero_percent")
    soc_regeneration: tuple[_Pct, _Pct] = Field((80.0, 90.0), alias="soc_regeneration_full_zero_percent")
    motor_temperature: tuple[_Temp, _Temp] = Field((110.0, 130.0), alias="motor_temperature_full_zero_C")
    battery_temperature: tuple[_Temp, _Temp] = Field((50.0, 60.0), alias="battery_temperature_full_zero_C")
    engine_min_on: float = Field(2.0, alias="engine_min_on_s", ge=0, le=600)
    aux_power: float = Field(0.0, alias="aux_power_W", ge=0, le=20000, description="Electrified accessories on the 48 V bus.")

    @field_validator("strategy")
    @classmethod
    def _registered(cls, v: str) -> str:
        if v not in strategies.STRATEGIES:
            raise ValueError(f"unknown strategy {v!r}; allowed: {', '.join(strategies.STRATEGIES)}")
        return v


class VehicleSpec(SpecModel):
    name: str
    description: str = ""
    chassis: Chassis
    rear_axle: RearAxleSpec
    p1f: P1fSpec = P1fSpec()
    driver: DriverSpec = DriverSpec()
    battery: BatterySpec = BatterySpec()
    ems: EmsSpec = EmsSpec()
    coolant_temperature: float = Field(50.0, alias="coolant_temperature_C", ge=-40, le=150, description="Motor coolant (seed Table 3.11).")
    time_step: float = Field(0.1, alias="time_step_s", ge=1e-3, le=1.0,
                             description="Vehicle model step [s]; 1 ms at the shortest (a WLTC at 1 us would need 13 GiB).")
    handling: HandlingSpec = HandlingSpec()
    driveline: DrivelineSpec = DrivelineSpec()


def parse_vehicle_spec(text: str, where: str = "vehicle spec", base: Path | None = None) -> VehicleSpec:
    data = load_yaml_mapping(text, where)
    try:
        spec = VehicleSpec.model_validate(data)
    except ValidationError as e:
        raise SpecError(f"{where}: {format_validation_error(e, VehicleSpec)}") from None
    path = spec.rear_axle.motor_map
    if path != "ideal" and base is not None and not Path(path).is_absolute():
        spec = spec.model_copy(update={"rear_axle": spec.rear_axle.model_copy(update={"motor_map": str(base / path)})})
    tyre = spec.handling.tyre_file
    if base is not None and not is_shipped_tyre(tyre) and not Path(tyre).is_absolute():
        spec = spec.model_copy(update={"handling": spec.handling.model_copy(update={"tyre_file": str(base / tyre)})})
    return spec


def load_vehicle_spec(path) -> VehicleSpec:
    path = Path(path)
    return parse_vehicle_spec(read_spec_text(path, "the vehicle spec"), str(path), base=path.parent)


# ------------------------------------------------------------------ compiled-model inputs
def _regular(axis):
    a = np.asarray(axis, float)
    return float(a[0]), float(a[1] - a[0])


def ideal_motor_tables(speed_max: float = 20000 * RPM) -> dict:
    """Placeholder-free tables of a lossless machine: used only where a configuration says
    ``ideal_p4`` (the kernel then bypasses the tables); zero loss, DC power = shaft power."""
    w = np.linspace(0.0, speed_max, 3)
    t = np.linspace(-1.0, 1.0, 3)
    W, T = np.meshgrid(w, t, indexing="ij")
    zeros = np.zeros((3, 3))
    return {
        "speed": w, "torque": t, "i_dc": W * T / 48.0, "p_loss": zeros, "p_thermal": zeros, "torque_max": np.full(3, 1e12),
        "torque_min": np.full(3, -1e12), "dc_levels_up": np.linspace(0, 1, 3), "torque_for_dc_up": zeros,
        "dc_levels_down": np.linspace(-1, 0, 3), "torque_for_dc_down": zeros, "V_dc": 48.0, "inertia": 0.0,
        "winding_K": np.full((3, 3), np.nan), "winding_tau": np.full((3, 3), np.nan),
        "magnet_K": np.full((3, 3), np.nan), "magnet_tau": np.full((3, 3), np.nan),
    }  # fmt: skip


def motor_tables(spec: VehicleSpec) -> dict:
    """The P4 motor's tables from its map file (through ``maps.io``), or the ideal machine."""
    if spec.rear_axle.motor_map == "ideal":
        return ideal_motor_tables()
    try:
        return read_map_file(spec.rear_axle.motor_map).lookup_tables()
    except MapFileError as e:
        raise SpecError(f"rear_axle.motor_map: {e} (a relative motor_map is relative to the vehicle spec's folder; "
                        "--motor-map overrides it)") from None


def build_plant(spec: VehicleSpec, motor: dict | None = None, engine: Engine = ENGINE_1_4_TURBO,
                engine_map: EngineMap | None = None, gearbox: Gearbox = GEARBOX_6AMT, belt: Belt | None = None,
                cell: CellTable = CELL_4AH4_NMC) -> Plant:  # fmt: skip
    """Tables and constants of the compiled model for this vehicle, from the component
    parameter sets (``vehicle.parameter_sets``; ``engine_map`` replaces the engine's fuel
    table, e.g. by a measured one)."""
    motor = motor_tables(spec) if motor is None else motor
    eng = engine
    engine = engine_map or EngineMap.from_engine(eng)
    belt = belt or replace(BELT_BSG, ratio=spec.p1f.belt_ratio, install_tension=spec.p1f.belt_install_tension)
    e_w0, e_dw = _regular(engine.speed)
    e_t0, e_dt = _regular(engine.torque)
    m_w0, m_dw = _regular(motor["speed"])
    m_t0, m_dt = _regular(motor["torque"])
    up0, dup = _regular(motor["dc_levels_up"])
    down0, ddown = _regular(motor["dc_levels_down"])
    c0, dc = _regular(cell.soc)
    ems = spec.ems
    return Plant(
        e_w0=e_w0, e_dw=e_dw, e_t0=e_t0, e_dt=e_dt, e_fuel=np.ascontiguousarray(engine.fuel_rate, float),
        e_tmax=np.asarray(engine.max_torque, float), e_drag=-np.asarray(engine.overrun_torque, float),
        e_idle_speed=eng.idle_speed, e_idle_fuel=eng.idle_fuel_rate, e_speed_max=eng.speed_max, e_inertia=eng.inertia,
        e_marginal_fuel=1.0 / (eng.willans_efficiency * GASOLINE_LHV), fuel_lhv=GASOLINE_LHV, fuel_density=GASOLINE_DENSITY,
        g_ratios=np.asarray(gearbox.ratios, float), g_final=gearbox.final_drive, g_eta=gearbox.efficiency_mesh_final,
        g_drag0=gearbox.drag_torque_0, g_drag_w=gearbox.drag_per_speed, g_up=gearbox.upshift_speed,
        g_down=gearbox.downshift_speed, g_shift_time=gearbox.shift_time,
        m_w0=m_w0, m_dw=m_dw, m_t0=m_t0, m_dt=m_dt, m_idc=np.ascontiguousarray(motor["i_dc"]),
        m_loss=np.ascontiguousarray(motor["p_thermal"]), m_tmax=np.ascontiguousarray(motor["torque_max"]),
        m_tmin=np.ascontiguousarray(motor["torque_min"]), m_up0=up0, m_dup=dup,
        m_t_up=np.ascontiguousarray(motor["torque_for_dc_up"]), m_down0=down0, m_ddown=ddown,
        m_t_down=np.ascontiguousarray(motor["torque_for_dc_down"]),
        m_K_w=np.ascontiguousarray(motor["winding_K"]), m_tau_w=np.ascontiguousarray(motor["winding_tau"]),
        m_K_m=np.ascontiguousarray(motor["magnet_K"]), m_tau_m=np.ascontiguousarray(motor["magnet_tau"]),
        m_vdc=float(motor["V_dc"]), m_inertia=float(motor["inertia"]), m_speed_max=float(motor["speed"][-1]),
        b_ratio=belt.ratio, b_radius=belt.crank_pulley_radius, b_tension=belt.install_tension,
        b_stiffness=belt.axial_stiffness, b_wrap=belt.friction_wrap, b_hysteresis=belt.hysteresis_fraction,
        b_inertia=spec.p1f.rotor_inertia,
        p1f_tmax=spec.p1f.max_torque, p1f_tmin=-spec.p1f.max_torque, p1f_pmax=spec.p1f.max_power,
        c_soc0=c0, c_dsoc=dc, c_voc=np.asarray(cell.voc, float), c_r_dis=np.asarray(cell.r_discharge, float),
        c_r_chg=np.asarray(cell.r_charge, float), c_i_dis=np.asarray(cell.i_discharge_max, float),
        c_i_chg=np.asarray(cell.i_charge_max, float), c_capacity_Ah=cell.capacity_Ah, c_series=float(cell.n_series),
        c_eta_charge=cell.eta_charge, c_K=cell.thermal_K, c_tau=cell.thermal_tau,
        ems_soc_trac_full=ems.soc_traction[0] / 100, ems_soc_trac_zero=ems.soc_traction[1] / 100,
        ems_soc_regen_full=ems.soc_regeneration[0] / 100, ems_soc_regen_zero=ems.soc_regeneration[1] / 100,
        ems_motor_full=ems.motor_temperature[0], ems_motor_zero=ems.motor_temperature[1],
        ems_batt_full=ems.battery_temperature[0], ems_batt_zero=ems.battery_temperature[1],
        ems_engine_min_off=ems.engine_min_on,
    )  # fmt: skip


def build_configs(spec: VehicleSpec, n: int = 1, **overrides) -> Configs:
    """``n`` configurations of this vehicle; keyword overrides (scalars or arrays of
    length n) set any :class:`~vehicle.model.Configs` field; ``strategy`` takes a registered
    strategy's name, or one name per configuration (``vehicle.strategies``)."""
    ch, ems = spec.chassis, spec.ems
    base = {
        "mass": ch.mass, "f0": ch.road_load_f0, "f1": ch.road_load_f1, "f2": ch.road_load_f2, "radius": ch.rolling_radius,
        "wheel_inertia": ch.wheel_inertia, "wheelbase": ch.wheelbase, "cg_to_front": ch.cg_to_front, "cg_height": ch.cg_height,
        "friction": ch.friction, "brake_split_rear": ch.brake_split_rear, "rear_ratio": spec.rear_axle.ratio,
        "rear_eta": spec.rear_axle.efficiency, "friction_brakes": 1.0, "start_stop": float(ems.start_stop),
        "ideal_p4": float(spec.rear_axle.motor_map == "ideal"), "ideal_p1f": float(spec.p1f.ideal),
        "max_electric_speed": ems.max_electric_speed, "n_parallel": float(spec.battery.n_parallel),
        "soc0": spec.battery.soc_initial, "aux_power": ems.aux_power, "kp": spec.driver.kp, "ki": spec.driver.ki,
        "coolant_temperature": spec.coolant_temperature, "battery_temperature0": spec.battery.temperature, "motor_rise0": 0.0,
        "track_above": 0.0, "brake_only": 0.0, "ecms_s": 2.5,
    }  # fmt: skip
    names = overrides.pop("strategy", ems.strategy)
    capabilities = set(strategies.CAPABILITIES)
    unknown = set(overrides) - (set(Configs._fields) - capabilities)
    if unknown:
        raise SpecError(f"unknown configuration field(s) {sorted(unknown)}; allowed: strategy, "
                        f"{', '.join(f for f in Configs._fields if f not in capabilities)}")  # fmt: skip
    base.update(overrides)
    base.update(strategies.config_fields(names, n, overrides.get("clutch_open_braking", float(ems.clutch_open_braking))))
    return Configs(*(np.ascontiguousarray(np.broadcast_to(np.asarray(base[f], float), (n,))) for f in Configs._fields))
