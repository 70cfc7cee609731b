"""Fluid properties and heat-transfer correlations, each with its source.

Arrays in, arrays out; SI units.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "WATER_50C",
    "AIR_60C",
    "gnielinski_h",
    "flat_plate_h",
    "radiation_h",
    "air_gap_h",
    "end_space_h",
    "impregnated_winding_conductivity",
]

# Water at 50 degC and air at 60 degC: Incropera, DeWitt, Bergman, Lavine, "Fundamentals of
# Heat and Mass Transfer", 6th ed., Tables A.6 (saturated water, 323 K) and A.4 (air, 333 K).
WATER_50C = dict(rho=988.0, cp=4181.0, k=0.644, mu=5.47e-4, Pr=3.56)
AIR_60C = dict(rho=1.06, cp=1007.0, k=0.0287, nu=1.89e-5, Pr=0.70)
SIGMA_SB = 5.670374419e-8  # W/(m^2 K^4)


def gnielinski_h(flow, width, height, fluid=WATER_50C):
    """Convection coefficient [W/(m^2 K)] in a rectangular duct carrying ``flow`` [m^3/s].

    Turbulent: Gnielinski (1976), Nu = (f/8)(Re - 1000) Pr / (1 + 12.7 sqrt(f/8)(Pr^(2/3) - 1))
    with Petukhov's f = (0.79 ln Re - 1.64)^-2, valid for 3000 < Re < 5e6 (VDI Heat Atlas,
    G1). Laminar, fully developed: Nu = 4.36. Linear blend for 2300 < Re < 3000.
    Returns h, Re.
    """
    d_h = 2 * width * height / (width + height)
    v = flow / (width * height)
    re = fluid["rho"] * v * d_h / fluid["mu"]
    pr = fluid["Pr"]
    re_t = np.maximum(re, 3000.0)
    f = (0.79 * np.log(re_t) - 1.64) ** -2
    nu_t = (f / 8) * (re_t - 1000) * pr / (1 + 12.7 * np.sqrt(f / 8) * (pr ** (2 / 3) - 1))
    w = np.clip((re - 2300.0) / 700.0, 0.0, 1.0)
    nu = (1 - w) * 4.36 + w * nu_t
    return nu * fluid["k"] / d_h, re


def flat_plate_h(velocity, length, fluid=AIR_60C):
    """Mean forced-convection coefficient [W/(m^2 K)] of a plate of ``length`` in a parallel
    flow (Incropera eqs 7.30 and 7.38): laminar Nu = 0.664 Re^0.5 Pr^(1/3), mixed
    Nu = (0.037 Re^0.8 - 871) Pr^(1/3) above Re = 5e5."""
    re = np.maximum(velocity * length / fluid["nu"], 1.0)
    pr3 = fluid["Pr"] ** (1 / 3)
    nu = np.where(re < 5e5, 0.664 * np.sqrt(re) * pr3, (0.037 * re**0.8 - 871) * pr3)
    return nu * fluid["k"] / length


def radiation_h(emissivity, temperature_K):
    """Linearised radiation coefficient 4 eps sigma T^3 [W/(m^2 K)] to surroundings."""
    return 4 * emissivity * SIGMA_SB * temperature_K**3


def air_gap_h(speed, radius, gap, fluid=AIR_60C):
    """Air-gap convection [W/(m^2 K)] between a rotating rotor and the stator bore.

    Taylor number Ta = w^2 r_m g^3 / nu^2 (geometric factor 1 for g << r); Becker and Kaye
    (1962), as used by Staton and Cavagnino (IEEE TIE 55(10), 2008): Nu = 2 (laminar,
    conduction) below Ta = 1700, 0.128 Ta^0.367 up to 1e4, 0.409 Ta^0.241 up to 1e7; Nu on
    the hydraulic diameter 2 g.
    """
    r_m = radius + gap / 2
    ta = np.asarray(speed, float) ** 2 * r_m * gap**3 / fluid["nu"] ** 2
    nu = np.where(ta < 1700, 2.0, np.where(ta < 1e4, 0.128 * ta**0.367, 0.409 * np.minimum(ta, 1e7) ** 0.241))
    return nu * fluid["k"] / (2 * gap)


def end_space_h(speed, rotor_radius, k1=15.0, k2=0.4, k3=0.9):
    """End-space convection [W/(m^2 K)]: h = k1 (1 + k2 v^k3) with v the rotor peripheral
    speed (Staton and Cavagnino 2008; the coefficients are Motor-CAD's defaults for the
    end winding and end caps)."""
    v = np.abs(np.asarray(speed, float)) * rotor_radius
    return k1 * (1 + k2 * v**k3)


def impregnated_winding_conductivity(packing_factor, k_copper=400.0, k_resin=0.2):
    """Transverse conductivity [W/(m K)] of copper wires in impregnation resin: the
    Hashin-Shtrikman lower bound (Maxwell's formula) for parallel cylinders,
    k = k_r ((1 + f) k_c + (1 - f) k_r) / ((1 - f) k_c + (1 + f) k_r), f the copper fraction."""
    f = packing_factor
    return k_resin * ((1 + f) * k_copper + (1 - f) * k_resin) / ((1 - f) * k_copper + (1 + f) * k_resin)
