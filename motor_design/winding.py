"""Winding layout by the star of slots, winding factors and winding functions.

The seed's eq 3.53 (k_p = int(N_spp)/N_spp) gives zero for the 6-slot / 4-pole machine it
designs (N_spp = 1/2); the winding factor here comes from the actual layout instead
(seed-guide erratum 3). Method: the star of slots (e.g. Bianchi and Dai Pre, "Use of the star
of slots in designing fractional-slot single-layer synchronous motors", IEE Proc. EPA 153(3),
2006; Pyrhonen, Jokinen, Hrabovcova, "Design of Rotating Electrical Machines", 2008, sec 2.13).

A double-layer winding with coil pitch ``y`` slots is assumed: coil ``k`` goes out in slot
``k`` and back in slot ``k + y``, so there are as many coils as slots. Each coil is given to
the phase whose 60-degree phase belt its EMF phasor falls in. ``y = 1`` is the tooth-coil
(concentrated) winding of the seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import gcd

import numpy as np

__all__ = [
    "WindingLayout",
    "WindingError",
    "winding_layout",
    "default_coil_pitch",
]


class WindingError(ValueError):
    """The slot/pole combination has no balanced winding."""


# Phase belts (electrical angle of the coil EMF phasor, lagging, relative to the first
# coil): 0 deg +A, 60 deg -C, 120 deg +B, 180 deg -A, 240 deg +C, 300 deg -B.
_BELTS = [(0, +1), (2, -1), (1, +1), (0, -1), (2, +1), (1, -1)]


def default_coil_pitch(slots: int, pole_pairs: int) -> int:
    """Coil pitch [slots]: one slot (tooth coils) when there is less than one slot per
    pole, else the whole number of slots closest to the pole pitch (halves round up)."""
    pole_pitch = slots / (2 * pole_pairs)
    return 1 if pole_pitch < 2 else int(np.floor(pole_pitch + 0.5))


@dataclass(frozen=True)
class WindingLayout:
    """A double-layer, single-path winding.

    Attributes
    ----------
    slots, pole_pairs, phases, coil_pitch : int
    coil_phase : ndarray of int, (slots,)   Phase index (0 = A, 1 = B, 2 = C) of coil k.
    coil_sign : ndarray of int, (slots,)    +1 or -1: the coil's connection polarity.
    """

    slots: int
    pole_pairs: int
    phases: int
    coil_pitch: int
    coil_phase: np.ndarray
    coil_sign: np.ndarray

    @property
    def coils_per_phase(self) -> int:
        return self.slots // self.phases

    @property
    def slots_per_pole_per_phase(self) -> float:
        """N_spp = N_s / (2 p N_ph) (seed 3.4.2)."""
        return self.slots / (2 * self.pole_pairs * self.phases)

    def slot_conductors(self, turns_per_coil: float = 1.0) -> np.ndarray:
        """Signed turns of each phase in each slot, shape (slots, phases).

        Positive is the 'go' side of a positively connected coil.
        """
        c = np.zeros((self.slots, self.phases))
        for k in range(self.slots):
            ph, s = self.coil_phase[k], self.coil_sign[k]
            c[k, ph] += s * turns_per_coil
            c[(k + self.coil_pitch) % self.slots, ph] -= s * turns_per_coil
        return c

    def winding_factor(self, harmonic: int | np.ndarray | None = None) -> np.ndarray:
        """Winding factor of phase A for field harmonics of ``harmonic`` pole pairs.

        ``harmonic`` defaults to the working harmonic (``pole_pairs``). The factor is the
        magnitude of the phasor sum of the phase's coil-side EMFs divided by their number
        (distribution and pitch factors together).
        """
        nu = np.atleast_1d(self.pole_pairs if harmonic is None else harmonic).astype(float)
        theta = 2 * np.pi * np.arange(self.slots) / self.slots
        c = self.slot_conductors()[:, 0]
        emf = np.abs(np.exp(-1j * np.outer(nu, theta)) @ c)
        kw = emf / (2 * self.coils_per_phase)  # coil sides of the phase, cancelling ones included
        return kw if np.ndim(harmonic) else kw[0]

    def phase_emf_phasors(self) -> np.ndarray:
        """Complex fundamental EMF of each phase (unit coil-side EMFs), shape (phases,)."""
        theta = 2 * np.pi * np.arange(self.slots) / self.slots
        return np.exp(-1j * self.pole_pairs * theta) @ self.slot_conductors()

    def winding_function(self, turns_per_coil: float = 1.0) -> np.ndarray:
        """Zero-mean winding function of each phase between slots, shape (slots, phases).

        Row k is the value on the arc between slot k and slot k + 1, conductors being
        concentrated at the slot centres. Its integral gives the air-gap inductances
        (winding-function theory): L_ij = mu_0 r L / g_e * sum_k N_i[k] N_j[k] * 2 pi / N_s.
        """
        turns = np.cumsum(self.slot_conductors(turns_per_coil), axis=0)
        return turns - turns.mean(axis=0)


def winding_layout(slots: int, poles: int, phases: int = 3, coil_pitch: int | None = None):
    """Lay out a balanced double-layer winding by the star of slots.

    Raises
    ------
    WindingError
        If the combination has no balanced ``phases``-phase winding: the number of slots
        must be a multiple of ``phases * gcd(slots, pole pairs)`` (each phase then gets the
        same coils with EMFs 360/phases degrees apart), poles must be even, and the layout
        found must be balanced.
    """
    if poles % 2:
        raise WindingError(f"poles = {poles}: must be even")
    p = poles // 2
    if phases != 3:
        raise WindingError(f"phases = {phases}: only 3-phase windings are supported")
    t = gcd(slots, p)
    if slots % (phases * t):
        raise WindingError(
            f"slots = {slots}, poles = {poles}: no balanced {phases}-phase winding "
            f"(slots must be a multiple of phases * gcd(slots, pole pairs) = {phases * t})"
        )
    y = default_coil_pitch(slots, p) if coil_pitch is None else int(coil_pitch)
    if not 1 <= y < slots:
        raise WindingError(f"coil_pitch = {y}: must be between 1 and slots - 1 = {slots - 1}")
    theta = 2 * np.pi * np.arange(slots) / slots
    coil_emf = np.exp(-1j * p * theta) - np.exp(-1j * p * np.roll(theta, -y))
    if np.any(np.abs(coil_emf) < 1e-9):
        raise WindingError(f"coil_pitch = {y}: coils link no fundamental flux with {poles} poles")
    # Lag angle of each coil EMF relative to coil 0, in [0, 360) degrees.
    lag = np.degrees(np.angle(coil_emf[0] / coil_emf)) % 360.0
    belt = np.floor((lag + 30.0 + 1e-7) / 60.0).astype(int) % 6
    phase = np.array([_BELTS[b][0] for b in belt])
    sign = np.array([_BELTS[b][1] for b in belt])
    layout = WindingLayout(slots, p, phases, y, phase, sign)
    counts = np.bincount(phase, minlength=phases)
    e = layout.phase_emf_phasors()
    balanced = (
        np.all(counts == counts[0])
        and np.allclose(np.abs(e), np.abs(e[0]), rtol=1e-9)
        and np.allclose(e[1] / e[0], np.exp(-2j * np.pi / 3), atol=1e-9)
        and np.allclose(e[2] / e[0], np.exp(+2j * np.pi / 3), atol=1e-9)
    )
    if not balanced:
        raise WindingError(f"slots = {slots}, poles = {poles}: the star of slots gives no balanced winding")
    return layout
