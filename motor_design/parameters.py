"""Winding design and electrical parameters (seed 3.5.3, eqs 3.79-3.88 and 3.94).

The seed computed the flux linkages with COMSOL. Here they are analytical, each part with its
source, in the amplitude-invariant dq frame (peak phase quantities; seed-guide erratum 7):

* magnet flux linkage: psi_m = k_w1 N_ph B_g1 D L / p, the fundamental of the rectangular
  gap field B_g1 = (4/pi) B_g sin(alpha_m pi/2) (seed eqs 3.23-3.24);
* air-gap inductance: winding-function theory over the actual slot layout (all space
  harmonics, i.e. magnetizing plus harmonic leakage), effective gap
  g_e = k_c (g + l_m/mu_r) (the magnet is a gap to the armature field);
  L_ij = mu_0 R L / g_e integral N_i N_j d theta; L_s = L_aa - L_ab
  (e.g. Lipo, "Analysis of Synchronous Machines", 2nd ed., 2012, ch. 2);
* slot leakage: slot permeance factors of Pyrhonen, Jokinen and Hrabovcova, "Design of
  Rotating Electrical Machines", 2008, sec 4.3 (d_3/(3 w) for the winding, the tapered shoe,
  the opening d_1/w_s and the tooth-tip term of eq 4.63), side-by-side coil sides so that
  every conductor of a slot links the same leakage flux;
* end winding: each tooth coil's two end turns closed into one circular loop of the same
  length, L = mu_0 N^2 r (ln(8 r/a) - 2) (Grover, "Inductance Calculations", 1946), mutual
  coupling between end windings neglected;
* phase resistance: seed eq 3.94 with the end-turn length of a tooth coil,
  l_et = pi/2 (w_tb + w_c) per end (a half circle around the tooth at the coil-side centre).

The number of turns per coil N (with a parallel paths) is chosen so that the voltage limit at
the base speed passes through (i_d, i_q) = (0, i_max): every voltage term grows linearly
with n = N / a (psi ~ n, L ~ n^2, R ~ n^2, i_max ~ 1/n), so n_exact is a ratio and N / a
is the largest ratio not above it (the base speed is then at least the target, unless even
N = 1 on the most paths is too many, which the result reports).

Modelling choices worth knowing: the tooth-tip leakage uses the magnetic gap g + l_m/mu_r
(the magnet is a gap to the armature field); with the mechanical gap instead L_s would be
about 12 % lower for the seed machine. psi_m takes the fundamental of a flat-top field over
the magnet arc (seed eq 3.23), where eq 3.32 spreads the gap flux over (1 + alpha_m)/2 of
the pole: 0.9 % apart for alpha_m = 0.9. The magnet length is then set for the optimum of
eq 3.88, psi_m / L_d = i_max, which does not depend on N.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from math import gcd

import numpy as np
from scipy.optimize import brentq

from .magnetic_circuit import MU_0, carter_coefficient
from .materials import Conductor
from .sizing import DesignError, Geometry, SizingInputs, machine_geometry, with_magnet_length
from .winding import WindingLayout

__all__ = [
    "ElectricalParameters",
    "InductanceParts",
    "end_turn_length",
    "magnet_flux_linkage",
    "inductance_parts",
    "phase_resistance",
    "current_limit",
    "electrical_parameters",
    "voltage_at",
    "base_speed",
    "turns_for_base_speed",
    "optimise_magnet_length",
    "magnet_eddy_loss",
    "rectangle_factor",
]


def end_turn_length(geom: Geometry) -> float:
    """End-turn length l_et [m] of a tooth coil, one end (seed Fig 3.30)."""
    r_mid = geom.R_sb - geom.d_3 / 2
    w_c = float(geom.slot_width(r_mid)) / 2  # one coil side fills half the slot
    return np.pi / 2 * (geom.w_tb + w_c)


def magnet_flux_linkage(geom: Geometry, turns_series: float) -> float:
    """Peak magnet flux linkage psi_m [Wb] of one phase (seed eqs 3.23-3.24)."""
    p = geom.poles // 2
    B_1 = 4 / np.pi * geom.B_g * np.sin(geom.alpha_m * np.pi / 2)
    return geom.k_w1 * turns_series * B_1 * 2 * geom.R_si * geom.L / p


def effective_gap(geom: Geometry, recoil_permeability: float) -> float:
    """Carter-corrected magnetic gap seen by the armature field [m]."""
    g_mag = geom.g + geom.l_m / recoil_permeability
    return carter_coefficient(geom.tau_s, geom.w_s, g_mag) * g_mag


@dataclass(frozen=True)
class InductanceParts:
    """Parts of the synchronous inductance L_d = L_q [H] (amplitude-invariant)."""

    air_gap_fundamental: float  # magnetizing, fundamental only
    air_gap_harmonic: float  # harmonic (differential) leakage of the winding
    slot: float  # slot and tooth-tip leakage
    end_winding: float
    slot_permeance_factor: float  # lambda_s [-]

    @property
    def total(self) -> float:
        return self.air_gap_fundamental + self.air_gap_harmonic + self.slot + self.end_winding


def slot_permeance_factor(geom: Geometry, g_mag: float) -> float:
    """Slot leakage permeance factor lambda_s [-] (Pyrhonen et al. 2008, sec 4.3)."""
    w_top = float(geom.slot_width(geom.R_sb - geom.d_3))  # slot width where the winding starts
    w_mid = float(geom.slot_width(geom.R_sb - geom.d_3 / 2))
    w_s = geom.w_s
    lam = geom.d_3 / (3 * w_mid) + geom.d_1 / w_s
    if geom.d_2 > 0:
        lam += geom.d_2 / (w_top - w_s) * np.log(w_top / w_s) if w_top > w_s * (1 + 1e-9) else geom.d_2 / w_s
    lam += 5 * g_mag / w_s / (5 + 4 * g_mag / w_s)  # tooth-tip leakage, eq 4.63
    return float(lam)


def inductance_parts(geom: Geometry, layout: WindingLayout, turns_per_coil: float, recoil_permeability: float):
    """Synchronous inductance parts for ``turns_per_coil`` (see the module docstring)."""
    p = geom.poles // 2
    g_mag = geom.g + geom.l_m / recoil_permeability
    g_e = effective_gap(geom, recoil_permeability)
    # air gap, all harmonics: winding functions between slots (exact for slot-centre conductors)
    W = layout.winding_function(turns_per_coil)
    M = MU_0 * geom.R_si * geom.L / g_e * (2 * np.pi / layout.slots) * (W.T @ W)
    L_gap = M[0, 0] - M[0, 1]
    N_ph = turns_per_coil * layout.coils_per_phase
    L_m1 = 1.5 * (2 / np.pi) * MU_0 * (2 * geom.R_si) * geom.L * (geom.k_w1 * N_ph) ** 2 / (p**2 * g_e)
    lam = slot_permeance_factor(geom, g_mag)
    c = layout.slot_conductors(turns_per_coil)
    S = MU_0 * geom.L * lam * (c.T @ c)
    L_slot = S[0, 0] - S[0, 1]
    l_et = end_turn_length(geom)
    r_e = l_et / np.pi
    a = np.sqrt(geom.A_s / 2 / np.pi)
    # uniform current in a round bundle of radius a (Grover's ring, thin-ring limit: r/a is
    # only 2-3 here, but the term is under 1 % of L_s)
    L_end_coil = MU_0 * turns_per_coil**2 * r_e * max(np.log(8 * r_e / a) - 1.75, 0.0)
    return InductanceParts(
        air_gap_fundamental=float(L_m1),
        air_gap_harmonic=float(L_gap - L_m1),
        slot=float(L_slot),
        end_winding=float(L_end_coil * layout.coils_per_phase),
        slot_permeance_factor=lam,
    )


def phase_resistance(geom: Geometry, layout: WindingLayout, turns_per_coil: float, conductor: Conductor, temperature_C):
    """Phase resistance R_ph [Ohm] (seed eq 3.94), single parallel path.

    R_ph = 2 N^2 N_coils rho (L + l_et) / (k_cp Omega), Omega = A_s / 2 the area of one coil side.
    """
    omega = geom.A_s / 2
    rho = conductor.resistivity(temperature_C)
    return 2 * turns_per_coil**2 * layout.coils_per_phase * rho * (geom.L + end_turn_length(geom)) / (
        geom.packing_factor * omega
    )


def current_limit(geom: Geometry, turns_per_coil: float, current_density: float) -> float:
    """Peak phase current [A] at rms current density ``current_density`` [A/m^2].

    The slot carries two coil sides of N turns: 2 N i_peak = sqrt(2) J k_cp A_s (eq 3.50).
    """
    return np.sqrt(2) * current_density * geom.packing_factor * geom.A_s / (2 * turns_per_coil)


def voltage_at(speed_elec, i_d, i_q, R_s, L_d, L_q, psi_m):
    """Steady-state phase voltage amplitude [V] (seed eq 3.71, amplitude-invariant)."""
    v_d = R_s * i_d - speed_elec * L_q * i_q
    v_q = R_s * i_q + speed_elec * (L_d * i_d + psi_m)
    return np.hypot(v_d, v_q)


def base_speed(pole_pairs, i_max, V_max, R_s, L_q, psi_m) -> float:
    """Mechanical speed [rad/s] where (0, i_max) reaches the voltage limit V_max."""
    a = (L_q * i_max) ** 2 + psi_m**2
    b = 2 * R_s * i_max * psi_m
    c = (R_s * i_max) ** 2 - V_max**2
    if c >= 0:
        return 0.0
    return float((-b + np.sqrt(b * b - 4 * a * c)) / (2 * a) / pole_pairs)


@dataclass(frozen=True)
class ElectricalParameters:
    """The machine as the dq model sees it (amplitude-invariant frame, SI)."""

    pole_pairs: int
    turns_per_coil: int
    parallel_paths: int
    turns_series: float  # per phase: turns_per_coil x coils per phase / parallel paths
    psi_m: float  # Wb
    L_d: float  # H
    L_q: float  # H
    R_s: float  # Ohm at resistance_temperature_C
    resistance_temperature_C: float
    end_turn_length: float  # m per end
    i_max: float  # A peak at the peak current density
    i_cont: float  # A peak at the continuous current density
    V_max: float  # V peak phase
    characteristic_current: float  # psi_m / L_d [A]
    base_speed: float  # rad/s mech, at i_max
    base_speed_continuous: float  # rad/s mech, at i_cont
    turns_exact: float  # N / a that puts the base speed exactly on target
    torque_dq_peak: float  # N m, 3/2 p psi_m i_max (MTPA of the SPM at the peak current)
    inductance: InductanceParts

    def to_dict(self) -> dict:
        d = asdict(self)
        d["inductance"]["total"] = self.inductance.total
        return d


def electrical_parameters(
    geom: Geometry,
    layout: WindingLayout,
    turns_per_coil: int,
    conductor: Conductor,
    recoil_permeability: float,
    current_density_peak: float,
    current_density_continuous: float,
    V_max: float,
    temperature_C: float,
    target_base_speed: float = float("nan"),
    parallel_paths: int = 1,
) -> ElectricalParameters:
    """All electrical parameters for N turns per coil and a parallel paths.

    With a paths each phase is N c / a series turns carrying the full phase current, so
    every formula takes the effective turns per coil n = N / a (psi ~ n, L ~ n^2, R ~ n^2,
    i_max ~ 1/n).
    """
    p = geom.poles // 2
    n = turns_per_coil / parallel_paths
    n_series = n * layout.coils_per_phase
    psi = magnet_flux_linkage(geom, n_series)
    parts = inductance_parts(geom, layout, n, recoil_permeability)
    L_s = parts.total
    R = phase_resistance(geom, layout, n, conductor, temperature_C)
    i_max = current_limit(geom, n, current_density_peak)
    i_cont = current_limit(geom, n, current_density_continuous)
    n_exact = float("nan")
    if np.isfinite(target_base_speed):
        v_per_turn = voltage_at(p * target_base_speed, 0.0, i_max, R, L_s, L_s, psi) / n
        n_exact = V_max / v_per_turn
    return ElectricalParameters(
        pole_pairs=p,
        turns_per_coil=int(turns_per_coil),
        parallel_paths=int(parallel_paths),
        turns_series=float(n_series),
        psi_m=float(psi),
        L_d=float(L_s),
        L_q=float(L_s),
        R_s=float(R),
        resistance_temperature_C=float(temperature_C),
        end_turn_length=float(end_turn_length(geom)),
        i_max=float(i_max),
        i_cont=float(i_cont),
        V_max=float(V_max),
        characteristic_current=float(psi / L_s),
        base_speed=base_speed(p, i_max, V_max, R, L_s, psi),
        base_speed_continuous=base_speed(p, i_cont, V_max, R, L_s, psi),
        turns_exact=float(n_exact),
        torque_dq_peak=float(1.5 * p * psi * i_max),
        inductance=parts,
    )


def turns_for_base_speed(n_exact: float, layout: WindingLayout) -> tuple[int, int]:
    """Turns per coil N and parallel paths a with the largest N / a not above ``n_exact``.

    a runs over the divisors of gcd(slots, pole pairs), the number of identical winding
    sections. If even N = 1 with the most paths exceeds ``n_exact`` the base speed falls
    short of its target; that choice (1, a_max) is returned and the caller says so.
    """
    t = gcd(layout.slots, layout.pole_pairs)
    paths = [a for a in range(1, t + 1) if t % a == 0]
    best = None
    for a in paths:
        N = int(np.floor(n_exact * a + 1e-9))
        if N >= 1 and (best is None or N / a > best[0] / best[1] + 1e-12):
            best = (N, a)
    return best if best is not None else (1, paths[-1])


def optimise_magnet_length(inp: SizingInputs, geom: Geometry, layout: WindingLayout):
    """Magnet length giving psi_m / L_d = i_max (seed eq 3.88) at fixed R_ro and L.

    Returns the new sizing inputs and geometry. The ratio is independent of N, so N = 1 is
    used. The magnet grows inward (the rotor yoke moves in); the stator is kept, as in the
    seed (Fig 3.21), so i_max does not change and the iron flux densities rise.
    """
    mu_r = inp.magnet.recoil_permeability

    def mismatch(l_m):
        g = machine_geometry(with_magnet_length(inp, l_m), geom.R_ro, geom.L, stator=geom)
        psi = magnet_flux_linkage(g, layout.coils_per_phase)
        L_s = inductance_parts(g, layout, 1, mu_r).total
        return psi / L_s / current_limit(g, 1, inp.current_density) - 1.0

    lo, hi = 0.2 * inp.magnet_length, inp.magnet_length
    f_lo = mismatch(lo)
    f_hi = mismatch(hi)
    while f_hi < 0 and f_lo < 0:
        lo, f_lo = hi, f_hi
        hi = hi * 1.25
        try:
            f_hi = mismatch(hi)
        except DesignError:
            raise DesignError(
                "optimise_magnet_length: psi_m / L_d stays below i_max for every magnet length "
                f"up to {lo * 1e3:.2f} mm that leaves room for the rotor; set "
                "optimise_magnet_length: false or change the design"
            ) from None
    if f_lo > 0 and f_hi > 0:
        # already above the optimum with the initial magnet: shorten it
        while f_lo > 0:
            hi, f_hi = lo, f_lo
            lo = lo * 0.5
            if lo < 1e-5:
                raise DesignError("optimise_magnet_length: no magnet length gives psi_m / L_d = i_max")
            f_lo = mismatch(lo)
    l_m = brentq(mismatch, lo, hi, xtol=1e-12, rtol=1e-12)
    new = with_magnet_length(inp, l_m)
    return new, machine_geometry(new, geom.R_ro, geom.L, stator=geom)


def rectangle_factor(ratio: float, terms: int = 50) -> float:
    """k(r) of :func:`magnet_eddy_loss`: the resistance-limited eddy loss of a rectangular piece
    of aspect ratio r = long / short side >= 1 over that of a strip as wide and infinitely
    long (the torsion constant of the rectangle over a^3 c / 3)."""
    r = float(ratio)
    if not r >= 1.0:
        raise ValueError(f"rectangle_factor: ratio {ratio!r}: the long side over the short one, >= 1")
    n = np.arange(1, 2 * terms, 2, dtype=float)
    return float(1.0 - 192.0 / np.pi**5 / r * np.sum(np.tanh(n * np.pi * r / 2) / n**5))


def magnet_eddy_loss(geom: Geometry, layout: WindingLayout, turns_series: float, resistivity: float,
                     recoil_permeability: float, speed, current, harmonics: int = 30,
                     segments_circumferential: int = 1, segments_axial: int = 1):  # fmt: skip
    """Magnet eddy loss [W] at ``speed`` [rad/s] and peak ``current`` [A] from the stator MMF
    space harmonics: a rough estimate, an upper one (the eddy currents' reaction on the gap
    field is neglected but for the skin effect).

    Each harmonic of nu pole pairs has the amplitude B_nu = mu_0 (3/2)(4/pi) k_w,nu N_ph i /
    (2 nu g_e) per peak ampere; it turns forward or backward (from the phase sequence of its
    EMFs) and the rotor sees it at |p -/+ nu| w_m. Each magnet is cut into
    ``segments_circumferential`` pieces across its width b = alpha_m tau_p and
    ``segments_axial`` along the stack L; in a piece of width w (the piece's width, or the
    harmonic's half wavelength if shorter) and length l the resistance-limited loss density of
    a uniform alternating normal field is sigma w_s^2 B^2 a^2 / 24 k(c / a), a = min(w, l),
    c = max(w, l), with the rectangle's factor

        k(r) = 1 - (192 / pi^5) (1 / r) sum over odd n of tanh(n pi r / 2) / n^5

    (the eddy-current stream function is Prandtl's torsion function of the piece: k is the
    rectangle's torsion constant over the thin strip's a^3 c / 3; k(inf) = 1, k(1) = 0.422),
    times the skin-effect factor F(x) = (3/x)(sinh x - sin x)/(cosh x - cos x), x = a / delta
    (Lammeraner and Stafl, "Eddy Currents", 1964), with the skin depth at each slip
    frequency. Cutting a wide magnet into n pieces divides the loss by about n^2 (Ishak, Zhu
    and Howe, IEEE Trans. Magn. 41(9), 2005, on segmented magnets of fractional-slot machines).
    """
    speed, current = np.broadcast_arrays(np.asarray(speed, float), np.asarray(current, float))
    p = layout.pole_pairs
    g_e = effective_gap(geom, recoil_permeability)
    theta = 2 * np.pi * np.arange(layout.slots) / layout.slots
    c = layout.slot_conductors()
    b = geom.alpha_m * geom.theta_p * geom.R_ro / segments_circumferential
    l_piece = geom.L / segments_axial
    volume = geom.alpha_m * np.pi * (geom.R_ro**2 - (geom.R_ro - geom.l_m) ** 2) * geom.L
    sigma = 1 / resistivity
    total = np.zeros(speed.shape)
    for nu in range(1, harmonics * p + 1):
        if nu == p:
            continue
        e = np.exp(-1j * nu * theta) @ c  # EMF phasors of the three phases for harmonic nu
        if abs(e[0]) < 1e-9 * np.abs(c[:, 0]).sum():
            continue
        ratio = e[1] / e[0]
        if np.isclose(ratio, np.exp(-2j * np.pi / 3), atol=1e-6):
            slip = abs(p - nu)
        elif np.isclose(ratio, np.exp(2j * np.pi / 3), atol=1e-6):
            slip = p + nu
        else:
            continue  # pulsating triplen: no net rotating field from balanced currents
        kw = float(layout.winding_factor(nu))
        B = MU_0 * 1.5 * 4 / np.pi * kw * turns_series * current / (2 * nu * g_e)
        b_eff = min(b, np.pi * geom.R_ro / nu)
        a, c_long = min(b_eff, l_piece), max(b_eff, l_piece)
        w = slip * speed
        delta = np.sqrt(2 * resistivity / (np.maximum(w, 1e-9) * MU_0 * recoil_permeability))
        x = np.minimum(a / delta, 50.0)
        F = np.where(x < 1e-3, 1.0, 3 / np.maximum(x, 1e-3) * (np.sinh(x) - np.sin(x)) / (np.cosh(x) - np.cos(x) + 1e-300))
        total += volume * sigma * w**2 * B**2 * a**2 / 24 * rectangle_factor(c_long / a) * F
    return total
