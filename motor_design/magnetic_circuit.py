"""Hanselman's magnetic circuit of a surface-magnet machine (seed 3.4.1, eqs 3.29-3.36).

Source: D. Hanselman, "Brushless Permanent Magnet Motor Design", 2nd ed., Magna Physics,
2006, chapters 4 and 9 (the seed's reference [35]). Stator and rotor iron reluctances are
neglected (seed eq 3.29).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "MU_0",
    "carter_coefficient",
    "magnet_leakage_factor",
    "concentration_factor",
    "air_gap_flux_density",
]

MU_0 = 4e-7 * np.pi  # H/m (the 1e-10 relative change of the 2019 SI is irrelevant here)


def carter_coefficient(slot_pitch, slot_opening, gap):
    """Carter coefficient k_c [-], the closed-form approximation Hanselman (2006) uses in his
    design procedure (it tends to 1 as w_s -> 0 and grows with w_s / g).

    k_c = [1 - 1 / ((tau_s / w_s) (5 g / w_s + 1))]^-1

    Parameters
    ----------
    slot_pitch : float or ndarray   tau_s at the air gap [m].
    slot_opening : float            w_s [m].
    gap : float                     Magnetic gap g [m].
    """
    return 1.0 / (1.0 - 1.0 / ((slot_pitch / slot_opening) * (5.0 * gap / slot_opening + 1.0)))


def magnet_leakage_factor(magnet_length, recoil_permeability, magnet_fraction, pole_pitch, gap):
    """Magnet leakage factor k_ml [-] (seed eq 3.31).

    k_ml = 1 + 4 l_m / (pi mu_r alpha_m tau_p) ln[1 + pi g / ((1 - alpha_m) tau_p)]
    """
    return 1.0 + 4.0 * magnet_length / (np.pi * recoil_permeability * magnet_fraction * pole_pitch) * np.log(
        1.0 + np.pi * gap / ((1.0 - magnet_fraction) * pole_pitch)
    )


def concentration_factor(magnet_fraction):
    """Flux concentration factor C_phi = A_m / A_g = 2 alpha_m / (1 + alpha_m) (seed eq 3.34)."""
    return 2.0 * magnet_fraction / (1.0 + magnet_fraction)


def air_gap_flux_density(remanence, recoil_permeability, magnet_length, gap, magnet_fraction, k_c, k_ml):
    """Air-gap flux density B_g [T] (seed eq 3.35) and the permeance coefficient P_c.

    B_g = C_phi / (1 + mu_r k_c k_ml / P_c) B_r with P_c = l_m / (g C_phi) (eq 3.36).
    """
    c_phi = concentration_factor(magnet_fraction)
    p_c = magnet_length / (gap * c_phi)
    return c_phi / (1.0 + recoil_permeability * k_c * k_ml / p_c) * remanence, p_c
