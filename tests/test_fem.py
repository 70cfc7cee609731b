"""The 2D finite-element check (issue 17) against problems with a known answer.

Reference 1 (closed form, worked here independently of the FE code): a slotless rotor in a
smooth stator, every material linear, magnetised radially with B_rem = B_0 cos(p theta) r.
In each annular layer A = f(r) sin(p theta) with f = a r^p + b r^-p (+ c r in the magnet,
c = p B_0 / (p^2 - 1), the particular solution of f'' + f'/r - p^2 f / r^2 = -p B_0 / r);
f and nu f' are continuous at each interface (a radial B_rem has no tangential part, so no
surface current), f is bounded at the centre and zero at the stator's outer radius. Then
B_r = (p / r) f(r) cos(p theta).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from motor_design.fem import post
from motor_design.fem.magnetostatics import MU_0, Problem, solve
from motor_design.fem.mesh import sector_mesh
from motor_design.pipeline import run_design
from motor_design.spec import load_spec

from .conftest import EXAMPLES


@pytest.fixture(scope="module")
def seed_design():
    spec, _ = load_spec(EXAMPLES / "seed_48V.yaml")
    return run_design(spec, stop_after="geometry")


def layered_field(radii, nu, p, b0, magnet_layer):
    """f(r) coefficients (a_i, b_i) of A = f(r) sin(p theta) for annular layers between
    ``radii`` (0 = r_0 < r_1 < ... < r_n, A = 0 at r_n), reluctivities ``nu``, the magnet in
    layer ``magnet_layer``. Returns a function r -> (f, f')."""
    n = len(nu)
    c = np.zeros(n)
    c[magnet_layer] = p * b0 / (p * p - 1)
    # unknowns: a_0 (b_0 = 0), then a_i, b_i for i >= 1
    idx = {(0, "a"): 0}
    for i in range(1, n):
        idx[(i, "a")], idx[(i, "b")] = 2 * i - 1, 2 * i
    m = 2 * n - 1
    M, rhs = np.zeros((m, m)), np.zeros(m)

    def basis(i, r):
        """(f, f') of the unknowns of layer i at r, and the particular part."""
        row, drow = np.zeros(m), np.zeros(m)
        row[idx[(i, "a")]] = r**p
        drow[idx[(i, "a")]] = p * r ** (p - 1)
        if i > 0:
            row[idx[(i, "b")]] = r**-p
            drow[idx[(i, "b")]] = -p * r ** (-p - 1)
        return row, drow, c[i] * r, c[i]

    k = 0
    for i in range(n - 1):
        r = radii[i + 1]
        f0, d0, pf0, pd0 = basis(i, r)
        f1, d1, pf1, pd1 = basis(i + 1, r)
        M[k], rhs[k] = f0 - f1, pf1 - pf0
        M[k + 1], rhs[k + 1] = nu[i] * d0 - nu[i + 1] * d1, nu[i + 1] * pd1 - nu[i] * pd0
        k += 2
    f, _, pf, _ = basis(n - 1, radii[n])
    M[k], rhs[k] = f, -pf
    x = np.linalg.solve(M, rhs)

    def field(r):
        i = int(np.searchsorted(radii, r) - 1)
        row, drow, pf, pd = basis(min(max(i, 0), n - 1), r)
        return row @ x + pf, drow @ x + pd

    return field


@pytest.mark.parametrize("mu_iron", [1000.0, 50.0])
def test_slotless_rotor_matches_the_closed_form(seed_design, mu_iron):
    """B_r's fundamental on circles in the gap within 1 % of the closed form (linear iron of
    relative permeability ``mu_iron``: 1000 a well-designed machine's unsaturated steel, 50 a
    deeply saturated one, where the iron's reluctance counts). 1 % is the issue's bound; this
    mesh (3 elements across the gap) gives 0.01 % and 0.03 %, and a magnet term with air's
    reluctivity instead of the recoil permeability's fails it by 5 %."""
    g = dataclasses.replace(seed_design.geometry, alpha_m=1.0)
    p = g.poles // 2
    b0 = 1.2
    mesh = sector_mesh(g, gap_layers=3, slotless=True)

    def rem(x, y, _j):
        r = np.hypot(x, y)
        br = b0 * np.cos(p * np.arctan2(y, x))
        return np.array([br * x / r, br * y / r])

    sol = solve(mesh, Problem(curve=None, mu_iron=mu_iron, mu_rec=1.05, b_rem_field=rem))
    radii = [0.0, g.R_ri, g.R_ro - g.l_m, g.R_ro, g.R_si, g.R_so]
    nu = np.array([1 / mu_iron, 1 / mu_iron, 1 / 1.05, 1.0, 1 / mu_iron]) / MU_0
    field = layered_field(radii, nu, p, b0, magnet_layer=2)
    import matplotlib.tri as mtri

    for rc in (g.R_ro + 0.25 * g.g, g.R_ro + 0.75 * g.g):
        rotor_side = rc < mesh.r_band
        keep = mesh.rotor[mesh.triangles].all(axis=0) == rotor_side
        used, inv = np.unique(mesh.triangles[:, keep], return_inverse=True)
        tri = mtri.Triangulation(sol.points[0, used], sol.points[1, used], inv.reshape(3, -1).T)
        th = (np.arange(2000) + 0.5) / 2000 * mesh.angle
        e = np.flatnonzero(keep)[tri.get_trifinder()(rc * np.cos(th), rc * np.sin(th))]
        br = sol.B[0, e] * np.cos(th) + sol.B[1, e] * np.sin(th)
        fem = 2 * np.mean(br * np.cos(p * th))  # the fundamental's amplitude over whole periods
        ref = p / rc * field(rc)[0]
        assert fem == pytest.approx(ref, rel=0.01), (rc, fem, ref)
