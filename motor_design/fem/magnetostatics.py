"""Nonlinear 2D magnetostatics in the axial vector potential A_z, first-order triangles.

Weak form, per unit length: find A with  int nu(|B|^2) grad A . grad v  =  int J v
+ int nu_m B_rem . curl v  for every v, with B = curl(A z) = (dA/dy, -dA/dx). The magnets are
their recoil line B = B_rem + mu_0 mu_rec H (B_rem at the magnet temperature); the iron is a
single-valued B-H curve (:data:`M400_50A_BH`, with the stacking factor); air, copper and
the slot openings are mu_0. B is constant on each element, so the assembly is closed-form
and vectorised over elements (numpy, scipy.sparse): the element stiffness is
area * nu * (b b^T + c c^T) with the shape functions' gradients (b, c).

Newton: the Jacobian adds 2 nu'(B^2) (grad A . grad phi_i)(grad A . grad phi_j), nu' the
derivative of the tabulated nu(B^2) (piecewise linear, so the Jacobian is that of the
discrete problem and the iteration converges quadratically once close); a step is halved
while it does not reduce the residual.

Constraints: A = 0 on the stator's outer circle; the sector's sides (anti)periodic; the
rotor's copies of the sliding interface tied to the stator's nodes for the rotor position.
Each node is a signed copy of one unknown (or zero), A = T a, and the system solved is
T^T K T a = T^T f.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import PchipInterpolator
from scipy.sparse.linalg import splu

from ..magnetic_circuit import MU_0
from .mesh import SectorMesh

__all__ = ["element_areas", "steel_curve", "BHCurve", "M400_50A_BH", "MU_0", "Problem", "Solution", "solve", "rotor_points"]


@dataclass(frozen=True)
class BHCurve:
    """A single-valued B-H curve from (H, J) points through the origin, J saturating beyond the
    last point (B = J_last + mu_0 H), scaled by a stacking factor k: B = k B_steel(H) + (1 - k)
    mu_0 H. ``nu(B2)`` gives the reluctivity and its derivative in B^2, piecewise linear on a
    table (quadratic in B, 0 ... 4 T)."""

    H: tuple
    J: tuple
    stacking: float = 1.0
    source: str = ""

    def b_of_h(self, h):
        h = np.asarray(h, float)
        H = np.r_[0.0, self.H]
        J = np.r_[0.0, self.J]
        j = np.where(h <= H[-1], PchipInterpolator(H, J)(np.minimum(h, H[-1])), J[-1])
        return self.stacking * (j + MU_0 * h) + (1 - self.stacking) * MU_0 * h

    def table(self, n: int = 4000, b_max: float = 4.0):
        """(B^2, nu) at n points: the curve inverted on a dense H axis."""
        h = np.r_[0.0, np.geomspace(1e-2, 1e7, 20000)]
        b = self.b_of_h(h)
        bb = np.linspace(0.0, 1.0, n) ** 2 * b_max
        hh = np.interp(bb, b, h)
        nu = np.empty_like(bb)
        nu[1:] = hh[1:] / bb[1:]
        nu[0] = nu[1]
        return bb**2, nu


def steel_curve(steel, stacking: float = 1.0) -> BHCurve:
    """The B-H curve of a :class:`motor_design.materials.Steel` (its ``bh_H``, ``bh_J``)."""
    if not steel.bh_H:
        raise ValueError(f"steel {steel.name!r}: no magnetisation curve (bh_H, bh_J) for the finite-element check")
    return BHCurve(tuple(steel.bh_H), tuple(steel.bh_J), float(stacking), steel.bh_source)


def _m400():
    from ..materials import STEELS

    return steel_curve(STEELS["M400-50A"])


M400_50A_BH = _m400()


@functools.lru_cache(maxsize=8)
def _reluctivity(curve: BHCurve):
    return _Reluctivity(curve)


def element_areas(mesh: SectorMesh) -> np.ndarray:
    """The triangles' areas [m^2] (the same in every rotor position)."""
    return _gradients(mesh.points, mesh.triangles)[2]


class _Reluctivity:
    def __init__(self, curve: BHCurve):
        self.b2, self.nu = curve.table()
        self.slope = np.diff(self.nu) / np.diff(self.b2)

    def __call__(self, b2):
        i = np.clip(np.searchsorted(self.b2, b2) - 1, 0, self.slope.size - 1)
        nu = self.nu[i] + self.slope[i] * (b2 - self.b2[i])
        return nu, self.slope[i]


@dataclass(frozen=True, eq=False)
class Problem:
    """What the field sees: ``iron`` the regions' kinds that are steel; ``curve`` their B-H
    curve (None: linear with ``mu_iron``); ``b_rem`` [T] and ``mu_rec`` of the magnets;
    ``magnet_sign`` (per magnet index, +1 outward); ``magnetisation`` 'radial' or 'parallel';
    ``b_rem_field`` optional callable (x, y, magnet index) -> (Bx, By) replacing the magnets'
    remanence (for reference problems)."""

    curve: BHCurve | None = M400_50A_BH
    mu_iron: float = 1e4
    iron: tuple = ("stator", "rotor_core", "shaft")  # the shaft as the lamination steel: it carries next to no flux
    b_rem: float = 1.2
    mu_rec: float = 1.05
    magnetisation: str = "radial"
    b_rem_field: object = None


@dataclass(frozen=True, eq=False)
class Solution:
    A: np.ndarray  # (n_nodes,) Wb/m
    B: np.ndarray  # (2, n_t) T, per element
    points: np.ndarray  # (2, n_nodes) in this rotor position
    area: np.ndarray  # (n_t,)
    position: int  # rotor position in band steps
    iterations: int
    residual: float


def rotor_points(mesh: SectorMesh, position: int) -> np.ndarray:
    """The nodes with the rotor turned by ``position`` band steps (counter-clockwise)."""
    a = position * mesh.band_step
    c, s = np.cos(a), np.sin(a)
    p = mesh.points.copy()
    r = mesh.rotor
    p[0, r] = c * mesh.points[0, r] - s * mesh.points[1, r]
    p[1, r] = s * mesh.points[0, r] + c * mesh.points[1, r]
    return p


def _constraints(mesh: SectorMesh, position: int) -> sp.csr_matrix:
    """T (n_nodes x n_unknowns): each node a signed copy of an unknown, or zero (outer circle)."""
    n = mesh.points.shape[1]
    owner = np.arange(n)
    sign = np.ones(n)
    owner[mesh.side_slave] = mesh.side_master
    sign[mesh.side_slave] = mesh.sign
    nb = mesh.n_band
    j = np.arange(nb + 1)
    q = j + int(position)
    wraps = np.floor_divide(q, nb)
    q = np.mod(q, nb)
    target = mesh.band_stator[q]
    s = float(mesh.sign) ** wraps
    # a stator interface node that is itself a side slave resolves to its master
    t_owner, t_sign = owner[target], sign[target]
    owner[mesh.band_rotor] = t_owner
    sign[mesh.band_rotor] = s * t_sign
    # rotor side slaves were pointed at rotor side masters; resolve one more level
    for _ in range(2):
        owner, sign = owner[owner], sign * sign[owner]
    fixed = np.zeros(n, bool)
    fixed[mesh.outer] = True
    if mesh.sign < 0:  # an anti-periodic sector's centre is its own image: A(0) = -A(0) = 0
        fixed[np.hypot(*mesh.points) < 1e-12 * mesh.geometry.R_so] = True
    fixed |= fixed[owner]
    free = np.unique(owner[~fixed])
    col = -np.ones(n, int)
    col[free] = np.arange(free.size)
    rows = np.flatnonzero(~fixed)
    return sp.csr_matrix((sign[rows], (rows, col[owner[rows]])), shape=(n, free.size))


def _gradients(p, tri):
    x, y = p[0, tri], p[1, tri]  # (3, n_t)
    b = np.array([y[1] - y[2], y[2] - y[0], y[0] - y[1]])
    c = np.array([x[2] - x[1], x[0] - x[2], x[1] - x[0]])
    area2 = x[0] * b[0] + x[1] * b[1] + x[2] * b[2]  # twice the signed area
    return b / area2, c / area2, 0.5 * np.abs(area2)


def _remanence(mesh: SectorMesh, problem: Problem, p, position: int) -> np.ndarray:
    """B_rem per element (2, n_t) with the rotor at ``position`` band steps (nodes ``p``)."""
    out = np.zeros((2, mesh.triangles.shape[1]))
    cx, cy = p[0, mesh.triangles].mean(axis=0), p[1, mesh.triangles].mean(axis=0)
    for i, (kind, j) in enumerate(mesh.regions):
        if kind != "magnet":
            continue
        e = mesh.region == i
        if problem.b_rem_field is not None:
            out[:, e] = problem.b_rem_field(cx[e], cy[e], j)
            continue
        s = 1.0 if j % 2 == 0 else -1.0
        if problem.magnetisation == "radial":
            r = np.hypot(cx[e], cy[e])
            out[:, e] = s * problem.b_rem * np.array([cx[e] / r, cy[e] / r])
        else:  # parallel to the magnet's centre line (turning with the rotor)
            a = j * mesh.geometry.theta_p + position * mesh.band_step
            out[:, e] = s * problem.b_rem * np.array([np.cos(a), np.sin(a)])[:, None]
    return out


def solve(mesh: SectorMesh, problem: Problem, current_density=None, position: int = 0, tol: float = 1e-9,
          max_iter: int = 40, a0=None) -> Solution:  # fmt: skip
    """The field for the rotor at ``position`` band steps and the per-element axial current
    density ``current_density`` [A/m^2] (None: no-load)."""
    p = rotor_points(mesh, position)
    tri = mesh.triangles
    n_t = tri.shape[1]
    b, c, area = _gradients(p, tri)
    iron = mesh.kind_mask(problem.iron[0])
    for k in problem.iron[1:]:
        iron |= mesh.kind_mask(k)
    magnet = mesh.kind_mask("magnet")
    nu_lin = np.full(n_t, 1 / MU_0)
    nu_lin[magnet] = 1 / (MU_0 * problem.mu_rec)
    if problem.curve is None:
        nu_lin[iron] = 1 / (MU_0 * problem.mu_iron)
    rel = _reluctivity(problem.curve) if problem.curve is not None else None
    br = _remanence(mesh, problem, p, position)
    # load: J v and nu_m B_rem . curl v, curl phi_i = (c_i, -b_i)
    f_e = np.zeros((3, n_t))
    if current_density is not None:
        f_e += np.asarray(current_density)[None, :] * area / 3
    f_e += (nu_lin * area) * (br[0] * c - br[1] * b)
    n = p.shape[1]
    F = np.bincount(tri.ravel(), f_e.ravel(), minlength=n)
    T = _constraints(mesh, position)
    Tt = T.T.tocsr()
    rows = np.repeat(tri[:, None, :], 3, axis=1).ravel()
    cols = np.repeat(tri[None, :, :], 3, axis=0).ravel()
    A = np.zeros(n) if a0 is None else np.asarray(a0, float).copy()
    # a warm start: each unknown is the mean of its nodes' values (each node one signed copy)
    a = np.zeros(T.shape[1]) if a0 is None else (Tt @ A) / np.maximum(np.asarray(abs(Tt).sum(axis=1)).ravel(), 1.0)
    A = T @ a

    def pieces(A):
        gx = (A[tri] * b).sum(axis=0)
        gy = (A[tri] * c).sum(axis=0)
        nu = nu_lin.copy()
        dnu = np.zeros(n_t)
        if rel is not None:
            nu_i, dnu_i = rel(gx[iron] ** 2 + gy[iron] ** 2)
            nu[iron], dnu[iron] = nu_i, dnu_i
        return gx, gy, nu, dnu

    def residual(A, gx, gy, nu):
        r_e = (nu * area) * (b * gx + c * gy) - f_e
        return Tt @ np.bincount(tri.ravel(), r_e.ravel(), minlength=n)

    gx, gy, nu, dnu = pieces(A)
    res = residual(A, gx, gy, nu)
    scale = max(np.linalg.norm(Tt @ F), 1e-30)
    it = 0
    for it in range(1, max_iter + 1):
        k = (b[:, None, :] * b[None, :, :] + c[:, None, :] * c[None, :, :]) * (nu * area)
        if rel is not None:
            gb = b * gx + c * gy  # grad A . grad phi_i
            k += (2 * dnu * area) * gb[:, None, :] * gb[None, :, :]
        K = sp.csr_matrix((k.ravel(), (rows, cols)), shape=(n, n))
        J = (Tt @ K @ T).tocsc()
        da = splu(J, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}).solve(-res)
        step = 1.0
        norm0 = np.linalg.norm(res)
        while True:
            A_new = T @ (a + step * da)
            gx_n, gy_n, nu_n, dnu_n = pieces(A_new)
            res_new = residual(A_new, gx_n, gy_n, nu_n)
            if np.linalg.norm(res_new) <= norm0 or step < 1 / 64:
                break
            step /= 2
        a = a + step * da
        A, gx, gy, nu, dnu, res = A_new, gx_n, gy_n, nu_n, dnu_n, res_new
        if rel is None or np.linalg.norm(res) < tol * scale:
            break
    if rel is not None and np.linalg.norm(res) > 1e-6 * scale:
        raise RuntimeError(f"magnetostatics: Newton did not converge at rotor position {position} "
                           f"(relative residual {np.linalg.norm(res) / scale:.1e} after {it} iterations)")  # fmt: skip
    return Solution(A, np.array([gy, -gx]), p, area, int(position), it, float(np.linalg.norm(res) / scale))
