"""Thermal ratings (seed 3.6.4): continuous envelope, peak-hold times, demagnetization.

* continuous envelope: at each speed the largest torque (motoring and generating) for which
  the steady winding hot spot stays at or below its limit and the magnet below its limit,
  for every torque between zero and it;
* peak hold: how long each point of the peak envelope can be held from the no-load state
  (or a given start temperature) before a limit is reached;
* demagnetization: the magnet's working point under the most negative d-axis current at its
  temperature, against the knee of its demagnetization curve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .identify import hot_spot
from .network import IDX, Network
from .solve import Losses, modal, response, steady_state

__all__ = ["continuous_envelope", "peak_hold_time", "DemagCheck", "demagnetization_check", "remanence_at"]

MU_0 = 4e-7 * np.pi


def continuous_envelope(net: Network, speed, torque, losses: Losses, feasible, winding_limit, magnet_limit):
    """Largest motoring and generating torques [N m] per speed (n_speed,) within the limits,
    and the steady hot-spot and magnet temperatures on the grid (n_speed, n_torque)."""
    W = np.broadcast_to(np.asarray(speed)[:, None], feasible.shape)
    T = steady_state(net, W, losses)
    hot = hot_spot(net, T, losses.copper, losses.copper_reference_C)
    mag = T[..., IDX["magnets"]]
    ok = feasible & (hot <= winding_limit) & (mag <= magnet_limit)
    torque = np.asarray(torque)
    t_max = np.zeros(len(speed))
    t_min = np.zeros(len(speed))
    pos, neg = np.flatnonzero(torque >= 0), np.flatnonzero(torque <= 0)[::-1]
    for k in range(len(speed)):
        for idx, out in ((pos, t_max), (neg, t_min)):
            run = np.cumprod(ok[k, idx]).astype(bool)  # contiguous from zero torque
            if run.any():
                out[k] = torque[idx[run][-1]]
    return t_max, t_min, np.where(feasible, hot, np.nan), np.where(feasible, mag, np.nan)


def peak_hold_time(net: Network, speed, losses: Losses, winding_limit, magnet_limit, start=None, horizon=3600.0):
    """Seconds each point (speed, losses) of shape (n,) can be held before the hot spot or
    the magnet reaches its limit; inf if never within ``horizon``. ``start``: initial node
    temperatures (n, n_nodes) or None for the no-load state at that speed."""
    speed = np.asarray(speed, float)
    mo = modal(net, speed, losses)
    if start is None:
        zero = Losses(np.zeros_like(losses.copper), np.zeros_like(losses.iron), np.zeros_like(losses.magnet),
                      losses.iron_teeth_fraction, losses.copper_reference_C)  # fmt: skip
        start = modal(net, speed, zero).T_ss
    times = np.r_[0.0, np.geomspace(0.05, horizon, 800)]
    Tt = response(net, mo, start, times)
    hot = hot_spot(net, Tt, np.asarray(losses.copper)[..., None], losses.copper_reference_C, times=times)
    over = np.maximum(hot - winding_limit, Tt[..., IDX["magnets"]] - magnet_limit)  # (n, n_t)
    hold = np.full(speed.shape, np.inf)
    for k in range(len(speed)):
        j = np.flatnonzero(over[k] >= 0)
        if j.size:
            j = j[0]
            if j == 0:
                hold[k] = 0.0
            else:  # linear interpolation of the crossing
                a, b = over[k, j - 1], over[k, j]
                hold[k] = times[j - 1] + (times[j] - times[j - 1]) * (-a) / (b - a)
    return hold


@dataclass(frozen=True)
class DemagCheck:
    temperature_C: float
    i_d: float  # A peak, the most negative d-axis current considered
    B_m: float  # T, magnet working point
    H_m: float  # A/m
    H_knee: float  # A/m (negative): -0.9 H_cJ(T)
    B_r: float  # T at temperature
    safe: bool

    @property
    def margin(self) -> float:
        """H_m / H_knee: below 1 is safe."""
        return self.H_m / self.H_knee


def remanence_at(remanence, temp_coeff_Br, temperature_C):
    """B_r [T] at ``temperature_C``, linear from its 20 degC value (``temp_coeff_Br`` per K)."""
    return remanence * (1 + temp_coeff_Br * (temperature_C - 20.0))


def demagnetization_check(
    temperature_C, i_d, remanence, temp_coeff_Br, coercivity_intrinsic, temp_coeff_HcJ, recoil_permeability,
    magnet_length, gap_carter, concentration_factor, winding_factor, turns_series, pole_pairs,
) -> DemagCheck:
    """Working point of the magnet on its recoil line with the d-axis MMF.

    Magnet and Carter-corrected gap in series, flux conserved (B_g = C_phi B_m), no leakage:
    H_m (l_m + mu_r C_phi g_c) = -(F_d + C_phi g_c B_r / mu_0) with the fundamental d-axis
    MMF per pole F_d = (3/2)(4/pi) k_w N_ph |i_d| / (2 p). At no load this is eq 3.35 without
    the leakage factor. The knee is taken at 0.9 H_cJ(T) (typical squareness of sintered
    NdFeB); irreversible loss starts beyond it.
    """
    dT = temperature_C - 20.0
    B_r = remanence_at(remanence, temp_coeff_Br, temperature_C)
    H_cj = coercivity_intrinsic * (1 + temp_coeff_HcJ * dT)
    F_d = 1.5 * 4 / np.pi * winding_factor * turns_series * abs(min(i_d, 0.0)) / (2 * pole_pairs)
    gc = concentration_factor * gap_carter
    H_m = -(F_d + gc * B_r / MU_0) / (magnet_length + recoil_permeability * gc)
    B_m = B_r + MU_0 * recoil_permeability * H_m
    H_knee = -0.9 * H_cj
    return DemagCheck(float(temperature_C), float(i_d), float(B_m), float(H_m), float(H_knee), float(B_r), bool(H_m > H_knee))
