"""Named material data, each value with its source.

A spec names a material (``magnet: NdFeB-seed``) or gives its properties inline; the
registries below are the named sets. Values are SI.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Magnet", "Steel", "Conductor", "MAGNETS", "STEELS", "CONDUCTORS"]


@dataclass(frozen=True)
class Magnet:
    """Permanent-magnet material, linear recoil line B = B_r + mu_0 mu_r H (seed eq 3.22).

    Attributes
    ----------
    remanence : float        B_r at 20 degC [T].
    recoil_permeability : float  mu_r [-].
    density : float          [kg/m^3].
    temp_coeff_Br : float    Reversible temperature coefficient of B_r [1/K].
    coercivity_intrinsic : float  H_cJ at 20 degC [A/m] (knee of the J-H curve).
    temp_coeff_HcJ : float   Reversible temperature coefficient of H_cJ [1/K].
    resistivity : float      [Ohm m] (for magnet eddy-current estimates).
    source : str
    """

    name: str
    remanence: float
    recoil_permeability: float
    density: float
    temp_coeff_Br: float
    coercivity_intrinsic: float
    temp_coeff_HcJ: float
    resistivity: float
    source: str


@dataclass(frozen=True)
class Steel:
    """Electrical steel: saturation design limit, density and iron-loss coefficients.

    Iron loss per unit mass (seed eq 3.92, Bertotti's separation):
    p = k_h B^alpha f + k_e B^2 f^2 + k_a B^1.5 f^1.5 [W/kg], B peak [T], f [Hz].
    """

    name: str
    max_flux_density: float  # T, design limit B_max
    density: float  # kg/m^3
    k_h: float  # W/(kg T^alpha Hz)
    alpha: float
    k_e: float  # W/(kg T^2 Hz^2)
    k_a: float  # W/(kg T^1.5 Hz^1.5)
    conductivity_thermal: float  # W/(m K), in the lamination plane
    source: str
    # the magnetisation curve (the finite-element check): polarisation J [T] against H [A/m]
    bh_H: tuple = ()
    bh_J: tuple = ()
    bh_source: str = ""


@dataclass(frozen=True)
class Conductor:
    """Winding conductor."""

    name: str
    resistivity_20C: float  # Ohm m
    temp_coeff: float  # 1/K
    density: float  # kg/m^3
    source: str

    def resistivity(self, temperature_C):
        """Resistivity [Ohm m] at ``temperature_C`` [degC] (linear law)."""
        return self.resistivity_20C * (1.0 + self.temp_coeff * (temperature_C - 20.0))


MAGNETS: dict[str, Magnet] = {
    "NdFeB-seed": Magnet(
        name="NdFeB-seed",
        remanence=1.25,
        recoil_permeability=1.05,
        density=7500.0,
        temp_coeff_Br=-0.0012,
        coercivity_intrinsic=1.59e6,
        temp_coeff_HcJ=-0.0055,
        resistivity=1.5e-6,
        source=(
            "B_r and mu_r: seed Table 3.6 (sintered NdFeB). The seed gives nothing else; "
            "density 7500 kg/m^3, alpha(B_r) = -0.12 %/K, H_cJ = 1590 kA/m with "
            "-0.55 %/K and resistivity 1.5 uOhm m are typical of a sintered NdFeB grade of "
            "that remanence with 150 degC rating (SH class), e.g. N40SH datasheets "
            "(assumed grade)."
        ),
    ),
}

STEELS: dict[str, Steel] = {
    "M400-50A": Steel(
        name="M400-50A",
        max_flux_density=1.6,
        density=7650.0,
        # k_e = pi^2 sigma d^2 / (6 rho) with sigma = 2.22e6 S/m (Modelica MSL
        # Magnetic.FluxTubes.Material.SoftMagnetic M400-50A), d = 0.5 mm, rho = 7650:
        # pi^2 * 2.22e6 * 0.25e-6 / (6 * 7650) = 1.19e-4.
        k_e=1.19e-4,
        # k_h from the grade's definition, at most 4.00 W/kg at 1.5 T and 50 Hz (EN 10106):
        # k_h = (4.00 - k_e 1.5^2 50^2) / (1.5^2 * 50) = 0.0296 with alpha = 2, k_a = 0.
        k_h=0.0296,
        alpha=2.0,
        k_a=0.0,
        conductivity_thermal=28.0,
        source=(
            "B_max 1.6 T and density 7650 kg/m^3: seed Table 3.7. Loss coefficients "
            "derived from the EN 10106 grade limit 4.00 W/kg at 1.5 T, 50 Hz and the "
            "conductivity 2.22e6 S/m of the Modelica Standard Library M400-50A data; no "
            "published excess-loss coefficient was found, so k_a = 0. Thermal "
            "conductivity 28 W/(m K) in plane: typical of 2 % Si non-oriented steel."
        ),
        bh_H=(75, 84, 93, 104, 117, 134, 159, 199, 282, 505, 1284, 3343, 6787, 11712, 19044, 50e3),
        bh_J=(0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9, 2.0),
        bh_source=(
            "Modelica Standard Library, Magnetic.FluxTubes.Material.SoftMagnetic.RawData.M400_50A "
            "(50 Hz, 0/90 deg; J_sat = 2.0 T at H_sat = 50 kA/m, the last point)"
        ),
    ),
}

CONDUCTORS: dict[str, Conductor] = {
    "copper": Conductor(
        name="copper",
        resistivity_20C=1.72e-8,
        temp_coeff=0.00393,
        density=8890.0,
        source="Annealed copper (IEC 60028): 1.7241e-8 Ohm m at 20 degC, 0.393 %/K; 8890 kg/m^3.",
    ),
}
