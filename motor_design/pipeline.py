"""The orchestrator: the only place that knows the order of the stages.

design spec:  requirements (3.2) -> sizing (3.4) -> winding and electrical parameters
              (3.5.3) -> meshes, masses and inertia -> field weakening and maps (3.5.2, 3.5.4)
machine spec: the machine from its parameters -> field weakening and maps

The CLI and the notebooks call :func:`run_design`; ``stop_after`` ends the run after a named
stage.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from maps.build import build_maps
from maps.schema import OperatingMaps

from .field_weakening import DQMachine
from .field_weakening import base_speed as fw_base_speed
from .geometry import MachineMesh, build_meshes, cross_section
from .materials import STEELS
from .parameters import ElectricalParameters, electrical_parameters, optimise_magnet_length, turns_for_base_speed
from .requirements import CycleDemand, Requirements, derive_requirements
from .sizing import Geometry, SizingInputs, size_rotor, sizing_inputs_from_spec
from .spec import MachineSpec, Spec
from .winding import WindingLayout

__all__ = ["DesignResult", "run_design", "STAGES", "MACHINE_STAGES", "dq_machine_from_design", "dq_machine_from_params"]

STAGES = ("requirements", "sizing", "winding", "geometry", "maps")
MACHINE_STAGES = ("machine", "maps")


@dataclass
class DesignResult:
    """Everything the design stages produce. Fields are None for stages not run."""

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
    stages_run: list = field(default_factory=list)
    warnings: list = field(default_factory=list)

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
            mp = self.maps
            k = mp.envelope_row(mp.current_density_peak)
            kc = mp.envelope_row(mp.current_density_continuous)
            env = mp.envelope
            out["maps"] = {
                "machine": {k_: (v.item() if hasattr(v, "item") else v) for k_, v in mp.machine.items()},
                "peak_torque": float(np.nanmax(env["torque_max"][k])),
                "continuous_torque": float(np.nanmax(env["torque_max"][kc])),
                "peak_power": float(np.nanmax(env["power_max"][k])),
                "continuous_power": float(np.nanmax(env["power_max"][kc])),
                "torque_at_max_speed": float(env["torque_max"][k][-1]),
                "base_speed_peak": fw_base_speed(self.machine),
                "base_speed_continuous": fw_base_speed(self.machine, self.machine.i_max * mp.current_density_continuous / mp.current_density_peak),
                "speed_max": float(mp.envelope_speed[-1]),
                "feasible_fraction": float(mp.feasible.mean()),
            }
        return out


def dq_machine_from_design(res: "DesignResult") -> DQMachine:
    """The dq model of a designed machine, iron masses and no-load flux densities included."""
    spec, g, e = res.spec, res.geometry, res.parameters
    steel = spec.motor.steel_material()
    yoke_area = np.pi * (g.R_so**2 - g.R_sb**2)
    teeth_area = cross_section(g).stator.area - yoke_area
    rho = steel.density * g.stacking_factor * g.L
    ind = e.inductance
    return DQMachine(
        pole_pairs=e.pole_pairs, R_s=e.R_s, L_d=e.L_d, L_q=e.L_q, psi_m=e.psi_m, V_max=e.V_max, i_max=e.i_max,
        current_density_max=spec.motor.current_density_peak,
        speed_max=spec.maps.speed_max or res.requirements.max_speed,
        mass_teeth=teeth_area * rho, mass_yoke=yoke_area * rho, B_teeth=g.B_tooth, B_yoke=g.B_back_iron,
        magnetizing_fraction=(ind.air_gap_fundamental + ind.air_gap_harmonic) / ind.total,
        k_h=steel.k_h, alpha=steel.alpha, k_e=steel.k_e, k_a=steel.k_a,
    )  # fmt: skip


def dq_machine_from_params(spec: MachineSpec) -> DQMachine:
    """The dq model of a machine given by its parameters."""
    p, sup = spec.machine, spec.supply
    iron = {}
    if p.iron is not None:
        st = spec.machine.iron
        steel = STEELS[st.steel]
        iron = dict(
            mass_teeth=st.teeth_mass_kg, mass_yoke=st.yoke_mass_kg, B_teeth=st.B_teeth_T, B_yoke=st.B_yoke_T,
            magnetizing_fraction=st.magnetizing_fraction, k_h=steel.k_h, alpha=steel.alpha, k_e=steel.k_e, k_a=steel.k_a,
        )  # fmt: skip
    k = p.inductance_scale
    return DQMachine(
        pole_pairs=p.pole_pairs, R_s=p.R_s, L_d=k * p.L_d, L_q=k * p.L_q, psi_m=p.psi_m,
        V_max=sup.phase_voltage_peak, i_max=np.sqrt(2) * p.current_rms_peak_A,
        current_density_max=p.current_density_peak, speed_max=p.speed_max, **iron,
    )  # fmt: skip


def _machine_attrs(res: "DesignResult") -> dict:
    sp = res.spec
    attrs = {"phases": 3, "modulation": sp.supply.modulation}
    if isinstance(sp, MachineSpec):
        p = sp.machine
        attrs.update(mass=p.mass_kg, inertia=p.inertia_kg_m2, source="given by its parameters", notes=p.notes)
        return attrs
    g, e = res.geometry, res.parameters
    attrs.update(
        slots=g.slots, turns=e.turns_per_coil, parallel_paths=e.parallel_paths, winding_factor=g.k_w1,
        resistance_temperature_C=e.resistance_temperature_C, D_so=2 * g.R_so, D_ro=2 * g.R_ro, D_si=2 * g.R_si,
        L_stack=g.L, g=g.g, l_m=g.l_m, w_tb=g.w_tb, w_bi=g.w_bi, A_slot=g.A_s, source="designed",
    )  # fmt: skip
    if res.mesh is not None:
        attrs.update(mass=res.mesh.mass, inertia=res.mesh.rotor_inertia)
    return attrs


def _run_maps(res: "DesignResult", progress) -> None:
    sp = res.spec
    progress("maps")
    if isinstance(sp, MachineSpec):
        j_cont = sp.machine.current_density_peak * sp.machine.current_rms_continuous_A / sp.machine.current_rms_peak_A
    else:
        j_cont = sp.motor.current_density_continuous
    res.maps = build_maps(
        res.machine, sp.supply.dc_voltage, sp.maps.current_density_list(res.machine.current_density_max), j_cont,
        n_speed=sp.maps.n_speed, n_torque=sp.maps.n_torque, machine_attrs=_machine_attrs(res),
    )  # fmt: skip


def _noop(_stage: str) -> None:
    pass


def run_design(
    spec: Spec,
    spec_text: str = "",
    stop_after: str | None = None,
    progress: Callable[[str], None] = _noop,
) -> DesignResult:
    """Run the design stages on a validated spec.

    Raises
    ------
    DesignError
        If the design cannot meet its targets (the message names the quantity).
    """
    stages = MACHINE_STAGES if isinstance(spec, MachineSpec) else STAGES
    if stop_after is not None and stop_after not in stages:
        raise ValueError(f"stop_after = {stop_after!r}; allowed: {', '.join(stages)}")
    res = DesignResult(spec=spec, spec_text=spec_text)

    def done(stage: str) -> bool:
        res.stages_run.append(stage)
        return stage == stop_after

    if isinstance(spec, MachineSpec):
        progress("machine")
        res.machine = dq_machine_from_params(spec)
        if done("machine"):
            return res
        _run_maps(res, progress)
        done("maps")
        return res

    m = spec.motor

    progress("requirements")
    res.requirements, res.demand = derive_requirements(spec.vehicle, spec.duty, m.design_torque)
    if done("requirements"):
        return res

    progress("sizing")
    res.sizing_inputs = sizing_inputs_from_spec(m)
    res.geometry_sized = size_rotor(res.sizing_inputs, res.requirements.design_torque)
    if done("sizing"):
        return res

    progress("winding")
    res.layout = res.sizing_inputs.layout
    geom = res.geometry_sized
    if m.optimise_magnet_length:
        res.sizing_inputs, geom = optimise_magnet_length(res.sizing_inputs, geom, res.layout)
    res.geometry = geom
    conductor = m.conductor_material()
    args = dict(
        conductor=conductor,
        recoil_permeability=res.sizing_inputs.magnet.recoil_permeability,
        current_density_peak=m.current_density_peak,
        current_density_continuous=m.current_density_continuous,
        V_max=spec.supply.phase_voltage_peak,
        temperature_C=m.resistance_temperature_C,
        target_base_speed=res.requirements.base_speed,
    )
    one = electrical_parameters(geom, res.layout, 1, **args)
    res.turns_exact = one.turns_exact
    res.turns_rule = turns_for_base_speed(one.turns_exact, res.layout)
    if m.turns_per_coil is not None:
        turns, paths = m.turns_per_coil, m.parallel_paths or 1
    else:
        turns, paths = res.turns_rule
    res.parameters = electrical_parameters(geom, res.layout, turns, parallel_paths=paths, **args)
    e = res.parameters
    if e.base_speed < res.requirements.base_speed * (1 - 1e-9):
        res.warnings.append(
            f"base speed {e.base_speed * 30 / np.pi:.0f} rpm with N = {turns}, a = {paths} is below the target "
            f"{res.requirements.base_speed * 30 / np.pi:.0f} rpm (the rule would take N/a <= {one.turns_exact:.3f})"
        )
    b_max = res.sizing_inputs.steel.max_flux_density
    if max(geom.B_tooth, geom.B_back_iron) > 1.02 * b_max:
        res.warnings.append(
            f"after lengthening the magnet the teeth carry {geom.B_tooth:.2f} T and the back iron "
            f"{geom.B_back_iron:.2f} T, above B_max = {b_max:g} T: the linear magnetic circuit overstates psi_m"
        )
    if done("winding"):
        return res

    progress("geometry")
    res.mesh = build_meshes(geom, res.sizing_inputs.magnet, m.steel_material(), conductor)
    if done("geometry"):
        return res

    res.machine = dq_machine_from_design(res)
    _run_maps(res, progress)
    done("maps")
    return res


def rpm(speed_rad_s):
    """rad/s -> rpm, for reports."""
    return np.asarray(speed_rad_s) * 30.0 / np.pi
