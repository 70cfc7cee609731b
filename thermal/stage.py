"""The thermal stage: study points, K/tau maps and ratings for a machine's operating maps."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from maps.io import grid_interpolator
from maps.schema import OperatingMaps, ThermalMaps

from .identify import FRACTIONS, StudyResult, hot_spot, identify, interpolate_to_grid
from .network import IDX, Network
from .ratings import continuous_envelope, peak_hold_time
from .solve import Losses, modal, response

__all__ = ["ThermalResult", "run_thermal", "point_transient"]


@dataclass
class ThermalResult:
    network: Network
    study: StudyResult
    maps: ThermalMaps
    continuous_torque_max: np.ndarray  # (n_speed,)
    continuous_torque_min: np.ndarray
    steady_hot_spot: np.ndarray  # (n_speed, n_torque) degC
    steady_magnet: np.ndarray
    peak_hold_time: np.ndarray  # (n_speed,) s
    peak_torque: np.ndarray  # (n_speed,) the envelope torque held
    limits: tuple
    extra: dict = field(default_factory=dict)


def _grid_losses(mp: OperatingMaps, p_magnet, teeth_fraction, ref_C):
    f = mp.feasible
    z = lambda a: np.where(f, np.nan_to_num(a), 0.0)  # noqa: E731
    return Losses(z(mp.grid["p_copper"]), z(mp.grid["p_iron"]), z(p_magnet), teeth_fraction, ref_C)


def point_transient(net: Network, speed: float, losses: Losses, duration: float, n: int = 400):
    """Hot spot and magnet [degC] against time from the no-load state at one point."""
    mo = modal(net, np.array([speed]), Losses(*(np.atleast_1d(x) for x in (losses.copper, losses.iron, losses.magnet)),
                                              losses.iron_teeth_fraction, losses.copper_reference_C))  # fmt: skip
    zero = Losses(np.zeros(1), np.zeros(1), np.zeros(1), losses.iron_teeth_fraction, losses.copper_reference_C)
    start = modal(net, np.array([speed]), zero).T_ss
    times = np.linspace(0, duration, n)
    T = response(net, mo, start, times)[0]
    return times, hot_spot(net, T, losses.copper, losses.copper_reference_C, times=times), T[:, IDX["magnets"]]


def run_thermal(
    net: Network,
    mp: OperatingMaps,
    p_magnet: np.ndarray,
    iron_teeth_fraction: float,
    copper_reference_C: float,
    winding_limit: float,
    magnet_limit: float,
    attrs: dict,
    n_study_speeds: int = 12,
    start_C: float | None = None,
) -> ThermalResult:
    """K/tau maps (study points, fits, interpolation) and ratings."""
    kp = mp.envelope_row(mp.current_density_peak)
    t_max = np.nan_to_num(mp.envelope["torque_max"][kp])
    t_min = np.nan_to_num(mp.envelope["torque_min"][kp])
    speed_s = np.linspace(0.02, 1.0, n_study_speeds) * mp.speed[-1]
    env_s_max, env_s_min = np.interp(speed_s, mp.speed, t_max), np.interp(speed_s, mp.speed, t_min)
    torque_s = np.where(FRACTIONS[None, :] >= 0, FRACTIONS[None, :] * env_s_max[:, None], -FRACTIONS[None, :] * env_s_min[:, None])
    W_s = np.broadcast_to(speed_s[:, None], torque_s.shape)
    pts = np.stack([W_s, torque_s], axis=-1)
    look = {k: grid_interpolator(mp.speed, mp.torque, v, mp.feasible)(pts)
            for k, v in (("copper", mp.grid["p_copper"]), ("iron", mp.grid["p_iron"]), ("magnet", p_magnet))}  # fmt: skip
    losses_s = Losses(look["copper"], look["iron"], look["magnet"], iron_teeth_fraction, copper_reference_C)
    study = identify(net, W_s, torque_s, losses_s)
    nan = np.where(mp.feasible, 1.0, np.nan)
    tm = ThermalMaps(
        points=np.stack([W_s.ravel(), torque_s.ravel()], axis=-1),
        winding_K=interpolate_to_grid(study, study.K["winding"], mp.speed, mp.torque, t_max, t_min) * nan,
        winding_tau=interpolate_to_grid(study, study.tau["winding"], mp.speed, mp.torque, t_max, t_min) * nan,
        magnet_K=interpolate_to_grid(study, study.K["magnet"], mp.speed, mp.torque, t_max, t_min) * nan,
        magnet_tau=interpolate_to_grid(study, study.tau["magnet"], mp.speed, mp.torque, t_max, t_min) * nan,
        attrs=dict(attrs),
    )
    grid_losses = _grid_losses(mp, p_magnet, iron_teeth_fraction, copper_reference_C)
    c_max, c_min, hot, mag = continuous_envelope(net, mp.speed, mp.torque, grid_losses, mp.feasible, winding_limit, magnet_limit)
    # peak hold along the peak envelope: the highest feasible grid torque at each speed
    k_top = np.array([np.flatnonzero(mp.feasible[k] & (mp.torque >= 0))[-1] if (mp.feasible[k] & (mp.torque >= 0)).any() else 0
                      for k in range(len(mp.speed))])  # fmt: skip
    rows = np.arange(len(mp.speed))
    env_losses = Losses(grid_losses.copper[rows, k_top], grid_losses.iron[rows, k_top], grid_losses.magnet[rows, k_top],
                        iron_teeth_fraction, copper_reference_C)  # fmt: skip
    start = None if start_C is None else np.full((len(mp.speed), net.n), float(start_C))
    hold = peak_hold_time(net, mp.speed, env_losses, winding_limit, magnet_limit, start=start)
    tm.attrs.update(limit_winding=winding_limit, limit_magnet=magnet_limit)
    tm.continuous_torque_max, tm.continuous_torque_min, tm.peak_hold_time = c_max, c_min, hold
    return ThermalResult(net, study, tm, c_max, c_min, hot, mag, hold, mp.torque[k_top], (winding_limit, magnet_limit))
