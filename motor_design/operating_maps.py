"""Build the operating maps of a machine (seed 3.5.4, eqs 3.89-3.91).

For every (speed, signed shaft torque) of the grid: the minimum-current operating point
that meets the voltage limit (:mod:`motor_design.field_weakening` for the linear dq model,
:mod:`motor_design.flux_map` for a machine given by flux-linkage tables), then currents, voltages,
DC current, losses and efficiency. For every current density of a list: the motoring and
generating torque envelopes. Every point is solved at once, vectorised, by the field-weakening
solver (its derivatives from CasADi).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from maps.schema import OperatingMaps, efficiency

from . import field_weakening, flux_map
from .field_weakening import DQMachine
from .flux_map import FluxMapMachine

__all__ = ["build_maps"]


def solver(machine: DQMachine | FluxMapMachine):
    """(envelope, operating_points, model name) of the machine's model: the linear dq solver
    (:mod:`motor_design.field_weakening`) or the flux-table one (:mod:`motor_design.flux_map`)."""
    if isinstance(machine, FluxMapMachine):
        return flux_map.envelope, flux_map.operating_points, "flux_map"
    if isinstance(machine, DQMachine):
        return field_weakening.envelope, field_weakening.operating_points, "dq_linear"
    raise TypeError(f"build_maps: a DQMachine or a FluxMapMachine, not {type(machine).__name__}")


def build_maps(
    machine: DQMachine | FluxMapMachine,
    dc_voltage: float,
    current_densities,
    current_density_continuous: float,
    n_speed: int = 201,
    n_torque: int = 201,
    machine_attrs: dict | None = None,
    magnet_loss: Callable | None = None,
) -> OperatingMaps:
    """Maps of ``machine`` on a grid of ``n_speed`` speeds from 0 to ``machine.speed_max``
    and ``n_torque`` shaft torques spanning the peak envelope.

    Parameters
    ----------
    current_densities : sequence of float
        rms current densities [A/m^2] of the envelopes; the peak ``machine.current_density_max``
        and ``current_density_continuous`` are always included.
    magnet_loss : callable, optional
        ``magnet_loss(speed, current_peak)`` [W] on (n_speed, n_torque) arrays: the magnet
        eddy-current loss of the operating points (``motor_design.parameters.magnet_eddy_loss``).
        It is drawn from the DC link beside copper and iron (the dq point is unchanged), so
        it enters ``p_loss``, ``i_dc`` and the efficiency. None: not modelled (zero).

    The losses are exact components of the electrical power: ``P_el = T w + p_loss`` at every
    feasible point, with the shaft torque T of the solved point (T_em - P_fe / w).
    """
    envelope, operating_points, model = solver(machine)
    J_peak = machine.current_density_max
    J_list = np.unique(np.r_[np.asarray(current_densities, float), J_peak, current_density_continuous])
    if J_list.max() > J_peak * (1 + 1e-12):
        raise ValueError(
            f"current_densities_A_mm2 up to {J_list.max() / 1e6:g}: allowed up to the peak "
            f"{J_peak / 1e6:g} A/mm^2 that sets the current limit"
        )
    speed = np.linspace(0.0, machine.speed_max, n_speed)
    currents = machine.i_max * J_list / J_peak
    S, I = np.meshgrid(speed, currents)
    mot = envelope(machine, S, I, sign=+1)
    gen = envelope(machine, S, I, sign=-1)
    k_peak = int(np.flatnonzero(np.isclose(J_list, J_peak))[0])
    t_top = float(max(np.nanmax(mot.torque[k_peak]), -np.nanmin(gen.torque[k_peak])))
    torque = np.linspace(-t_top, t_top, n_torque)
    torque[np.abs(torque) < 1e-9 * t_top] = 0.0  # an exact zero-torque column (odd n_torque)
    W, T = np.meshgrid(speed, torque, indexing="ij")
    op = operating_points(machine, W, T)
    ok = op.feasible
    nan = np.where(ok, 1.0, np.nan)
    current = op.current
    p_dq = op.electrical_power()  # = T_em w + P_cu by the dq power balance (the iron drag is in T_em)
    p_copper = 1.5 * machine.R_s * current**2  # amplitude-invariant frame: 3/2 R |i|^2
    p_magnet = np.zeros_like(W) if magnet_loss is None else np.asarray(magnet_loss(W, np.where(ok, current, 0.0)), float)
    p_loss = p_copper + op.p_iron + p_magnet
    p_el = p_dq + p_magnet
    p_shaft = p_el - p_loss  # the solved point's shaft power, (T_em - P_fe / w) w
    grid = {
        "i_d": op.i_d * nan,
        "i_q": op.i_q * nan,
        "i_phase_peak": current * nan,
        "i_phase_rms": current / np.sqrt(2) * nan,  # eq 3.89 (amplitude-invariant)
        "current_density": J_peak / 1e6 * current / machine.i_max * nan,
        "v_d": op.v_d * nan,
        "v_q": op.v_q * nan,
        "i_dc": p_el / dc_voltage * nan,  # eq 3.91, ideal inverter
        "p_copper": p_copper * nan,
        "p_magnet": p_magnet * nan,
        "p_iron": op.p_iron * nan,
        "p_loss": p_loss * nan,
        "efficiency": efficiency(p_shaft, p_el) * nan,
        "torque_em": op.torque_em * nan,
        "mode": op.mode.astype(np.int8),
    }
    env = {
        "torque_max": np.where(mot.mode > 0, mot.torque, np.nan),
        "torque_min": np.where(gen.mode > 0, gen.torque, np.nan),
        "torque_em_max": np.where(mot.mode > 0, mot.torque_em, np.nan),
        "torque_em_min": np.where(gen.mode > 0, gen.torque_em, np.nan),
        "power_max": np.where(mot.mode > 0, mot.power, np.nan),
        "power_min": np.where(gen.mode > 0, gen.power, np.nan),
        "mode": mot.mode.astype(np.int8),
        "mode_generating": gen.mode.astype(np.int8),
    }
    attrs = dict(machine_attrs or {})
    attrs.update(
        pole_pairs=machine.pole_pairs, R_s=machine.R_s, L_d=machine.L_d, L_q=machine.L_q, psi_m=machine.psi_m,
        V_dc=dc_voltage, V_phase_peak_max=machine.V_max, I_peak_max=machine.i_max, J_max=J_peak / 1e6,
        speed_max=machine.speed_max, model=model,
    )  # fmt: skip
    tables = None
    if model == "flux_map":  # L_d, L_q: incremental at zero current; the tables are the model
        attrs["flux_map_source"] = machine.source
        tables = {"i_d": machine.i_d, "i_q": machine.i_q, "psi_d": machine.psi_d, "psi_q": machine.psi_q, "source": machine.source}
    return OperatingMaps(
        speed=speed,
        torque=torque,
        grid=grid,
        feasible=ok,
        envelope_speed=speed,
        current_density=J_list / 1e6,
        envelope=env,
        machine=attrs,
        current_density_peak=J_peak / 1e6,
        current_density_continuous=current_density_continuous / 1e6,
        flux_map=tables,
    )
