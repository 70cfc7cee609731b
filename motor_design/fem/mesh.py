"""The cross-section's smallest symmetric sector as a triangle mesh (gmsh), with a sliding
interface in the middle of the air gap so that the rotor turns without remeshing.

Why gmsh: it installs as a wheel with its own OpenCASCADE kernel, so the regions are built
from exact arcs and lines by boolean fragmentation (a conforming partition, no slivers where
two polygonal approximations of one circle would meet), meshed headless, in well under a
second for a sector. The regions are the geometry stage's: the same :class:`Geometry` numbers
as :func:`motor_design.geometry.cross_section` (``machine.glb``), and each fragment is named
by testing its centroid against that cross-section's shapely polygons, so the two cannot
drift apart.

Sector: the machine repeats every 2 pi / t mechanically, t = gcd(slots, pole pairs)
(periodic); when slots / t is even, half of it is enough with A(theta + pi / t) = -A(theta)
(anti-periodic). The sides' nodes are paired by gmsh's periodic meshing.

Sliding interface: a circle at r_s = R_ro + g / 2 meshed with ``n_band`` equal segments. Its
nodes are doubled: the rotor's copies move with the rotor, and a rotor position of ``m``
segments ties rotor copy j to stator node j + m (wrapping round the sector with the
(anti)periodic sign). Rotor positions are therefore multiples of the segment angle.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import gcd

import numpy as np

from ..geometry import cross_section
from ..sizing import Geometry

__all__ = ["SectorMesh", "REGION_KINDS", "sector_angle", "sector_mesh"]

REGION_KINDS = ("shaft", "rotor_core", "magnet", "rotor_air", "stator_air", "stator", "coil")


def sector_angle(slots: int, pole_pairs: int) -> tuple[float, int]:
    """The smallest sector that repeats the machine: (angle [rad], sign), sign +1 periodic, -1
    anti-periodic."""
    t = gcd(slots, pole_pairs)
    if (slots // t) % 2 == 0:
        return np.pi / t, -1
    return 2 * np.pi / t, +1


@dataclass(frozen=True, eq=False)
class SectorMesh:
    """A meshed sector in the rotor's reference position.

    ``points`` (2, n) [m]; ``triangles`` (3, n_t) node indices, the rotor's triangles already on
    the rotor's copies of the interface nodes; ``region`` (n_t,) index into ``regions``, a tuple
    of (kind, index) with kind from :data:`REGION_KINDS` (index: magnet number, or
    (slot, side) for coil sides as slot * 2 + side, side 0 the half next to tooth slot); ``rotor``
    (n,) bool, the nodes that turn; ``band_stator`` / ``band_rotor`` (n_band + 1,) the interface
    nodes by angle, stator's and rotor's; ``side_master`` / ``side_slave`` the node pairs of
    the (anti)periodic sides (slave at theta = angle); ``outer`` the nodes at R_so (A = 0)."""

    points: np.ndarray
    triangles: np.ndarray
    region: np.ndarray
    regions: tuple
    rotor: np.ndarray
    band_stator: np.ndarray
    band_rotor: np.ndarray
    side_master: np.ndarray
    side_slave: np.ndarray
    outer: np.ndarray
    angle: float
    sign: int
    multiplier: int  # sectors in the machine (2 pi / angle)
    r_band: float
    geometry: Geometry

    @property
    def n_band(self) -> int:
        return self.band_stator.size - 1

    @property
    def band_step(self) -> float:
        """Rotor positions are multiples of this angle [rad, mechanical]."""
        return self.angle / self.n_band

    def kind_mask(self, kind: str) -> np.ndarray:
        ids = [i for i, (k, _) in enumerate(self.regions) if k == kind]
        return np.isin(self.region, ids)

    def region_mask(self, kind: str, index: int) -> np.ndarray:
        return self.region == self.regions.index((kind, index))


def _arc_sector(occ, r_in: float, r_out: float, a0: float, a1: float) -> int:
    """An annular sector (r_in may be 0: a circular sector) as an OCC surface."""
    c = occ.addPoint(0, 0, 0)
    p = [occ.addPoint(r * np.cos(a), r * np.sin(a), 0) for r, a in ((r_out, a0), (r_out, a1))]
    outer = occ.addCircleArc(p[0], c, p[1])
    if r_in > 0:
        q = [occ.addPoint(r_in * np.cos(a), r_in * np.sin(a), 0) for a in (a1, a0)]
        inner = occ.addCircleArc(q[0], c, q[1])
        loop = occ.addCurveLoop([outer, occ.addLine(p[1], q[0]), inner, occ.addLine(q[1], p[0])])
    else:
        loop = occ.addCurveLoop([outer, occ.addLine(p[1], c), occ.addLine(c, p[0])])
    return occ.addPlaneSurface([loop])


def _annulus(occ, r_in: float, r_out: float) -> int:
    outer = occ.addDisk(0, 0, 0, r_out, r_out)
    if r_in <= 0:
        return outer
    inner = occ.addDisk(0, 0, 0, r_in, r_in)
    out, _ = occ.cut([(2, outer)], [(2, inner)])
    return out[0][1]


def _tooth(occ, geom: Geometry, angle: float) -> list[int]:
    """Tooth at ``angle``: body, shoe tip and taper (as :func:`cross_section`)."""
    ts = geom.theta_s
    r_tip, r_taper = geom.R_si + geom.d_1, geom.R_si + geom.d_1 + geom.d_2
    tip_half = (ts - geom.w_s / geom.R_si) / 2
    body = occ.addRectangle(geom.R_si, -geom.w_tb / 2, 0, geom.R_so - geom.R_si, geom.w_tb)
    tip = _arc_sector(occ, geom.R_si, r_tip, -tip_half, tip_half)
    y_tip = r_tip * np.sin(tip_half)
    pts = [(r_tip * np.cos(tip_half), -y_tip), (r_taper, -geom.w_tb / 2), (r_taper, geom.w_tb / 2), (r_tip * np.cos(tip_half), y_tip)]
    tags = [occ.addPoint(x, y, 0) for x, y in pts]
    lines = [occ.addLine(tags[i], tags[(i + 1) % 4]) for i in range(4)]
    taper = occ.addPlaneSurface([occ.addCurveLoop(lines)])
    # the taper's closing chord between the tip's corners dips into the bore: the tooth is
    # kept within the stator's annulus, as cross_section does
    tooth, _ = occ.fuse([(2, body)], [(2, tip), (2, taper)])
    tooth, _ = occ.intersect(tooth, [(2, _annulus(occ, geom.R_si, geom.R_so))])
    occ.rotate(tooth, 0, 0, 0, 0, 0, 1, angle)
    return [t for _, t in tooth]


def sector_mesh(geom: Geometry, size: float | None = None, gap_layers: int = 4, n_band: int | None = None,
                slotless: bool = False, whole: bool = False) -> SectorMesh:  # fmt: skip
    """Mesh the smallest symmetric sector of the machine ``geom``.

    ``size``: the element size in the iron and the slots [m] (default: a slot pitch / 12);
    ``gap_layers``: elements across the magnetic gap's air (the element size there is
    g / gap_layers); ``n_band``: segments of the sliding interface (default: the sector's arc
    at r_s over the gap's element size)."""
    import gmsh

    p = geom.poles // 2
    if slotless and geom.alpha_m < 1:
        raise ValueError(f"slotless: alpha_m = {geom.alpha_m:g}; the reference problem's magnets fill the ring (1)")
    angle, sign = (2 * np.pi, 1) if whole else sector_angle(geom.slots, p)
    size = float(size) if size is not None else geom.tau_s / 12
    h_gap = geom.g / max(int(gap_layers), 1)
    r_band = geom.R_ro + geom.g / 2
    if n_band is None:
        n_band = int(np.ceil(angle * r_band / h_gap))
    full = angle >= 2 * np.pi - 1e-12
    section = cross_section(geom)
    started = gmsh.isInitialized()
    if not started:
        gmsh.initialize(["-noenv"], readConfigFiles=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("sector")
    try:
        occ = gmsh.model.occ
        shapes = []
        radii = (geom.R_ri, geom.R_ro - geom.l_m, geom.R_ro, geom.R_si, geom.R_so)
        for r in radii if slotless else radii + (geom.R_sb - geom.d_3, geom.R_sb):
            shapes.append(occ.addDisk(0, 0, 0, r, r))
        # the interface: a polygon with a vertex every band step (rotor positions map its
        # vertices onto each other exactly); each side one mesh edge
        a_band = np.linspace(0.0, angle, n_band + 1)[: n_band if full else n_band + 1]
        band_pts = [occ.addPoint(r_band * np.cos(a), r_band * np.sin(a), 0) for a in a_band]
        ring = list(band_pts) + ([band_pts[0]] if full else [occ.addPoint(0, 0, 0), band_pts[0]])
        band_lines = [occ.addLine(ring[i], ring[i + 1]) for i in range(len(ring) - 1)]
        shapes.append(occ.addPlaneSurface([occ.addCurveLoop(band_lines)]))
        half = geom.alpha_m * geom.theta_p / 2
        for j in range(geom.poles):
            shapes.append(_arc_sector(occ, geom.R_ro - geom.l_m, geom.R_ro, j * geom.theta_p - half, j * geom.theta_p + half))
        ts = geom.theta_s
        for k in range(0 if slotless else geom.slots):
            shapes += _tooth(occ, geom, k * ts)
            shapes.append(_arc_sector(occ, geom.R_sb - geom.d_3, geom.R_sb, k * ts, k * ts + ts / 2))
        if not full:
            shapes.append(_arc_sector(occ, 0.0, geom.R_so, 0.0, angle))
        occ.fragment([(2, s) for s in shapes], [])
        occ.synchronize()
        # keep the fragments inside the sector (a fragment outside it is an arc whose centroid
        # lies outside too); they are named once meshed
        remove = []
        for _, tag in gmsh.model.getEntities(2):
            x, y, _ = occ.getCenterOfMass(2, tag)
            if not full and np.arctan2(y, x) % (2 * np.pi) > angle + 1e-9:
                remove.append((2, tag))
        occ.remove(remove, recursive=True)
        occ.synchronize()
        # sizes: the gap's where the gap is, growing to ``size`` over a slot depth
        r_lo, r_hi = geom.R_ro - geom.l_m / 2, geom.R_si + geom.d_1 + geom.d_2

        def field_size(dim, tag, x, y, z, lc):
            r = np.hypot(x, y)
            d = max(r_lo - r, r - r_hi, 0.0)
            return min(size, h_gap * 1.5 + d * 0.5)

        gmsh.model.mesh.setSizeCallback(field_size)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay: well-shaped triangles
        band_curves = []
        sides = {0: [], 1: []}
        rays = {0: np.array([1.0, 0.0]), 1: np.array([np.cos(angle), np.sin(angle)])}
        for _, c in gmsh.model.getEntities(1):
            ends = [np.asarray(gmsh.model.getValue(0, pt, []))[:2] for _, pt in gmsh.model.getBoundary([(1, c)], oriented=False)]
            lo, hi = gmsh.model.getParametrizationBounds(1, c)
            mid = np.asarray(gmsh.model.getValue(1, c, [0.5 * (lo[0] + hi[0])]))[:2]  # a point on the curve
            if len(ends) == 2 and all(abs(np.hypot(*v) - r_band) < 1e-9 * geom.R_so for v in ends):
                band_curves.append(c)
                continue
            if not full:
                for side, d in rays.items():
                    if all(abs(v[0] * d[1] - v[1] * d[0]) < 1e-9 * geom.R_so and v @ d > -1e-12 for v in ends + [mid]):
                        sides[side].append(c)
        for c in band_curves:
            gmsh.model.mesh.setTransfiniteCurve(c, 2)
        if len(band_curves) != n_band:
            raise RuntimeError(f"sector_mesh: the interface has {len(band_curves)} segments, expected {n_band}")
        if not full:
            c, s = np.cos(angle), np.sin(angle)
            affine = [c, -s, 0, 0, s, c, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
            master = sorted(sides[0], key=lambda t: np.hypot(*occ.getCenterOfMass(1, t)[:2]))
            slave = sorted(sides[1], key=lambda t: np.hypot(*occ.getCenterOfMass(1, t)[:2]))
            if len(master) != len(slave):
                raise RuntimeError(f"sector_mesh: {len(master)} curves on one side, {len(slave)} on the other")
            gmsh.model.mesh.setPeriodic(1, slave, master, affine)
        gmsh.model.mesh.generate(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        index = {int(t): i for i, t in enumerate(tags)}
        pts = coords.reshape(-1, 3)[:, :2].T.copy()
        tris, kinds = [], []
        for _, tag in gmsh.model.getEntities(2):
            types, _, nodes = gmsh.model.mesh.getElements(2, tag)
            for ty, nd in zip(types, nodes):
                if ty != 2:
                    raise RuntimeError(f"sector_mesh: element type {ty} (only 3-node triangles expected)")
                t = np.vectorize(index.get)(nd.astype(np.int64)).reshape(-1, 3)
                tris.append(t)
                kinds.append(_classify_slotless(geom, pts, t, r_band) if slotless else _classify(section, pts, t, r_band))
        gmsh.model.remove()
    finally:
        if not started:
            gmsh.finalize()
    regions = tuple(sorted(set(kinds), key=lambda ki: (REGION_KINDS.index(ki[0]), ki[1])))
    tri = np.vstack(tris).T.copy()
    region = np.concatenate([np.full(t.shape[0], regions.index(k)) for t, k in zip(tris, kinds)])
    return _finish(pts, tri, region, regions, geom, angle, sign, r_band, n_band, full)


def _classify(section, pts, tri, r_band: float):
    """The region of one meshed fragment: the region that most of its triangles' centroids
    fall in, among the cross-section's polygons (256-gons for the arcs, within 1 um of them
    at these radii, while a centroid is a third of an element inside)."""
    import shapely

    x, y = pts[0, tri].mean(axis=1), pts[1, tri].mean(axis=1)
    named = [(("shaft", 0), section.shaft), (("rotor_core", 0), section.rotor_core)]
    named += [(("magnet", j), m) for j, m in enumerate(section.magnets)]
    named += [(("stator", 0), section.stator)]
    for k, (a, b) in enumerate(section.coil_sides):
        named += [(("coil", 2 * k), a), (("coil", 2 * k + 1), b)]
    votes = [int(np.count_nonzero(shapely.contains_xy(poly, x, y))) for _, poly in named]
    best = int(np.argmax(votes))
    if votes[best] * 2 > x.size:
        return named[best][0]
    return ("rotor_air", 0) if np.median(np.hypot(x, y)) < r_band else ("stator_air", 0)


def _classify_slotless(geom: Geometry, pts, tri, r_band: float):
    """The region of a fragment of the slotless reference, by its median radius and angle."""
    x, y = pts[0, tri].mean(axis=1), pts[1, tri].mean(axis=1)
    r = float(np.median(np.hypot(x, y)))
    if r < geom.R_ri:
        return ("shaft", 0)
    if r < geom.R_ro - geom.l_m:
        return ("rotor_core", 0)
    if r < geom.R_ro:
        a = float(np.median(np.arctan2(y, x)))
        return ("magnet", int(np.round(a / geom.theta_p)) % geom.poles)
    if r < r_band:
        return ("rotor_air", 0)
    return ("stator_air", 0) if r < geom.R_si else ("stator", 0)


def _finish(pts, tri, region, regions, geom, angle, sign, r_band, n_band, full) -> SectorMesh:
    r = np.hypot(*pts)
    theta = np.arctan2(pts[1], pts[0]) % (2 * np.pi)
    scale = geom.R_so
    on_band = np.flatnonzero(np.abs(r - r_band) < 1e-9 * scale)
    order = np.argsort(theta[on_band])
    band = on_band[order]
    if not full:
        # the node at theta = angle sorts by its angle (for angle = pi: pi); the node at 0 first
        th = theta[band]
        th[th > angle + 1e-9] -= 2 * np.pi
        band = band[np.argsort(th)]
    else:
        band = np.r_[band, band[0]]
    if band.size != n_band + 1:
        raise RuntimeError(f"sector_mesh: {band.size} interface nodes, expected {n_band + 1}")
    # rotor triangles: their regions are below the interface
    rotor_kinds = {"shaft", "rotor_core", "magnet", "rotor_air"}
    rotor_tri = np.array([regions[i][0] in rotor_kinds for i in region])
    # double the interface nodes for the rotor
    n = pts.shape[1]
    unique_band = np.unique(band)
    copy = {int(b): n + i for i, b in enumerate(unique_band)}
    pts = np.hstack([pts, pts[:, unique_band]])
    t_rot = tri[:, rotor_tri]
    for b, c in copy.items():
        t_rot[t_rot == b] = c
    tri = tri.copy()
    tri[:, rotor_tri] = t_rot
    band_rotor = np.array([copy[int(b)] for b in band])
    rotor = np.zeros(pts.shape[1], bool)
    rotor[np.unique(tri[:, rotor_tri])] = True
    rotor[band_rotor] = True
    # drop nodes used by no triangle (gmsh keeps the removed fragments' geometry nodes)
    used = np.zeros(pts.shape[1], bool)
    used[tri.ravel()] = True
    new = -np.ones(pts.shape[1], int)
    new[used] = np.arange(int(used.sum()))
    pts, rotor, tri = pts[:, used], rotor[used], new[tri]
    band, band_rotor = new[band], new[band_rotor]
    r = np.hypot(*pts)
    theta = np.arctan2(pts[1], pts[0])
    outer = np.flatnonzero(np.abs(r - geom.R_so) < 1e-9 * scale)
    if full:
        master = slave = np.zeros(0, int)
    else:
        on0 = np.flatnonzero((np.abs(pts[1]) < 1e-12 * scale) & (pts[0] > -1e-12 * scale))
        d = np.array([np.cos(angle), np.sin(angle)])
        cross = pts[0] * d[1] - pts[1] * d[0]
        on1 = np.flatnonzero((np.abs(cross) < 1e-9 * scale) & (pts.T @ d > 1e-12 * scale))
        master, slave = _pair_sides(pts, rotor, on0, on1, angle)
    return SectorMesh(pts, tri, region, regions, rotor, band, band_rotor, master, slave, outer, angle, sign,
                      int(round(2 * np.pi / angle)), r_band, geom)  # fmt: skip


def _pair_sides(pts, rotor, on0, on1, angle):
    """Node pairs of the two sides (same radius, same side of the interface)."""
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    master, slave = [], []
    for group in (False, True):
        a = on0[rotor[on0] == group]
        b = on1[rotor[on1] == group]
        a = a[np.hypot(*pts[:, a]) > 1e-12]  # the centre is its own image (a fixed point)
        b = b[np.hypot(*pts[:, b]) > 1e-12]
        if a.size != b.size:
            raise RuntimeError(f"sector_mesh: the sides have {a.size} and {b.size} nodes")
        image = rot @ pts[:, a]
        dist = np.hypot(image[0][:, None] - pts[0, b][None, :], image[1][:, None] - pts[1, b][None, :])
        j = np.argmin(dist, axis=1)
        if np.max(dist[np.arange(a.size), j]) > 1e-9 * np.max(np.hypot(*pts)) or np.unique(j).size != j.size:
            raise RuntimeError("sector_mesh: the sides' nodes do not match")
        master.append(a)
        slave.append(b[j])
    return np.concatenate(master), np.concatenate(slave)
