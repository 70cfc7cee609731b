"""The orchestrator: the only place that knows the order of the stages and combines their
results.

design spec:  requirements (3.2) -> sizing (3.4) -> winding and electrical parameters
              (3.5.3) -> meshes, masses and inertia -> the dq machine -> field weakening and
              maps (3.5.2, 3.5.4) -> thermal (3.6)
machine spec: the machine from its parameters -> field weakening and maps

Each stage is a function of the spec and of earlier stages' results that returns its own
frozen result (:class:`RequirementsStage` ... :class:`ThermalStage`) and writes into nothing
it was given. :func:`run_design` runs them in order (``stop_after`` ends the run after a
named stage), adds the report data (:mod:`motor_design.analysis`) and returns one frozen
:class:`DesignResult`. The CLI and the notebooks call :func:`run_design`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from types import MappingProxyType, SimpleNamespace
from typing import Callable, Mapping

import numpy as np

from maps.schema import LOSS_COMPONENTS, OperatingMaps
from thermal.network import CoolingData, MachineThermalData, build_network
from thermal.ratings import DemagCheck, demagnetization_check
from thermal.stage import ThermalResult, run_thermal

from . import analysis
from .field_weakening import IRON_FIELDS, DQMachine, base_speed, envelope
from .flux_map import FluxMapMachine, flux_map_machine
from .geometry import MachineMesh, build_meshes, cross_section
from .materials import STEELS
from .operating_maps import build_maps
from .parameters import (
    ElectricalParameters, electrical_parameters, magnet_eddy_loss, optimise_magnet_length, turns_for_base_speed,
)  # fmt: skip
from .requirements import CycleDemand, Requirements, derive_requirements
from .sizing import DesignError, Geometry, SizingInputs, size_rotor, sizing_inputs_from_spec
from .spec import MachineSpec, Spec
from .winding import WindingLayout

__all__ = [
    "DesignResult", "run_design", "STAGES", "MACHINE_STAGES", "dq_machine_from_design", "dq_machine_from_params",
    "thermal_data_from_design", "cooling_data", "maps_copper_temperature", "rpm",
    "RequirementsStage", "SizingStage", "WindingStage", "GeometryStage", "MachineStage", "MapsStage", "ThermalStage",
    "requirements_stage", "sizing_stage", "winding_stage", "geometry_stage", "machine_stage", "machine_stage_from_params",
    "maps_stage", "thermal_stage", "maps_for_file", "FemStage", "fem_stage",
]  # fmt: skip

STAGES = ("requirements", "sizing", "winding", "geometry", "maps", "thermal")
MACHINE_STAGES = ("machine", "maps")
DEMAG_COLD_C = 20.0  # degC, the cold magnet of the demagnetization check


# --------------------------------------------------------------------------- stage results


@dataclass(frozen=True, eq=False)
class RequirementsStage:
    requirements: Requirements
    demand: CycleDemand


@dataclass(frozen=True, eq=False)
class SizingStage:
    inputs: SizingInputs
    geometry: Geometry  # as root-found (initial magnet length)


@dataclass(frozen=True, eq=False)
class WindingStage:
    inputs: SizingInputs  # after the magnet-length optimum
    geometry: Geometry  # final
    layout: WindingLayout
    turns_rule: tuple  # (N, a) the base-speed rule chooses
    turns_exact: float
    parameters: ElectricalParameters
    warnings: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class GeometryStage:
    mesh: MachineMesh


@dataclass(frozen=True, eq=False)
class MachineStage:
    machine: DQMachine
    attrs: Mapping  # the /machine attributes of the map file


@dataclass(frozen=True, eq=False)
class MapsStage:
    maps: OperatingMaps  # as built: no magnet loss, no /thermal


@dataclass(frozen=True, eq=False)
class ThermalStage:
    thermal: ThermalResult
    p_magnet: np.ndarray  # (n_speed, n_torque) W, NaN where infeasible
    iron_teeth_fraction: float  # share of the iron loss in the teeth
    copper_reference_C: float  # the maps' copper temperature
    demag: tuple[DemagCheck, ...]
    demag_labels: tuple[str, ...]  # what each check takes


@dataclass(frozen=True, eq=False)
class FemStage:
    """The finite-element check (issue 17): the field solution's results and, when the spec
    asks, the seed's Table 3.14 machine beside its Table 3.10."""

    result: object  # motor_design.fem.study.FEMResult
    compared: dict  # quantity -> {fem, analytic, rel_diff}
    seed: dict | None
    machine: FluxMapMachine | None = None  # with fem.operating_maps: the field solution's flux-map machine
    maps: OperatingMaps | None = None  # ... its operating maps (maps_fem.h5)
    maps_compared: dict | None = None  # ... against the analytic maps: quantity -> {fem, analytic, rel_diff}
    analytic_maps: OperatingMaps | None = None  # the maps stage's, for the comparison figure


# --------------------------------------------------------------------------- the result


@dataclass(frozen=True, eq=False)
class DesignResult:
    """Everything the design stages produce. Fields are None (or empty) for stages not run.

    ``maps`` are the maps of the map file: the maps stage's, with the thermal stage's
    ``p_magnet`` and ``/thermal`` once it ran. ``stage_results`` holds each stage's own result
    by name, ``report`` the report data (:class:`motor_design.analysis.ReportData`).
    """

    spec: Spec | MachineSpec
    spec_text: str = ""
    requirements: Requirements | None = None
    demand: CycleDemand | None = None
    sizing_inputs: SizingInputs | None = None
    geometry_sized: Geometry | None = None  # as root-found (initial magnet length)
    geometry: Geometry | None = None  # final, after the magnet-length optimum
    layout: WindingLayout | None = None
    turns_rule: tuple | None = None  # (N, a) the base-speed rule chooses
    turns_exact: float | None = None
    parameters: ElectricalParameters | None = None
    mesh: MachineMesh | None = None
    machine: DQMachine | None = None
    maps: OperatingMaps | None = None
    thermal: ThermalResult | None = None
    demag: tuple[DemagCheck, ...] = ()
    demag_labels: tuple[str, ...] = ()  # what each demagnetization check takes
    thermal_reference: analysis.ThermalReference | None = None  # comparison points
    stages_run: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    report: analysis.ReportData = field(default_factory=analysis.ReportData)
    stage_results: Mapping = field(default_factory=lambda: MappingProxyType({}))
    headline: dict = field(default_factory=dict)  # continuous rating, demagnetization, back-EMF (analysis.headline_findings)
    fem: FemStage | None = None

    def summary(self) -> dict:
        """A JSON-serialisable summary (SI units)."""
        out: dict = {"name": self.spec.name, "stages": list(self.stages_run), "units": "SI", "warnings": list(self.warnings)}
        if self.requirements:
            out["requirements"] = self.requirements.to_dict()
            out["requirements"]["checks"] = self.requirements.checks
        if self.geometry_sized:
            out["geometry_sized"] = self.geometry_sized.to_dict()
        if self.geometry:
            out["geometry"] = self.geometry.to_dict()
        if self.layout:
            out["winding"] = {
                "coil_pitch": self.layout.coil_pitch,
                "coil_phase": "".join("ABC"[i] for i in self.layout.coil_phase),
                "coil_sign": self.layout.coil_sign.tolist(),
                "winding_factor": float(self.layout.winding_factor()),
                "turns_rule": self.turns_rule,
                "turns_exact": self.turns_exact,
            }
        if self.parameters:
            out["parameters"] = self.parameters.to_dict()
        if self.mesh:
            out["mass"] = self.mesh.to_dict()
        if self.maps is not None:
            r = self.report.maps
            out["maps"] = {
                # SI like the rest of design.json, except the current density, whose unit its key names
                "machine": {("J_max_A_per_mm2" if k_ == "J_max" else k_): (v.item() if hasattr(v, "item") else v)
                            for k_, v in self.maps.machine.items()},
                "peak_torque": r.peak_torque,
                "continuous_torque": r.continuous_torque,
                "peak_power": r.peak_power,
                "continuous_power": r.continuous_power,
                "torque_at_max_speed": r.torque_at_max_speed,
                "base_speed_peak": r.base_speeds.peak,
                "base_speed_continuous": r.base_speeds.continuous,
                "speed_max": r.speed_max,
                "feasible_fraction": r.feasible_fraction,
            }
        for k_, v in self.headline.items():  # the thermal rating, demagnetization and back-EMF findings
            out[k_] = _plain(v)
        return out


def _plain(x):
    """JSON types for design.json (arrays as lists, numpy scalars as numbers)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    return x.item() if hasattr(x, "item") else x


# --------------------------------------------------------------------------- models


def _dq_machine(spec: Spec, g: Geometry, e: ElectricalParameters, speed_max_default: float) -> DQMachine:
    steel = spec.motor.steel_material()
    yoke_area = np.pi * (g.R_so**2 - g.R_sb**2)
    teeth_area = cross_section(g).stator.area - yoke_area
    rho = steel.density * g.stacking_factor * g.L
    ind = e.inductance
    t_cu = maps_copper_temperature(spec, e)
    R_s = e.R_s * spec.motor.conductor_material().resistivity(t_cu) / spec.motor.conductor_material().resistivity(e.resistance_temperature_C)
    return DQMachine(
        pole_pairs=e.pole_pairs, R_s=R_s, L_d=e.L_d, L_q=e.L_q, psi_m=e.psi_m, V_max=e.V_max, i_max=e.i_max,
        current_density_max=spec.motor.current_density_peak,
        speed_max=spec.maps.speed_max or speed_max_default,
        mass_teeth=teeth_area * rho, mass_yoke=yoke_area * rho, B_teeth=g.B_tooth, B_yoke=g.B_back_iron,
        magnetizing_fraction=(ind.air_gap_fundamental + ind.air_gap_harmonic) / ind.total,
        k_h=steel.k_h, alpha=steel.alpha, k_e=steel.k_e, k_a=steel.k_a,
    )  # fmt: skip


def dq_machine_from_design(res: DesignResult) -> DQMachine:
    """The dq model of a designed machine, iron masses and no-load flux densities included."""
    return _dq_machine(res.spec, res.geometry, res.parameters, res.requirements.max_speed)


def maps_copper_temperature(spec, parameters) -> float:
    """Winding temperature [degC] at which the maps take the phase resistance."""
    t = spec.maps.copper_temperature_C
    return parameters.resistance_temperature_C if t is None else float(t)


def dq_machine_from_params(spec: MachineSpec) -> DQMachine | FluxMapMachine:
    """The dq model of a machine given by its parameters, or the flux-map machine of its
    tables (``machine.flux_map``)."""
    p, sup = spec.machine, spec.supply
    iron = {}
    if p.iron is not None:
        st = spec.machine.iron
        steel = STEELS[st.steel]
        iron = dict(
            mass_teeth=st.teeth_mass_kg, mass_yoke=st.yoke_mass_kg, B_teeth=st.B_teeth_T, B_yoke=st.B_yoke_T,
            magnetizing_fraction=st.magnetizing_fraction, k_h=steel.k_h, alpha=steel.alpha, k_e=steel.k_e, k_a=steel.k_a,
        )  # fmt: skip
    if p.flux_map is not None:
        t, L_ew = p.flux_map.tables, p.flux_map.end_winding_inductance
        source = t["source"] + (f", end winding {1e6 * L_ew:g} uH added" if L_ew else "")
        given = SimpleNamespace(pole_pairs=p.pole_pairs, R_s=p.R_s, V_max=sup.phase_voltage_peak, i_max=np.sqrt(2) * p.current_rms_peak_A,
                                current_density_max=p.current_density_peak, speed_max=p.speed_max,
                                **{**{k: getattr(DQMachine, k) for k in IRON_FIELDS}, **iron})  # fmt: skip
        try:
            return flux_map_machine(t, given, L_ew, source)
        except ValueError as e:  # tables that do not cover the current limit, a magnet not on +d
            raise DesignError(f"machine.flux_map: {e}") from None
    k = p.inductance_scale
    return DQMachine(
        pole_pairs=p.pole_pairs, R_s=p.R_s, L_d=k * p.L_d, L_q=k * p.L_q, psi_m=p.psi_m,
        V_max=sup.phase_voltage_peak, i_max=np.sqrt(2) * p.current_rms_peak_A,
        current_density_max=p.current_density_peak, speed_max=p.speed_max, **iron,
    )  # fmt: skip


def _thermal_data(spec: Spec, g: Geometry, e: ElectricalParameters, mesh: MachineMesh, m: DQMachine) -> MachineThermalData:
    w_c = float(g.slot_width(g.R_sb - g.d_3 / 2)) / 2
    cu_total = mesh.masses()["coils"]
    active = cu_total * g.L / (g.L + e.end_turn_length)
    return MachineThermalData(
        slots=g.slots, R_ro=g.R_ro, R_ri=g.R_ri, R_si=g.R_si, R_sb=g.R_sb, R_so=g.R_so, L=g.L, g=g.g, l_m=g.l_m,
        w_tb=g.w_tb, w_bi=g.w_bi, d_3=g.d_3, A_s=g.A_s, w_c=w_c, alpha_m=g.alpha_m, l_et=e.end_turn_length,
        packing_factor=g.packing_factor, k_steel=spec.motor.steel_material().conductivity_thermal,
        stacking_factor=g.stacking_factor, mass_teeth=m.mass_teeth, mass_yoke=m.mass_yoke,
        mass_magnets=mesh.masses()["magnets"], mass_rotor_core=mesh.masses()["rotor_core"],
        mass_shaft=mesh.masses()["shaft"], mass_copper_active=active, mass_copper_end=cu_total - active,
    )  # fmt: skip


def thermal_data_from_design(res: DesignResult) -> MachineThermalData:
    """What the thermal network needs from a designed machine."""
    return _thermal_data(res.spec, res.geometry, res.parameters, res.mesh, res.machine)


def cooling_data(spec) -> CoolingData:
    c = spec.cooling
    return CoolingData(
        coolant_inlet_C=c.coolant_inlet_C, coolant_flow=c.coolant_flow, ambient_air_C=c.ambient_air_C,
        winding_limit_C=c.winding_limit_C, magnet_limit_C=c.magnet_limit_C, housing_thickness=c.housing_thickness,
        jacket_channel_width=c.jacket_channel_width, jacket_channel_height=c.jacket_channel_height,
        jacket_coverage=c.jacket_coverage, air_speed=c.air_speed_m_s, emissivity=c.emissivity,
        resin_conductivity=c.resin_conductivity_W_mK, liner_thickness=c.liner_thickness,
        liner_conductivity=c.liner_conductivity_W_mK, interface_gap=c.interface_gap,
        bearing_resistance=c.bearing_resistance_K_W,
    )  # fmt: skip


# --------------------------------------------------------------------------- the stages


def requirements_stage(spec: Spec) -> RequirementsStage:
    """Seed 3.2: motor power and torque along the cycle, the requirements and their checks."""
    return RequirementsStage(*derive_requirements(spec.vehicle, spec.duty, spec.motor.design_torque))


def sizing_stage(spec: Spec, req: RequirementsStage) -> SizingStage:
    """Seed 3.4: Hanselman's magnetic circuit, the rotor radius for the design torque."""
    inputs = sizing_inputs_from_spec(spec.motor)
    return SizingStage(inputs, size_rotor(inputs, req.requirements.design_torque))


def winding_stage(spec: Spec, req: RequirementsStage, siz: SizingStage) -> WindingStage:
    """Seed 3.5.3: the magnet length of the eq 3.88 optimum, the turns for the base speed,
    psi_m, L_d = L_q and R_s."""
    m, target = spec.motor, req.requirements.base_speed
    inputs, geom, layout = siz.inputs, siz.geometry, siz.inputs.layout
    if m.optimise_magnet_length:
        inputs, geom = optimise_magnet_length(inputs, geom, layout)
    args = dict(
        conductor=m.conductor_material(),
        recoil_permeability=inputs.magnet.recoil_permeability,
        current_density_peak=m.current_density_peak,
        current_density_continuous=m.current_density_continuous,
        V_max=spec.supply.phase_voltage_peak,
        temperature_C=m.resistance_temperature_C,
        target_base_speed=target,
    )
    one = electrical_parameters(geom, layout, 1, **args)
    rule = turns_for_base_speed(one.turns_exact, layout)
    turns, paths = (m.turns_per_coil, m.parallel_paths or 1) if m.turns_per_coil is not None else rule
    e = electrical_parameters(geom, layout, turns, parallel_paths=paths, **args)
    warnings = []
    if e.base_speed < target * (1 - 1e-9):
        warnings.append(
            f"base speed {e.base_speed * 30 / np.pi:.0f} rpm with N = {turns}, a = {paths} is below the target "
            f"{target * 30 / np.pi:.0f} rpm (the rule would take N/a <= {one.turns_exact:.3f})"
        )
    b_max = inputs.steel.max_flux_density
    if max(geom.B_tooth, geom.B_back_iron) > 1.02 * b_max:
        warnings.append(
            f"after lengthening the magnet the teeth carry {geom.B_tooth:.2f} T and the back iron "
            f"{geom.B_back_iron:.2f} T, above B_max = {b_max:g} T: the linear magnetic circuit overstates psi_m"
        )
    return WindingStage(inputs, geom, layout, rule, one.turns_exact, e, tuple(warnings))


def geometry_stage(spec: Spec, win: WindingStage) -> GeometryStage:
    """Meshes of the parts, their masses and the rotor inertia."""
    m = spec.motor
    return GeometryStage(build_meshes(win.geometry, win.inputs.magnet, m.steel_material(), m.conductor_material()))


def machine_stage(spec: Spec, req: RequirementsStage, win: WindingStage, geo: GeometryStage) -> MachineStage:
    """The dq model of the designed machine and its map-file attributes."""
    g, e, mesh = win.geometry, win.parameters, geo.mesh
    attrs = {"phases": 3, "modulation": spec.supply.modulation}
    attrs.update(
        slots=g.slots, turns=e.turns_per_coil, parallel_paths=e.parallel_paths, winding_factor=g.k_w1,
        resistance_temperature_C=maps_copper_temperature(spec, e), D_so=2 * g.R_so, D_ro=2 * g.R_ro, D_si=2 * g.R_si,
        L_stack=g.L, g=g.g, l_m=g.l_m, w_tb=g.w_tb, w_bi=g.w_bi, A_slot=g.A_s, source="designed",
    )  # fmt: skip
    attrs.update(mass=mesh.mass, inertia=mesh.rotor_inertia)
    return MachineStage(_dq_machine(spec, g, e, req.requirements.max_speed), MappingProxyType(attrs))


def machine_stage_from_params(spec: MachineSpec) -> MachineStage:
    """The dq model of a machine given by its parameters, and its map-file attributes."""
    p = spec.machine
    attrs = {"phases": 3, "modulation": spec.supply.modulation}
    attrs.update(mass=p.mass_kg, inertia=p.inertia_kg_m2, source="given by its parameters", notes=p.notes)
    return MachineStage(dq_machine_from_params(spec), MappingProxyType(attrs))


def _magnet_loss_model(spec: Spec, win: WindingStage):
    """The magnet eddy-current loss (W over (speed, peak current) arrays) the spec selects, or
    None when it is not modelled."""
    if spec.cooling.magnet_loss_model != "harmonic_estimate":
        return None
    g, e, mag = win.geometry, win.parameters, win.inputs.magnet

    def loss(speed, current):
        return magnet_eddy_loss(g, win.layout, e.turns_series, mag.resistivity, mag.recoil_permeability, speed, current,
                                segments_circumferential=spec.motor.magnet_segments_circumferential,
                                segments_axial=spec.motor.magnet_segments_axial)  # fmt: skip

    return loss


def maps_stage(spec: Spec | MachineSpec, mach: MachineStage, win: WindingStage | None = None) -> MapsStage:
    """Seed 3.5.2, 3.5.4: torque envelopes and maps over (speed, signed torque), every loss
    (copper, iron and, for a designed machine whose spec models it, magnet) in ``p_loss``."""
    return MapsStage(_maps_of(spec, mach.machine, dict(mach.attrs), win))


def _maps_of(spec: Spec | MachineSpec, m, attrs: dict, win: WindingStage | None) -> OperatingMaps:
    """The operating maps of machine ``m`` (linear dq or flux-map) on the spec's grid."""
    if isinstance(spec, MachineSpec):
        j_cont = spec.machine.current_density_peak * spec.machine.current_rms_continuous_A / spec.machine.current_rms_peak_A
        magnet = None
    else:
        j_cont = spec.motor.current_density_continuous
        magnet = _magnet_loss_model(spec, win)
    return build_maps(
        m, spec.supply.dc_voltage, spec.maps.current_density_list(m.current_density_max), j_cont,
        n_speed=spec.maps.n_speed, n_torque=spec.maps.n_torque, machine_attrs=attrs, magnet_loss=magnet,
    )  # fmt: skip


def thermal_stage(spec: Spec, win: WindingStage, geo: GeometryStage, mach: MachineStage, maps: MapsStage) -> ThermalStage:
    """Seed 3.6: the network, the magnet loss, K/tau maps, ratings and the demagnetization
    checks. Reads the maps stage's maps and writes nothing into them."""
    sp, m, mp, g, e, c = spec, mach.machine, maps.maps, win.geometry, win.parameters, spec.cooling
    net = build_network(_thermal_data(sp, g, e, geo.mesh, m), cooling_data(sp))
    p_mag = np.nan_to_num(mp.grid["p_magnet"])  # the maps stage's magnet loss (zero where not modelled)
    bt, by = m.mass_teeth * m.B_teeth**2, m.mass_yoke * m.B_yoke**2
    f_t, ref_C = bt / (bt + by), maps_copper_temperature(sp, e)
    attrs = dict(coolant_inlet=c.coolant_inlet_C, coolant_flow=c.coolant_flow * 60e3, ambient_air=c.ambient_air_C,
                 coolant_inlet_units="degC", coolant_flow_units="l/min", magnet_loss_model=c.magnet_loss_model,
                 loss_basis=np.array(LOSS_COMPONENTS, dtype=object))  # K multiplies p_copper + p_iron + p_magnet = p_loss  # fmt: skip
    th = run_thermal(net, mp, p_mag, f_t, ref_C, c.winding_limit_C, c.magnet_limit_C, attrs, start_C=c.start_temperature_C)
    demag, labels = _demagnetization(spec, win, m, mp)
    return ThermalStage(th, np.where(mp.feasible, p_mag, np.nan), f_t, ref_C, demag, labels)


def _demagnetization(spec: Spec, win: WindingStage, m: DQMachine, mp: OperatingMaps):
    """Deepest field weakening of the peak envelope, cold and at the magnet limit, and the
    short circuits at the magnet limit: the steady one draws psi_m / L_d on the d axis, the
    first peak of a sudden three-phase short circuit up to about twice that (R_s << w L)."""
    g, e, mag, hot = win.geometry, win.parameters, win.inputs.magnet, spec.cooling.magnet_limit_C
    i_d = float(np.min(envelope(m, mp.speed).i_d))
    args = dict(remanence=mag.remanence, temp_coeff_Br=mag.temp_coeff_Br, coercivity_intrinsic=mag.coercivity_intrinsic,
                temp_coeff_HcJ=mag.temp_coeff_HcJ, recoil_permeability=mag.recoil_permeability, magnet_length=g.l_m,
                gap_carter=g.k_c * g.g, concentration_factor=g.C_phi, winding_factor=g.k_w1, turns_series=e.turns_series,
                pole_pairs=e.pole_pairs)  # fmt: skip
    cases = [(DEMAG_COLD_C, i_d, "deepest field weakening of the envelope"), (hot, i_d, "deepest field weakening of the envelope")]
    i_sc = m.psi_m / m.L_d
    cases += [(hot, -i_sc, "steady short circuit"), (hot, -2 * i_sc, "sudden short circuit, first peak")]
    demag = tuple(demagnetization_check(t, i_d=i, **args) for t, i, _ in cases)
    return demag, tuple(label for *_, label in cases)


def maps_for_file(maps: MapsStage, thermal: ThermalStage | None) -> OperatingMaps:
    """The maps of the map file: the maps stage's, with the thermal stage's magnet loss and
    /thermal group once it ran (a new object; the maps stage's output is left as it is)."""
    mp = maps.maps
    if thermal is None:
        return mp
    return replace(mp, thermal=thermal.thermal.maps)


# --------------------------------------------------------------------------- the orchestrator


def _noop(_stage: str) -> None:
    pass


def fem_flux_map_machine(flux_maps: dict, m: DQMachine, end_winding: float, source: str) -> FluxMapMachine:
    """The flux-map machine of a field solution's flux-linkage maps (``FEMResult.maps``): the
    tables plus the end winding's linear inductance, which a 2D field has not; resistance,
    limits and iron data those of the dq machine ``m``."""
    return flux_map_machine(flux_maps, m, end_winding, source)


def compare_maps(fem: OperatingMaps, analytic: OperatingMaps, fem_machine: FluxMapMachine, machine: DQMachine) -> dict:
    """The operating maps of the field solution against the analytic ones: envelope torques and
    powers, the base speed at i_max (each model's own, to 1e-9), and the efficiency where both
    are feasible."""
    from . import flux_map
    from .fem.study import compared

    base = {"fem": flux_map.base_speed(fem_machine), "analytic": base_speed(machine)}
    out = {}
    for name, mp in (("fem", fem), ("analytic", analytic)):
        kp, kc = mp.envelope_row(mp.current_density_peak), mp.envelope_row(mp.current_density_continuous)
        e = mp.envelope
        out[name] = {
            "peak_torque": float(np.nanmax(e["torque_max"][kp])), "peak_generating_torque": float(np.nanmin(e["torque_min"][kp])),
            "peak_power": float(np.nanmax(e["power_max"][kp])), "torque_at_max_speed": float(np.nan_to_num(e["torque_max"][kp][-1])),
            "continuous_current_torque": float(np.nanmax(e["torque_max"][kc])), "base_speed": base[name],
            "max_efficiency": float(np.nanmax(mp.grid["efficiency"])),
            "feasible_fraction": float(np.mean(mp.feasible)),
        }  # fmt: skip
    both = fem.feasible & analytic.feasible & np.isfinite(fem.grid["efficiency"]) & np.isfinite(analytic.grid["efficiency"])
    res = {k: compared(out["fem"][k], out["analytic"][k]) for k in out["fem"]}
    d = (fem.grid["efficiency"] - analytic.grid["efficiency"])[both]
    res["efficiency_difference_mean"] = float(np.mean(d)) if d.size else float("nan")
    res["efficiency_difference_min"] = float(np.min(d)) if d.size else float("nan")
    res["efficiency_difference_max"] = float(np.max(d)) if d.size else float("nan")
    return res


def fem_stage(spec: Spec, win: WindingStage, progress: Callable[[str], None] = _noop, mach: MachineStage | None = None,
              maps: MapsStage | None = None) -> FemStage:
    """The 2D finite-element check of the designed machine (``motor_design.fem``): its
    field solution beside the analytic psi_m, L_d, L_q and torque the maps are built on; with
    ``fem.operating_maps`` (and the machine and maps stages given) also the operating maps of
    the field solution's flux-linkage maps, beside the analytic ones."""
    from .fem.magnetostatics import steel_curve
    from .fem.study import FEMSettings, compared, run_fem, seed_table_3_14

    f, m, e = spec.fem, spec.motor, win.parameters
    st = FEMSettings(size=f.mesh_size, gap_layers=f.gap_layers, no_load_positions=f.no_load_positions,
                     cogging_positions=f.cogging_positions, angles=f.current_angles, ripple_positions=f.ripple_positions,
                     map_points=f.map_points, map_positions=f.map_positions, magnetisation=f.magnetisation)  # fmt: skip
    try:
        curve = steel_curve(m.steel_material(), win.inputs.stacking_factor)
        res = run_fem(win.geometry, win.layout, e.turns_per_coil, e.parallel_paths, win.inputs.magnet, curve, e.i_max,
                      e.i_cont, st, f.magnet_temperature_C, progress=lambda what: progress(f"fem: {what}"))  # fmt: skip
    except (ValueError, RuntimeError) as exc:  # a setting the machine cannot take, a solve that did not converge
        raise DesignError(f"fem: {exc}") from exc
    ind, mp = res.inductance, res.maps
    L_2d = e.L_d - e.inductance.end_winding  # the analytic inductance less its end winding, which 2D has not
    cmp = {
        "psi_m": compared(res.psi_m, e.psi_m),
        "L_d_incremental": compared(ind["L_d_incremental_zero"], L_2d),
        "L_q_incremental": compared(ind["L_q_incremental_zero"], L_2d),
        "L_d_apparent_peak_current": compared(ind["L_d_apparent_peak"], L_2d),
        "L_q_apparent_peak_current": compared(ind["L_q_apparent_peak"], L_2d),
        # linear iron: the analytic model's own assumption
        "psi_m_linear_iron": compared(ind["linear_iron"]["psi_m"], e.psi_m),
        "L_d_linear_iron": compared(ind["linear_iron"]["L_d"], L_2d),
        "torque_peak_current": compared(res.ripple["mean"], e.torque_dq_peak),
        "torque_continuous_current": compared(float(np.max(res.torque_angle[float(e.i_cont)]["torque"])),
                                              1.5 * e.pole_pairs * e.psi_m * e.i_cont),
        "torque_maxwell_vs_arkkio": compared(res.ripple["maxwell_mean"], res.ripple["mean"]),
        "torque_dq_vs_arkkio_peak_q": compared(float(mp["torque_dq"][-1, -1]), float(mp["torque_arkkio"][-1, -1])),
    }  # fmt: skip
    seed = None
    if f.seed_reference:
        args = dict(current_density_peak=m.current_density_peak, current_density_continuous=m.current_density_continuous,
                    V_max=spec.supply.phase_voltage_peak, temperature_C=m.resistance_temperature_C)  # fmt: skip
        try:
            seed = seed_table_3_14(win.inputs, win.layout, m.conductor_material(), args, curve, st,
                                   progress=lambda what: progress(f"fem: {what}"))  # fmt: skip
        except (ValueError, RuntimeError) as exc:
            raise DesignError(f"fem.seed_reference: {exc}") from exc
    if not (f.operating_maps and mach is not None and maps is not None):
        return FemStage(res, cmp, seed)
    progress("fem: operating maps from the flux-linkage maps")
    source = (f"2D field solution (motor_design.fem), {mp['psi_d'].shape[0]} x {mp['psi_d'].shape[1]} currents, "
              f"{len(mp['positions'])} rotor positions averaged, magnets at {f.magnet_temperature_C:g} degC, "
              f"end winding {1e6 * e.inductance.end_winding:.2f} uH added")  # fmt: skip
    try:
        fm = fem_flux_map_machine(mp, mach.machine, e.inductance.end_winding, source)
        attrs = dict(mach.attrs) | {"source": "designed; maps from the 2D field solution's flux-linkage maps"}
        fmaps = _maps_of(spec, fm, attrs, win)
    except (ValueError, RuntimeError) as exc:
        raise DesignError(f"fem.operating_maps: {exc}") from exc
    return FemStage(res, cmp, seed, fm, fmaps, compare_maps(fmaps, maps.maps, fm, mach.machine), maps.maps)


def _design_stages(spec: Spec, progress, fem: bool = False):
    """The design stages in their order: (stage name, {result name: result})."""
    progress("requirements")
    req = requirements_stage(spec)
    yield "requirements", {"requirements": req}
    progress("sizing")
    siz = sizing_stage(spec, req)
    yield "sizing", {"sizing": siz}
    progress("winding")
    win = winding_stage(spec, req, siz)
    yield "winding", {"winding": win}
    progress("geometry")
    geo = geometry_stage(spec, win)
    yield "geometry", {"geometry": geo}
    mach = machine_stage(spec, req, win, geo)
    progress("maps")
    mp = maps_stage(spec, mach, win)
    yield "maps", {"machine": mach, "maps": mp}
    progress("thermal")
    yield "thermal", {"thermal": thermal_stage(spec, win, geo, mach, mp)}
    if fem:
        progress("fem")
        yield "fem", {"fem": fem_stage(spec, win, progress, mach, mp)}


def _machine_stages(spec: MachineSpec, progress):
    progress("machine")
    mach = machine_stage_from_params(spec)
    yield "machine", {"machine": mach}
    progress("maps")
    yield "maps", {"maps": maps_stage(spec, mach)}


def _fields(st: dict) -> dict:
    """The :class:`DesignResult` fields of the stage results ``st``."""
    f: dict = {}
    if "requirements" in st:
        f.update(requirements=st["requirements"].requirements, demand=st["requirements"].demand)
    if "sizing" in st:
        f.update(sizing_inputs=st["sizing"].inputs, geometry_sized=st["sizing"].geometry)
    if "winding" in st:
        w = st["winding"]
        f.update(sizing_inputs=w.inputs, geometry=w.geometry, layout=w.layout, turns_rule=w.turns_rule,
                 turns_exact=w.turns_exact, parameters=w.parameters, warnings=w.warnings)  # fmt: skip
    if "geometry" in st:
        f.update(mesh=st["geometry"].mesh)
    if "machine" in st:
        f.update(machine=st["machine"].machine)
    th = st.get("thermal")
    if "maps" in st:
        f.update(maps=maps_for_file(st["maps"], th))
    if th is not None:
        f.update(thermal=th.thermal, demag=th.demag, demag_labels=th.demag_labels)
    if "fem" in st:
        f.update(fem=st["fem"])
    return f


def _combine(spec, spec_text: str, stages_run: tuple, st: dict) -> DesignResult:
    """One :class:`DesignResult` from the stage results ``st``, with the report data of
    what they hold (the maps' report data from the maps of the file)."""
    f = _fields(st)
    g, m, mp, th = f.get("geometry"), f.get("machine"), f.get("maps"), st.get("thermal")
    maps_report = None if mp is None else analysis.maps_report(m, mp)
    report = analysis.ReportData(
        requirements=analysis.requirements_report(spec) if "requirements" in st else None,
        cross_section=None if g is None else cross_section(g),
        fundamental_ratio=None if g is None else analysis.fundamental_ratio(g),
        maps=maps_report,
        thermal=None if th is None else analysis.thermal_summary(m, mp, th.thermal),
    )
    if th is not None:
        f["thermal_reference"] = analysis.thermal_reference(
            spec, g, mp, th.thermal, th.iron_teeth_fraction, th.copper_reference_C, maps_report
        )
    if m is not None and mp is not None:  # the worst news first
        head = analysis.headline_findings(f.get("requirements"), m, mp, f.get("thermal"), f.get("demag", ()),
                                          f.get("demag_labels", ()), float(mp.machine.get("V_dc", np.nan)) if mp.machine else None)  # fmt: skip
        f["warnings"] = head.warnings + tuple(f.get("warnings", ()))
        f["headline"] = head.data
    return DesignResult(spec=spec, spec_text=spec_text, stages_run=stages_run, report=report,
                        stage_results=MappingProxyType(dict(st)), **f)  # fmt: skip


def run_design(
    spec: Spec | MachineSpec,
    spec_text: str = "",
    stop_after: str | None = None,
    progress: Callable[[str], None] = _noop,
    fem: bool | None = None,
) -> DesignResult:
    """Run the design stages on a validated spec; ``fem``: also the finite-element check
    (default: the spec's ``fem.enabled``; a machine spec has no geometry for it).

    Raises
    ------
    DesignError
        If the design cannot meet its targets (the message names the quantity).
    """
    machine = isinstance(spec, MachineSpec)
    stages = MACHINE_STAGES if machine else STAGES + ("fem",)
    if stop_after is not None and stop_after not in stages:
        raise ValueError(f"stop_after = {stop_after!r}; allowed: {', '.join(stages)}")
    results: dict = {}
    run: list = []
    with_fem = (not machine) and (spec.fem.enabled if fem is None else bool(fem))
    gen = _machine_stages(spec, progress) if machine else _design_stages(spec, progress, with_fem)
    for name, out in gen:
        results.update(out)
        run.append(name)
        if name == stop_after:
            break
    return _combine(spec, spec_text, tuple(run), results)


def rpm(speed_rad_s):
    """rad/s -> rpm, for reports."""
    return np.asarray(speed_rad_s) * 30.0 / np.pi
