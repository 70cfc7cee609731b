"""The orchestrator: the only place that knows the order of the stages.

spec -> requirements (3.2) -> sizing (3.4) -> winding and electrical parameters (3.5.3)
     -> meshes, masses and inertia

Later stages (field weakening and maps, thermal) append to this list. The CLI and the
notebooks call :func:`run_design`; ``stop_after`` ends the run after a named stage.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .geometry import MachineMesh, build_meshes
from .parameters import ElectricalParameters, electrical_parameters, optimise_magnet_length, turns_for_base_speed
from .requirements import CycleDemand, Requirements, derive_requirements
from .sizing import Geometry, SizingInputs, size_rotor, sizing_inputs_from_spec
from .spec import Spec
from .winding import WindingLayout

__all__ = ["DesignResult", "run_design", "STAGES"]

STAGES = ("requirements", "sizing", "winding", "geometry")


@dataclass
class DesignResult:
    """Everything the design stages produce. Fields are None for stages not run."""

    spec: Spec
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
        return out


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
    if stop_after is not None and stop_after not in STAGES:
        raise ValueError(f"stop_after = {stop_after!r}; allowed: {', '.join(STAGES)}")
    res = DesignResult(spec=spec, spec_text=spec_text)
    m = spec.motor

    def done(stage: str) -> bool:
        res.stages_run.append(stage)
        return stage == stop_after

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
    done("geometry")
    return res


def rpm(speed_rad_s):
    """rad/s -> rpm, for reports."""
    return np.asarray(speed_rad_s) * 30.0 / np.pi
