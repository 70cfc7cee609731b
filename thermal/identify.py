"""First-order thermal models per operating point and their maps (seed 3.6.4, eqs 3.95-3.96).

For each study point the network's closed-form response from the no-load state gives the
winding hot spot and the magnet temperature; the first-order model

    dT(t) = K P (1 - exp(-t / tau))            (seed eq 3.95 with its sign fixed)

takes K = dT_ss / P (eq 3.96; P is the total loss of the map at the operating point, at the
map's copper reference temperature) and tau as the time to 63.2 % of dT_ss, as the seed
does; the network's response includes the copper loss growing with the winding temperature,
so K is the effective gain at the point. The fit error is the largest gap between the
normalised response and the model.
K and tau are then interpolated over (speed, torque / envelope torque) onto the map grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from .network import IDX, Network
from .solve import ALPHA_CU, Losses, modal, response

__all__ = ["hot_spot", "StudyResult", "identify", "first_order_fit", "interpolate_to_grid"]

FRACTIONS = np.array([-0.95, -0.7, -0.45, -0.2, 0.0, 0.2, 0.45, 0.7, 0.95])


def hot_spot(net: Network, T: np.ndarray, p_copper, copper_reference_C: float, temperature_dependent: bool = True,
             times=None) -> np.ndarray:  # fmt: skip
    """Winding hot spot [degC] from node temperatures (..., n): the hotter of the active and
    end-winding hot spots, each its node plus r_hot times the node's loss at its temperature.
    ``p_copper`` (copper loss at the reference temperature) broadcasts against T[..., 0].
    In a transient from a uniform state (``times`` [s] along the axis before the nodes) the
    internal gradient builds up as 1 - exp(-t / tau_hot)."""
    f = net.copper_active_fraction
    build = 1.0 if times is None else 1 - np.exp(-np.asarray(times) / net.tau_hot)
    p_ref = np.asarray(p_copper)
    t_w, t_e = T[..., IDX["winding"]], T[..., IDX["end_winding"]]
    ref = copper_reference_C
    a = ALPHA_CU if temperature_dependent else 0.0
    hot_a = t_w + build * net.r_hot_active * p_ref * f * (1 + a * (t_w - ref))
    hot_e = t_e + build * net.r_hot_end * p_ref * (1 - f) * (1 + a * (t_e - ref))
    return np.maximum(hot_a, hot_e)


def first_order_fit(times, rise):
    """K-free fit of a normalised step response: tau at 63.2 % (log-linear interpolation on
    the time grid) and the largest gap to 1 - exp(-t/tau). ``rise`` (..., n_t) ends at its
    steady value (normalised to 1 by the caller)."""
    y = np.asarray(rise)
    target = 1 - np.exp(-1.0)
    above = y >= target
    k = np.argmax(above, axis=-1)
    k = np.clip(k, 1, len(times) - 1)
    y0 = np.take_along_axis(y, (k - 1)[..., None], -1)[..., 0]
    y1 = np.take_along_axis(y, k[..., None], -1)[..., 0]
    lt = np.log(times)
    w = np.clip((target - y0) / np.where(y1 > y0, y1 - y0, 1.0), 0, 1)
    tau = np.exp(lt[k - 1] + w * (lt[k] - lt[k - 1]))
    err = np.max(np.abs(y - (1 - np.exp(-times / tau[..., None]))), axis=-1)
    return tau, err


@dataclass
class StudyResult:
    speed: np.ndarray  # (n_s,) rad/s
    fraction: np.ndarray  # (n_f,) torque / envelope torque
    torque: np.ndarray  # (n_s, n_f) N m
    losses: Losses  # (n_s, n_f)
    K: dict  # part -> (n_s, n_f) K/W
    tau: dict  # part -> (n_s, n_f) s
    fit_error: dict  # part -> (n_s, n_f), relative to dT_ss
    steady: dict  # part -> (n_s, n_f) degC, NaN where the point runs away
    runaway: np.ndarray | None = None  # (n_s, n_f) bool: no steady state with the copper feedback


def _parts(net, T, losses):
    return {"winding": hot_spot(net, T, losses.copper, losses.copper_reference_C, losses.temperature_dependent),
            "magnet": T[..., IDX["magnets"]]}  # fmt: skip


def _fit(net, speed, losses, base, zero, n_times):
    mo = modal(net, speed, losses)
    tau_max = 1 / np.min(mo.lam[..., 0][mo.stable]) if mo.stable.any() else 1e4
    times = np.geomspace(1e-2, 20 * tau_max, n_times)
    T = response(net, mo, base, times)  # (..., n_t, n)
    dep = losses.temperature_dependent
    base_parts = _parts(net, base, zero)
    ss_parts = _parts(net, mo.T_ss, losses)
    resp = {
        "winding": hot_spot(net, T, np.asarray(losses.copper)[..., None], losses.copper_reference_C, dep, times),
        "magnet": T[..., IDX["magnets"]],
    }
    out = {}
    for part in ("winding", "magnet"):
        rise_ss = ss_parts[part] - base_parts[part]
        norm = (resp[part] - base_parts[part][..., None]) / np.where(rise_ss > 0, rise_ss, np.nan)[..., None]
        tau, err = first_order_fit(times, norm)
        out[part] = (rise_ss, tau, err, ss_parts[part])
    return mo.stable, out


def identify(net: Network, speed, torque, losses: Losses, n_times: int = 600) -> StudyResult:
    """K, tau and fit error at points (speed, torque) of shape (n_s, n_f).

    K and tau include the copper-resistance feedback (the copper loss at the winding
    temperature): K = dT_ss / P with P the map's loss at its reference temperature. Where
    that feedback runs away (no steady state at the point, e.g. the peak current held
    forever) the values without feedback are kept and ``runaway`` marks the point.
    """
    speed = np.asarray(speed, float)
    fb = Losses(losses.copper, losses.iron, losses.magnet, losses.iron_teeth_fraction, losses.copper_reference_C, True)
    nofb = Losses(losses.copper, losses.iron, losses.magnet, losses.iron_teeth_fraction, losses.copper_reference_C, False)
    zero = Losses(np.zeros_like(losses.copper), np.zeros_like(losses.iron), np.zeros_like(losses.magnet),
                  losses.iron_teeth_fraction, losses.copper_reference_C)  # fmt: skip
    base = modal(net, speed, zero).T_ss  # no-load state: coolant and ambient only
    stable, with_fb = _fit(net, speed, fb, base, zero, n_times)
    _, without = _fit(net, speed, nofb, base, zero, n_times)
    P = losses.total
    out = {"K": {}, "tau": {}, "fit_error": {}, "steady": {}}
    for part in ("winding", "magnet"):
        sel = [np.where(stable, a, b) for a, b in zip(with_fb[part], without[part])]
        rise_ss, tau, err, ss = sel
        ok = (P > 0) & (rise_ss > 0)
        out["K"][part] = np.where(ok, rise_ss / np.where(P > 0, P, 1), np.nan)
        out["tau"][part] = np.where(ok, tau, np.nan)
        out["fit_error"][part] = np.where(ok, err, np.nan)
        out["steady"][part] = np.where(stable, with_fb[part][3], np.nan)
    res = StudyResult(speed[:, 0] if speed.ndim == 2 else speed, FRACTIONS, torque, fb, **out)
    res.runaway = ~stable
    return res


def interpolate_to_grid(study: StudyResult, values: np.ndarray, grid_speed, grid_torque, t_max, t_min):
    """Values on the study grid (speed x fraction) onto the map grid (n_speed, n_torque);
    fraction = T / T_max(w) for T >= 0 and T / |T_min(w)| for T < 0, clipped to the study
    range (the edges are held constant)."""
    v = np.array(values, dtype=float)
    # fill study points without a value (no loss) from their neighbours along the fraction
    for k in range(v.shape[0]):
        good = np.isfinite(v[k])
        if good.any() and not good.all():
            v[k, ~good] = np.interp(study.fraction[~good], study.fraction[good], v[k, good])
    f = RegularGridInterpolator((study.speed, study.fraction), v, bounds_error=False, fill_value=None)
    W, T = np.meshgrid(grid_speed, grid_torque, indexing="ij")
    env = np.where(T >= 0, t_max[:, None], -t_min[:, None])
    frac = np.clip(np.where(env > 0, T / np.where(env > 0, env, 1), 0.0), study.fraction[0], study.fraction[-1])
    sp = np.clip(W, study.speed[0], study.speed[-1])
    return f(np.stack([sp, frac], axis=-1))
