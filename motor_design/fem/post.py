"""What the field gives a motor engineer: coil currents into the slots, flux linkage per
phase, torque by Arkkio's method and by the Maxwell stress on circles in the gap.

Coils: the double-layer winding of :mod:`motor_design.winding`: coil k goes out in slot k
and back in slot k + y. Slot k of the layout is the geometry's slot between teeth k and
k + 1; its half next to tooth k + 1 (side 1) holds coil k's go side and the half next to tooth
k (side 0) coil k - y's return side (for tooth coils, y = 1, both halves belong to the coils
round their own teeth). Each side has N turns; with a parallel paths a phase current i gives
a coil current i / a, and a phase links (1 / a) of the sum of its coils' flux linkages.

Arkkio: T = L / (mu_0 (r_2 - r_1)) int_S r B_r B_theta dS over the air gap's annulus between
the magnets' surface r_1 = R_ro and the bore r_2 = R_si: the Maxwell stress averaged over
every circle in the gap, far less sensitive to the mesh than one circle.
"""

from __future__ import annotations

import numpy as np

from .magnetostatics import MU_0, Solution
from .mesh import SectorMesh

__all__ = ["coil_sides", "current_density", "flux_linkage", "torque_arkkio", "torque_maxwell", "park"]


def coil_sides(mesh: SectorMesh, layout, turns_per_coil: float):
    """(region index, phase, signed turns) for every coil side in the sector."""
    out = []
    ns, y = layout.slots, layout.coil_pitch
    for i, (kind, idx) in enumerate(mesh.regions):
        if kind != "coil":
            continue
        k, side = divmod(idx, 2)
        coil = k if side == 1 else (k - y) % ns
        s = layout.coil_sign[coil] * (1.0 if side == 1 else -1.0)
        out.append((i, int(layout.coil_phase[coil]), s * turns_per_coil))
    return out


def current_density(mesh: SectorMesh, layout, turns_per_coil: float, parallel_paths: int, i_abc, area) -> np.ndarray:
    """Axial current density [A/m^2] per element for phase currents ``i_abc`` [A]."""
    J = np.zeros(mesh.triangles.shape[1])
    for reg, ph, turns in coil_sides(mesh, layout, turns_per_coil):
        e = mesh.region == reg
        J[e] = turns * i_abc[ph] / parallel_paths / area[e].sum()
    return J


def flux_linkage(mesh: SectorMesh, sol: Solution, layout, turns_per_coil: float, parallel_paths: int) -> np.ndarray:
    """Flux linkage of each phase [Wb] (the whole machine: the sector's times the number of
    sectors; (anti)periodic sectors repeat both the field and the conductors' signs)."""
    L = mesh.geometry.L
    psi = np.zeros(layout.phases)
    a_mean = sol.A[mesh.triangles].mean(axis=0)  # exact element mean of a linear A
    for reg, ph, turns in coil_sides(mesh, layout, turns_per_coil):
        e = mesh.region == reg
        psi[ph] += turns * L * (a_mean[e] * sol.area[e]).sum() / sol.area[e].sum()
    return psi * mesh.multiplier / parallel_paths


def _gap_elements(mesh: SectorMesh, sol: Solution):
    g = mesh.geometry
    p = sol.points
    r = np.hypot(p[0, mesh.triangles], p[1, mesh.triangles])
    return np.flatnonzero((r.min(axis=0) >= g.R_ro * (1 - 1e-9)) & (r.max(axis=0) <= g.R_si * (1 + 1e-9)))


def torque_arkkio(mesh: SectorMesh, sol: Solution) -> float:
    """Electromagnetic torque on the rotor [N m], counter-clockwise positive."""
    g = mesh.geometry
    e = _gap_elements(mesh, sol)
    cx = sol.points[0, mesh.triangles[:, e]].mean(axis=0)
    cy = sol.points[1, mesh.triangles[:, e]].mean(axis=0)
    r = np.hypot(cx, cy)
    br = (sol.B[0, e] * cx + sol.B[1, e] * cy) / r
    bt = (-sol.B[0, e] * cy + sol.B[1, e] * cx) / r
    return float(mesh.multiplier * g.L / (MU_0 * (g.R_si - g.R_ro)) * np.sum(r * br * bt * sol.area[e]))


def torque_maxwell(mesh: SectorMesh, sol: Solution, radii=None, n: int = 4000) -> float:
    """The Maxwell stress torque on circles in the gap (default: 4 radii across it), averaged."""
    import matplotlib.tri as mtri

    g = mesh.geometry
    if radii is None:
        radii = g.R_ro + (np.arange(4) + 0.5) / 4 * (g.R_si - g.R_ro)
    rotor_tri = mesh.rotor[mesh.triangles].all(axis=0)
    th = (np.arange(n) + 0.5) / n * mesh.angle
    out = []
    for rc in np.atleast_1d(radii):
        # one side of the sliding interface at a time (its doubled nodes are one triangulation's
        # duplicate points otherwise)
        t = mesh.triangles[:, rotor_tri == (rc < mesh.r_band)]
        used, inv = np.unique(t, return_inverse=True)
        e_side = np.flatnonzero(rotor_tri == (rc < mesh.r_band))
        tri = mtri.Triangulation(sol.points[0, used], sol.points[1, used], inv.reshape(3, -1).T)
        a = th + (sol.position * mesh.band_step if rc < mesh.r_band else 0.0)  # the rotor's side turned with it
        x, y = rc * np.cos(a), rc * np.sin(a)
        e = tri.get_trifinder()(x, y)
        if np.any(e < 0):
            raise RuntimeError(f"torque_maxwell: points of the circle r = {rc} outside the mesh")
        e = e_side[e]
        br = (sol.B[0, e] * x + sol.B[1, e] * y) / rc
        bt = (-sol.B[0, e] * y + sol.B[1, e] * x) / rc
        out.append(mesh.multiplier * g.L * rc**2 / MU_0 * np.mean(br * bt) * mesh.angle)
    return float(np.mean(out))


def park(theta_e: float, phases: int = 3):
    """The amplitude-invariant Park transform at the electrical angle ``theta_e`` of the d axis
    from phase A's axis: (P, P_inv) with x_dq = P x_abc (2 x 3) and x_abc = P_inv x_dq (3 x 2)
    for a balanced set."""
    k = 2 * np.pi / 3 * np.arange(phases)
    P = 2 / 3 * np.array([np.cos(theta_e - k), -np.sin(theta_e - k)])
    P_inv = np.array([np.cos(theta_e - k), -np.sin(theta_e - k)]).T
    return P, P_inv
