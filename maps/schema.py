"""The operating maps as data: what the map file holds (see ``docs/map-file.md``).

Pure data, no physics and no imports from the motor side, so that the reader (and the
vehicle model through it) depends on nothing but numpy and h5py.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "ENVELOPE_FIELDS", "GRID_FIELDS", "LOSS_COMPONENTS", "LOSS_COMPONENTS_1_0", "SCHEMA", "SCHEMA_VERSION", "OperatingMaps",
    "ThermalMaps", "efficiency",
]  # fmt: skip

SCHEMA = "pmsm-maps"
SCHEMA_VERSION = "1.2"  # 1.1: p_magnet, p_loss with its components, em torque limits, thermal loss_basis; 1.2: /machine model, /flux_map

# name: (units, long name) of the (n_speed, n_torque) datasets in /grid
GRID_FIELDS = {
    "i_d": ("A", "d-axis current, peak, amplitude-invariant dq frame"),
    "i_q": ("A", "q-axis current, peak, amplitude-invariant dq frame"),
    "i_phase_peak": ("A", "phase current amplitude, peak (sqrt(i_d^2 + i_q^2))"),
    "i_phase_rms": ("A", "phase current, rms"),
    "current_density": ("A/mm^2", "conductor current density, rms"),
    "v_d": ("V", "d-axis voltage, peak, amplitude-invariant dq frame"),
    "v_q": ("V", "q-axis voltage, peak, amplitude-invariant dq frame"),
    "i_dc": ("A", "DC-link current, positive when the battery discharges (ideal inverter)"),
    "p_copper": ("W", "copper (Joule) loss"),
    "p_iron": ("W", "iron loss, teeth and yoke (Bertotti)"),
    "p_magnet": ("W", "magnet eddy-current loss (0 where not modelled)"),
    "p_loss": ("W", "total loss of the machine, the sum of its components (attribute components); i_dc and efficiency include it"),
    "efficiency": ("1", "mechanical/electrical when motoring, electrical/mechanical when generating"),
    "torque_em": ("N m", "electromagnetic torque (shaft torque plus iron-loss drag)"),
    "mode": ("1", "control mode: 1 MTPA, 2 on the voltage limit, 0 infeasible"),
}
# the loss datasets whose sum is p_loss (and what the thermal K multiplies, /thermal loss_basis)
LOSS_COMPONENTS = ("p_copper", "p_iron", "p_magnet")
LOSS_COMPONENTS_1_0 = ("p_copper", "p_iron")  # a 1.0 file's p_loss (it had no magnet loss)
# name: (units, long name) of the (n_J, n_speed) datasets in /envelope
ENVELOPE_FIELDS = {
    "torque_max": ("N m", "largest motoring shaft torque"),
    "torque_min": ("N m", "largest generating shaft torque (negative)"),
    "torque_em_max": ("N m", "electromagnetic torque of the motoring limit (the dq model of /machine)"),
    "torque_em_min": ("N m", "electromagnetic torque of the generating limit (negative)"),
    "power_max": ("W", "largest motoring shaft power"),
    "power_min": ("W", "largest generating shaft power (negative)"),
    "mode": ("1", "control mode of the motoring limit: 1 MTPA, 2 current+voltage, 3 MTPV, 0 none"),
    "mode_generating": ("1", "control mode of the generating limit"),
}


@dataclass
class ThermalMaps:
    """First-order thermal response per operating point (seed eq 3.95, sign fixed):
    dT = K P (1 - exp(-t / tau)) for the winding hot spot and the magnet."""

    points: np.ndarray  # (n_points, 2): speed [rad/s], torque [N m] simulated
    winding_K: np.ndarray  # (n_speed, n_torque) K/W
    winding_tau: np.ndarray  # s
    magnet_K: np.ndarray
    magnet_tau: np.ndarray
    attrs: dict = field(default_factory=dict)  # coolant_inlet, coolant_flow, limit_winding, limit_magnet
    continuous_torque_max: np.ndarray | None = None  # (n_speed,) N m within the steady limits
    continuous_torque_min: np.ndarray | None = None
    peak_hold_time: np.ndarray | None = None  # (n_speed,) s the peak envelope can be held


@dataclass
class OperatingMaps:
    """Maps over (speed, signed shaft torque) and torque envelopes over (J, speed). SI, with
    current density in A/mm^2 as the map file says."""

    speed: np.ndarray  # (n_speed,) rad/s
    torque: np.ndarray  # (n_torque,) N m, signed
    grid: dict  # GRID_FIELDS name -> (n_speed, n_torque) array, NaN where infeasible
    feasible: np.ndarray  # (n_speed, n_torque) bool
    envelope_speed: np.ndarray  # (n_speed,) rad/s
    current_density: np.ndarray  # (n_J,) A/mm^2 rms
    envelope: dict  # ENVELOPE_FIELDS name -> (n_J, n_speed)
    machine: dict  # attributes of /machine (SI; see map-file.md)
    current_density_peak: float  # A/mm^2, the J of the grid's current limit
    current_density_continuous: float  # A/mm^2
    thermal: ThermalMaps | None = None
    flux_map: dict | None = None  # (1.2) the tables a flux-map machine's maps come from: i_d, i_q, psi_d, psi_q, source

    def envelope_row(self, current_density: float) -> int:
        """Index of ``current_density`` [A/mm^2] in the envelope list (an imported map has
        one envelope and no current density: row 0)."""
        if len(self.current_density) == 1 and not np.isfinite(self.current_density[0]):
            return 0
        k = int(np.argmin(np.abs(self.current_density - current_density)))
        if not np.isclose(self.current_density[k], current_density, rtol=1e-9):
            raise KeyError(f"current density {current_density} A/mm^2 is not in the envelope list")
        return k


def efficiency(p_shaft, p_electrical):
    """Mechanical/electrical when motoring, electrical/mechanical when generating.

    NaN where it is not defined: at zero shaft power, and when generating at so small a
    torque that the losses exceed the mechanical power (the machine then draws power from
    the DC link although it brakes).
    """
    p_shaft, p_el = np.broadcast_arrays(np.asarray(p_shaft, float), np.asarray(p_electrical, float))
    eta = np.full(p_shaft.shape, np.nan)
    mot = (p_shaft > 0) & (p_el > 0)
    gen = (p_shaft < 0) & (p_el < 0)
    eta[mot] = p_shaft[mot] / p_el[mot]
    eta[gen] = p_el[gen] / p_shaft[gen]
    return eta
