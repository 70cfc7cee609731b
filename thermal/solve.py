"""Closed-form steady state and transient of the linear network, batched over points.

    C dT/dt = -(G - D) T + G_b T_b + P_0

With S = C^-1/2 (G - D) C^-1/2 symmetric (G is a conductance Laplacian plus boundary terms,
D diagonal), S = Q diag(lam) Q^T and

    T(t) = T_ss + C^-1/2 Q exp(-lam t) Q^T C^1/2 (T(0) - T_ss),  T_ss = (G - D)^-1 (G_b T_b + P_0)

so a transient costs one eigen-decomposition and no time-stepping. A non-positive eigenvalue
is thermal runaway (copper loss growing with temperature faster than the network removes it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .network import IDX, Network

__all__ = ["Losses", "source_terms", "steady_state", "Modal", "modal", "response"]

ALPHA_CU = 0.00393  # 1/K, copper (IEC 60028)


@dataclass(frozen=True)
class Losses:
    """Losses at the reference copper temperature (arrays of one shape)."""

    copper: np.ndarray  # W at T_ref
    iron: np.ndarray  # W
    magnet: np.ndarray  # W
    iron_teeth_fraction: float
    copper_reference_C: float
    temperature_dependent: bool = True  # copper loss grows with the winding temperature

    @property
    def total(self):
        return self.copper + self.iron + self.magnet


def source_terms(net: Network, losses: Losses):
    """P_0 (..., n) and the diagonal D (..., n) of the temperature-dependent copper loss."""
    shape = np.broadcast(losses.copper, losses.iron, losses.magnet).shape
    P = np.zeros(shape + (net.n,))
    D = np.zeros(shape + (net.n,))
    f = net.copper_active_fraction
    for node, share in (("winding", f), ("end_winding", 1 - f)):
        p_ref = np.broadcast_to(losses.copper, shape) * share
        if losses.temperature_dependent:
            P[..., IDX[node]] = p_ref * (1 - ALPHA_CU * losses.copper_reference_C)
            D[..., IDX[node]] = p_ref * ALPHA_CU
        else:
            P[..., IDX[node]] = p_ref
    P[..., IDX["teeth"]] = np.broadcast_to(losses.iron, shape) * losses.iron_teeth_fraction
    P[..., IDX["yoke"]] = np.broadcast_to(losses.iron, shape) * (1 - losses.iron_teeth_fraction)
    P[..., IDX["magnets"]] = np.broadcast_to(losses.magnet, shape)
    return P, D


def _system(net: Network, speed, losses: Losses):
    """A = G - D and the right-hand side G_b T_b + P_0, broadcast over the points."""
    G, Gb = net.matrices(speed)
    P, D = source_terms(net, losses)
    shape = np.broadcast_shapes(G.shape[:-2], P.shape[:-1])
    G = np.broadcast_to(G, shape + G.shape[-2:])
    Gb = np.broadcast_to(Gb, shape + Gb.shape[-2:])
    A = G - np.broadcast_to(D, shape + (net.n,))[..., :, None] * np.eye(net.n)
    rhs = np.einsum("...ij,j->...i", Gb, net.boundary_temperatures) + np.broadcast_to(P, shape + (net.n,))
    return A, rhs


def steady_state(net: Network, speed, losses: Losses) -> np.ndarray:
    """Node temperatures [degC], shape (..., n); NaN where the copper loss runs away."""
    A, rhs = _system(net, speed, losses)
    T = np.linalg.solve(A, rhs[..., None])[..., 0]
    lam_min = np.linalg.eigvalsh(_sym(net, A))[..., 0]
    return np.where((lam_min > 0)[..., None], T, np.nan)


def _sym(net, A):
    s = 1 / np.sqrt(net.capacitance)
    return s[:, None] * A * s[None, :]


@dataclass
class Modal:
    """Eigen-decomposition of the network at a batch of operating points."""

    lam: np.ndarray  # (..., n) 1/s, ascending
    Q: np.ndarray  # (..., n, n)
    T_ss: np.ndarray  # (..., n) degC
    stable: np.ndarray  # (...,) bool


def modal(net: Network, speed, losses: Losses) -> Modal:
    A, rhs = _system(net, speed, losses)
    lam, Q = np.linalg.eigh(_sym(net, A))
    T_ss = np.linalg.solve(A, rhs[..., None])[..., 0]
    return Modal(lam, Q, T_ss, lam[..., 0] > 0)


def response(net: Network, mo: Modal, T0, times) -> np.ndarray:
    """Node temperatures at ``times`` [s] from the initial state ``T0`` (..., n) or (n,):
    shape (..., n_t, n)."""
    c_half = np.sqrt(net.capacitance)
    x0 = (np.broadcast_to(T0, mo.T_ss.shape) - mo.T_ss) * c_half  # C^1/2 (T0 - T_ss)
    a = np.einsum("...ji,...j->...i", mo.Q, x0)  # Q^T x0
    # exact for runaway points too (a negative eigenvalue grows; T_ss is then the unstable
    # equilibrium); the exponent is capped against overflow
    decay = np.exp(np.minimum(-mo.lam[..., None, :] * np.asarray(times)[:, None], 700.0))  # (..., n_t, n)
    y = np.einsum("...ij,...tj->...ti", mo.Q, decay * a[..., None, :])
    return mo.T_ss[..., None, :] + y / c_half
