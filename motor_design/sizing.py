"""Sizing in the constant-torque region: Hanselman's procedure (seed 3.4.2, eqs 3.37-3.52).

For a rotor radius R_ro the whole cross-section follows from the fixed parameters: the
air-gap flux density from the magnetic circuit, the back-iron and tooth widths from B_max,
the slot from what is left between the bore and the back iron. The rotor radius is then
root-found (``scipy.optimize.brentq``) for the target torque at the design current density.

Corrections to the seed (seed guide): R_si = R_ro + g (eq 3.38), tau_s = R_si theta_s
(eq 3.39), and the winding factor from the winding layout instead of eq 3.53.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.optimize import brentq

from .magnetic_circuit import air_gap_flux_density, carter_coefficient, concentration_factor, magnet_leakage_factor
from .materials import Magnet, Steel
from .winding import WindingLayout, winding_layout

__all__ = ["SizingInputs", "Geometry", "DesignError", "machine_geometry", "size_rotor", "sizing_inputs_from_spec"]


class DesignError(ValueError):
    """The design cannot meet its target: the message says which quantity and why."""


@dataclass(frozen=True)
class SizingInputs:
    """Fixed parameters of the sizing (seed Table 3.7), SI.

    Exactly one of ``stack_length``, ``length_to_diameter`` and ``shear_stress`` is set.
    """

    poles: int
    slots: int
    phases: int
    magnet: Magnet
    steel: Steel
    current_density: float  # A/m^2 rms, J_max
    air_gap: float  # m
    magnet_fraction: float
    packing_factor: float
    stacking_factor: float
    slot_opening: float  # m
    shoe_depth_fraction: float
    magnet_length: float  # m
    rotor_to_stator_radius_ratio: float
    stack_length: float | None = None  # m
    length_to_diameter: float | None = None
    shear_stress: float | None = None  # Pa
    torque_model: str = "hanselman"  # key of TORQUE_MODELS

    @property
    def layout(self) -> WindingLayout:
        return winding_layout(self.slots, self.poles, self.phases, coil_pitch=1)


def sizing_inputs_from_spec(motor) -> SizingInputs:
    """Build :class:`SizingInputs` from a validated ``MotorSpec``."""
    return SizingInputs(
        poles=motor.poles,
        slots=motor.slots,
        phases=motor.phases,
        magnet=motor.magnet_material(),
        steel=motor.steel_material(),
        current_density=motor.current_density_peak,
        air_gap=motor.air_gap,
        magnet_fraction=motor.magnet_fraction,
        packing_factor=motor.packing_factor,
        stacking_factor=motor.stacking_factor,
        slot_opening=motor.slot_opening,
        shoe_depth_fraction=motor.shoe_depth_fraction,
        magnet_length=motor.permeance_coefficient * motor.air_gap,  # eq 3.37, C_phi taken as 1 as the seed does
        rotor_to_stator_radius_ratio=motor.rotor_to_stator_radius_ratio,
        stack_length=motor.stack_length,
        length_to_diameter=motor.length_to_diameter,
        shear_stress=motor.shear_stress,
        torque_model=motor.sizing_torque_model,
    )


def torque_hanselman(k_w1, B_g, L, R_ro, R_si, alpha_m, slots, poles, phases, I_s):
    """Seed eq 3.52: T = 3/2 N_m k_w B_g L N_spp I_s R_ro (flat-top B_g at R_ro)."""
    return 1.5 * poles * k_w1 * B_g * L * (slots / poles / phases) * I_s * R_ro


def torque_fundamental(k_w1, B_g, L, R_ro, R_si, alpha_m, slots, poles, phases, I_s):
    """The dq torque 3/2 p psi_m i_max of the same machine: eq 3.52 with the fundamental
    B_1 = (4/pi) B_g sin(alpha_m pi/2) at the bore R_si instead of B_g at R_ro. Larger than
    eq 3.52 by (4/pi) sin(alpha_m pi/2) R_si/R_ro (1.27 for the seed machine), which is why
    the seed finds Hanselman's procedure conservative against FEM (its Fig 3.10)."""
    B_1 = 4 / np.pi * B_g * np.sin(alpha_m * np.pi / 2)
    return 1.5 * poles * k_w1 * B_1 * L * (slots / poles / phases) * I_s * R_si


TORQUE_MODELS = {"hanselman": torque_hanselman, "fundamental": torque_fundamental}


@dataclass(frozen=True)
class Geometry:
    """Cross-section and magnetic quantities of a sized machine (SI; Fig 3.9 names)."""

    poles: int
    slots: int
    phases: int
    R_ro: float  # rotor outer radius (magnet surface)
    R_ri: float  # rotor back-iron inner radius (shaft)
    R_si: float  # stator inner (bore) radius
    R_sb: float  # slot bottom radius
    R_so: float  # stator outer radius
    L: float  # stack length
    g: float  # air gap
    l_m: float  # magnet radial length
    w_bi: float  # back-iron width (stator yoke and rotor yoke)
    w_tb: float  # tooth body width
    w_s: float  # slot opening
    d_1: float  # shoe tip depth
    d_2: float  # shoe taper depth
    d_3: float  # winding depth of the slot
    d_s: float  # slot depth R_sb - R_si
    A_s: float  # slot area (both coil sides) (eq 3.44)
    theta_p: float  # pole pitch angle
    theta_s: float  # slot pitch angle
    tau_p: float  # pole pitch at the bore
    tau_s: float  # slot pitch at the bore
    alpha_m: float
    k_c: float
    k_ml: float
    C_phi: float
    P_c: float
    B_g: float  # air-gap flux density (eq 3.35)
    phi_g: float  # air-gap flux per pole (eq 3.29)
    B_tooth: float
    B_back_iron: float
    k_w1: float  # fundamental winding factor from the layout
    N_spp: float
    N_sm: float
    current_density: float  # A/m^2 rms used for the torque
    packing_factor: float
    stacking_factor: float
    slot_current_peak: float  # A, eq 3.50
    torque: float  # N m at current_density (eq 3.52)
    shear_stress: float  # Pa, T / (2 pi R_ro^2 L) (eq 3.15)

    def to_dict(self) -> dict:
        return asdict(self)

    def slot_width(self, r):
        """Slot width [m] at radius ``r`` in the winding region (parallel teeth)."""
        return self.theta_s * np.asarray(r) - self.w_tb


def _stack_length(inp: SizingInputs, R_ro: float, torque_per_length=None) -> float:
    if inp.stack_length is not None:
        return inp.stack_length
    if inp.length_to_diameter is not None:
        return inp.length_to_diameter * 2 * R_ro
    raise AssertionError("shear-stress sizing is handled by size_rotor")


def machine_geometry(inp: SizingInputs, R_ro: float, L: float | None = None, stator: Geometry | None = None) -> Geometry:
    """The whole cross-section for rotor radius ``R_ro`` (seed eqs 3.29-3.52).

    With ``stator`` given, its stator (radii, teeth, slots) and its back-iron width are kept
    and only the magnetic circuit is solved again: this is how the magnet is lengthened for
    eq 3.88 (the seed changes the magnet, Fig 3.21); the iron flux densities then rise
    above B_max in proportion to the air-gap flux.

    Raises
    ------
    DesignError
        If the slot closes (no room for the winding between teeth and back iron).
    """
    L = _stack_length(inp, R_ro) if L is None else L
    mag = inp.magnet
    g, l_m, a_m = inp.air_gap, inp.magnet_length, inp.magnet_fraction
    R_si = R_ro + g  # eq 3.38 corrected
    theta_p = 2 * np.pi / inp.poles
    theta_s = 2 * np.pi / inp.slots
    tau_p = R_si * theta_p  # eq 3.39
    tau_s = R_si * theta_s  # eq 3.39 corrected
    k_c = carter_coefficient(tau_s, inp.slot_opening, g)
    k_ml = magnet_leakage_factor(l_m, mag.recoil_permeability, a_m, tau_p, g)
    B_g, P_c = air_gap_flux_density(mag.remanence, mag.recoil_permeability, l_m, g, a_m, k_c, k_ml)
    A_g = tau_p * L * (1 + a_m) / 2  # eq 3.32
    phi_g = B_g * A_g
    B_max, k_st = inp.steel.max_flux_density, inp.stacking_factor
    N_spp = inp.slots / inp.poles / inp.phases
    N_sm = N_spp * inp.phases  # slots per magnet pole
    if stator is None:
        w_bi = phi_g / (2 * B_max * k_st * L)  # eq 3.46
        w_tb = phi_g / (N_sm * B_max * k_st * L)  # eq 3.47
        R_so = R_ro / inp.rotor_to_stator_radius_ratio
        R_sb = R_so - w_bi
        d_shoe = inp.shoe_depth_fraction * w_tb  # eq 3.42
    else:
        w_bi, w_tb, R_so, R_sb = stator.w_bi, stator.w_tb, stator.R_so, stator.R_sb
        d_shoe = stator.d_1 + stator.d_2
    d_s = R_sb - R_si
    d_3 = d_s - d_shoe  # eq 3.43
    A_s = d_3 * (theta_s * (R_sb - d_3 / 2) - w_tb)  # eq 3.44
    w_inner = theta_s * (R_sb - d_3) - w_tb  # slot width at the top of the winding region
    R_ri = R_ro - l_m - w_bi  # eq 3.38
    if d_3 <= 0 or A_s <= 0 or w_inner <= 0 or R_ri <= 0 or R_si * theta_s <= inp.slot_opening:
        raise DesignError(
            f"R_ro = {R_ro * 1e3:.2f} mm leaves no slot (depth {d_3 * 1e3:.2f} mm, width at the top "
            f"{w_inner * 1e3:.2f} mm) or no shaft (R_ri = {R_ri * 1e3:.2f} mm)"
        )
    layout = inp.layout
    k_w1 = float(layout.winding_factor())
    I_s = np.sqrt(2) * inp.current_density * inp.packing_factor * A_s  # eq 3.50
    # eq 3.52 (or the fundamental variant) with k_d k_p replaced by the layout's k_w1
    torque = TORQUE_MODELS[inp.torque_model](k_w1, B_g, L, R_ro, R_si, a_m, inp.slots, inp.poles, inp.phases, I_s)
    return Geometry(
        poles=inp.poles, slots=inp.slots, phases=inp.phases,
        R_ro=R_ro, R_ri=R_ri, R_si=R_si, R_sb=R_sb, R_so=R_so, L=L, g=g, l_m=l_m,
        w_bi=w_bi, w_tb=w_tb, w_s=inp.slot_opening, d_1=d_shoe / 2, d_2=d_shoe / 2, d_3=d_3, d_s=d_s,
        A_s=A_s, theta_p=theta_p, theta_s=theta_s, tau_p=tau_p, tau_s=tau_s, alpha_m=a_m,
        k_c=float(k_c), k_ml=float(k_ml), C_phi=float(concentration_factor(a_m)), P_c=float(P_c),
        B_g=float(B_g), phi_g=float(phi_g),
        B_tooth=float(phi_g / (N_sm * k_st * L * w_tb)), B_back_iron=float(phi_g / (2 * k_st * L * w_bi)),
        k_w1=k_w1, N_spp=N_spp, N_sm=N_sm, current_density=inp.current_density,
        packing_factor=inp.packing_factor, stacking_factor=k_st,
        slot_current_peak=float(I_s), torque=float(torque),
        shear_stress=float(torque / (2 * np.pi * R_ro**2 * L)),
    )  # fmt: skip


def _radius_bracket(inp: SizingInputs, f):
    """Smallest feasible radius and a radius where the torque exceeds the target."""
    radii = np.geomspace(2e-3, 1.0, 400)
    vals = []
    for r in radii:
        try:
            vals.append(f(r))
        except DesignError:
            vals.append(np.nan)
    vals = np.array(vals)
    ok = np.isfinite(vals)
    sign = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(vals[:-1]) != np.sign(vals[1:])))
    return radii, vals, sign


def size_rotor(inp: SizingInputs, target_torque: float) -> Geometry:
    """Root-find the rotor radius giving ``target_torque`` at the design current density.

    With a shear stress given instead of a length, L = T / (2 pi sigma R_ro^2) (eq 3.15)
    at each trial radius.

    Raises
    ------
    DesignError
        If no radius up to 1 m reaches the target torque.
    """

    def length(r):
        if inp.shear_stress is not None:
            return target_torque / (2 * np.pi * inp.shear_stress * r**2)
        return None

    def f(r):
        return machine_geometry(inp, r, length(r)).torque / target_torque - 1.0

    radii, vals, sign = _radius_bracket(inp, f)
    if not sign.size:
        best = np.nanmax(vals) if np.isfinite(vals).any() else np.nan
        raise DesignError(
            f"design_torque_Nm = {target_torque:g}: no rotor radius up to 1 m reaches it at "
            f"{inp.current_density / 1e6:g} A/mm^2 (best {(best + 1) * target_torque:.3g} Nm); "
            "allowed: a smaller torque, a higher current density or a longer stack"
        )
    j = sign[0]
    r = brentq(f, radii[j], radii[j + 1], xtol=1e-12, rtol=1e-12)
    return machine_geometry(inp, r, length(r))


def with_magnet_length(inp: SizingInputs, l_m: float) -> SizingInputs:
    return replace(inp, magnet_length=l_m)
