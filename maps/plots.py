"""Plots of operating maps like the seed's Figs 3.23-3.26, plus an efficiency map.

They take :class:`maps.schema.OperatingMaps` (``MotorMaps.to_operating_maps()`` gives one
from any map file), so they work for designed, parameter-given and imported machines.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .schema import OperatingMaps  # noqa: E402

__all__ = ["fig_contour", "fig_losses", "fig_torque_speed", "map_figures"]

RPM = 30 / np.pi


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _envelopes(ax, mp: OperatingMaps, both_signs=True):
    rpm = mp.envelope_speed * RPM
    kp, kc = mp.envelope_row(mp.current_density_peak), mp.envelope_row(mp.current_density_continuous)
    for k, colour, label in ((kp, "white", "peak"), (kc, "black", "continuous")):
        ax.plot(rpm, mp.envelope["torque_max"][k], color=colour, lw=2, label=f"{label} ({mp.current_density[k]:g} A/mm^2)")
        if both_signs:
            ax.plot(rpm, mp.envelope["torque_min"][k], color=colour, lw=2)


def fig_torque_speed(mp: OperatingMaps) -> bytes:
    """Fig 3.23: torque-speed envelopes for each current density, motoring and generating."""
    fig, ax = plt.subplots(2, 1, figsize=(9.5, 8), sharex=True)
    cmap = plt.get_cmap("viridis")
    rpm = mp.envelope_speed * RPM
    for k, J in enumerate(mp.current_density):
        c = cmap(k / max(len(mp.current_density) - 1, 1))
        lw = 2.2 if np.isclose(J, mp.current_density_peak) or np.isclose(J, mp.current_density_continuous) else 1.0
        ax[0].plot(rpm, mp.envelope["torque_max"][k], color=c, lw=lw, label=f"{J:g} A/mm^2")
        ax[0].plot(rpm, mp.envelope["torque_min"][k], color=c, lw=lw, ls="--")
        ax[1].plot(rpm, mp.envelope["power_max"][k] / 1e3, color=c, lw=lw)
    ax[0].set_ylabel("shaft torque [N m]")
    ax[1].set_ylabel("motoring power [kW]")
    ax[1].set_xlabel("speed [rpm]")
    # outside the axes: inside it hid the 20 A/mm^2 curve at high speed
    ax[0].legend(fontsize=7, ncol=1, loc="upper left", bbox_to_anchor=(1.01, 1.0), title="current density", title_fontsize=7)
    ax[0].set_title("Torque and power envelopes (seed Fig 3.23); dashed: generating")
    for a in ax:
        a.grid(alpha=0.3)
    return _png(fig)


def fig_contour(mp: OperatingMaps, name: str, label: str, title: str, levels=20, cmap="viridis") -> bytes:
    """A filled contour of a grid quantity over (speed, torque) with the peak (white) and
    continuous (black) envelopes (seed Figs 3.24-3.26). Given levels beyond the data are
    dropped, so the colour bar spans what the map holds."""
    fig, ax = plt.subplots(figsize=(8, 5.5))
    data = mp.grid[name]
    if not isinstance(levels, int):
        lo, hi = np.nanmin(data), np.nanmax(data)
        inside = [l for l in levels if lo <= l <= hi]
        below = [l for l in levels if l < lo][-1:]
        above = [l for l in levels if l > hi][:1]
        levels = below + inside + above if len(inside) + len(below) + len(above) >= 2 else 20
    cs = ax.contourf(mp.speed * RPM, mp.torque, data.T, levels=levels, cmap=cmap)
    ax.contour(mp.speed * RPM, mp.torque, data.T, levels=cs.levels[::2], colors="k", linewidths=0.3)
    fig.colorbar(cs, ax=ax, label=label)
    _envelopes(ax, mp)
    ax.set_facecolor("0.85")
    ax.set_xlabel("speed [rpm]")
    ax.set_ylabel("shaft torque [N m]")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8, facecolor="0.6")
    return _png(fig)


def fig_losses(mp: OperatingMaps) -> bytes:
    """Total loss (``p_loss``) over (speed, torque) and a panel per component it sums
    (copper, iron, magnet), each on its own colour scale (the iron loss is a few percent of
    the total at high speed) with iso-loss lines, and the peak and continuous envelopes."""
    parts = [n for n in ("p_copper", "p_iron", "p_magnet") if n in mp.grid and np.isfinite(mp.grid[n]).any()]
    fig, axes = plt.subplots(2, 2, figsize=(13, 8.5), sharex=True, sharey=True)
    titles = {"p_loss": "Total loss (p_loss = " + " + ".join(p.removeprefix("p_") for p in parts) + ")",
              "p_copper": "copper", "p_iron": "iron", "p_magnet": "magnet (eddy currents)"}  # fmt: skip
    for ax, name in zip(axes.ravel(), ["p_loss", *parts]):
        data = mp.grid[name]
        top = float(np.nanmax(data)) if np.isfinite(data).any() else 0.0
        levels = np.linspace(0.0, top if top > 0 else 1.0, 21)
        cs = ax.contourf(mp.speed * RPM, mp.torque, data.T, levels=levels, cmap="magma", extend="max")
        ax.contour(mp.speed * RPM, mp.torque, data.T, levels=levels[::4], colors="w", linewidths=0.3)
        fig.colorbar(cs, ax=ax, label=("total" if name == "p_loss" else titles[name].split(" (")[0]) + " loss [W]")
        _envelopes(ax, mp)
        ax.set_facecolor("0.85")
        ax.set_title(titles[name], fontsize=10)
    for ax in axes.ravel()[len(parts) + 1:]:
        ax.set_visible(False)
    for ax in axes[1]:
        ax.set_xlabel("speed [rpm]")
    for ax in axes[:, 0]:
        ax.set_ylabel("shaft torque [N m]")
    axes[0, 0].legend(loc="upper right", fontsize=7, facecolor="0.6")
    return _png(fig)


def map_figures(mp: OperatingMaps) -> dict[str, bytes]:
    """PNG figures by file name."""
    eff_levels = [0.5, 0.6, 0.7, 0.75, 0.8, 0.85, 0.88, 0.9, 0.92, 0.94, 0.95, 0.96, 0.97, 0.98, 0.99, 1.0]
    return {
        "fig_3_23_torque_speed.png": fig_torque_speed(mp),
        "fig_3_24_current_density.png": fig_contour(mp, "current_density", "current density [A/mm^2 rms]", "Current density (seed Fig 3.24)"),
        "fig_3_25_phase_current.png": fig_contour(mp, "i_phase_rms", "phase current [A rms]", "Phase current (seed Fig 3.25)"),
        "fig_3_26_dc_current.png": fig_contour(mp, "i_dc", "DC current [A], + discharging", "DC current (seed Fig 3.26)", cmap="RdBu_r"),
        "efficiency_map.png": fig_contour(mp, "efficiency", "efficiency [-]", "Efficiency", levels=eff_levels, cmap="jet"),
        "losses_map.png": fig_losses(mp),
    }
