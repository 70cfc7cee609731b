"""3D meshes of the machine (trimesh), masses per part and the rotor inertia.

The cross-section (Fig 3.9 of the seed) is drawn with shapely from a :class:`Geometry` and
extruded over the stack length. Tooth-coil end turns are half annuli around the tooth end
(inner radius w_tb/2, radial depth d_3), whose mean length is the l_et used for the
resistance, so the copper mass and the resistance describe the same winding.

Masses: laminations x stacking factor, copper x packing factor (insulation and resin are
not counted), magnets and shaft solid. The shaft is modelled over the stack length only.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import shapely
import trimesh
from shapely import affinity
from shapely.geometry import Point, Polygon, box
from shapely.ops import unary_union

from .materials import Conductor, Magnet, Steel
from .sizing import Geometry

__all__ = ["CrossSection", "MachineMesh", "PartMass", "cross_section", "build_meshes", "SHAFT_DENSITY"]

SHAFT_DENSITY = 7850.0  # kg/m^3, carbon steel (e.g. C45), assumed
_RES = 64  # shapely segments per quarter circle: area error of a 256-gon ~ 1e-4 relative


def _disk(r: float) -> Polygon:
    return Point(0.0, 0.0).buffer(r, quad_segs=_RES)


def _annulus(r_in: float, r_out: float) -> Polygon:
    return _disk(r_out).difference(_disk(r_in)) if r_in > 0 else _disk(r_out)


def _sector(r_in: float, r_out: float, a0: float, a1: float) -> Polygon:
    n = max(8, int(np.ceil(abs(a1 - a0) / (np.pi / 2) * _RES)))
    a = np.linspace(a0, a1, n + 1)
    outer = np.c_[r_out * np.cos(a), r_out * np.sin(a)]
    inner = np.c_[r_in * np.cos(a[::-1]), r_in * np.sin(a[::-1])]
    return Polygon(np.vstack([outer, inner]))


def _rot(poly, angle: float):
    return affinity.rotate(poly, angle, origin=(0.0, 0.0), use_radians=True)


@dataclass(frozen=True)
class CrossSection:
    """Named 2D regions (shapely) of the cross-section, metres."""

    stator: Polygon
    coil_sides: list  # per slot k: (half next to tooth k, half next to tooth k + 1)
    magnets: list
    rotor_core: Polygon
    shaft: Polygon


def cross_section(geom: Geometry) -> CrossSection:
    """The machine's cross-section from its dimensions."""
    ns, nm = geom.slots, geom.poles
    ts = geom.theta_s
    r_tip, r_taper = geom.R_si + geom.d_1, geom.R_si + geom.d_1 + geom.d_2
    # Tooth 0 centred on the x axis: parallel body, shoe tip of arc width tau_s - w_s,
    # taper from the tip width to the body width over d_2.
    body = box(geom.R_si, -geom.w_tb / 2, geom.R_so, geom.w_tb / 2)
    tip_half = (ts - geom.w_s / geom.R_si) / 2
    tip = _sector(geom.R_si, r_tip, -tip_half, tip_half)
    y_tip = r_tip * np.sin(tip_half)
    taper = Polygon(
        [(r_tip * np.cos(tip_half), -y_tip), (r_taper, -geom.w_tb / 2), (r_taper, geom.w_tb / 2),
         (r_tip * np.cos(tip_half), y_tip)]
    )  # fmt: skip
    tooth = unary_union([body, tip, taper])
    teeth = unary_union([_rot(tooth, k * ts) for k in range(ns)])
    stator = unary_union([teeth, _annulus(geom.R_sb, geom.R_so)]).intersection(_annulus(geom.R_si, geom.R_so))
    # winding region of slot k (between teeth k and k + 1), split at the slot centre line
    r_w = geom.R_sb - geom.d_3
    coil_sides = []
    for k in range(ns):
        a0, a1 = k * ts, (k + 1) * ts
        region = _sector(r_w, geom.R_sb, a0, a1).difference(teeth)
        mid = (a0 + a1) / 2
        # the quadrant between angles mid - pi/2 and mid holds the half next to tooth k
        quadrant = _rot(box(0, 0, 2 * geom.R_so, 2 * geom.R_so), mid - np.pi / 2)
        coil_sides.append((region.intersection(quadrant), region.difference(quadrant)))
    r_mag_in = geom.R_ro - geom.l_m
    half = geom.alpha_m * geom.theta_p / 2
    magnets = [_sector(r_mag_in, geom.R_ro, j * geom.theta_p - half, j * geom.theta_p + half) for j in range(nm)]
    return CrossSection(
        stator=stator,
        coil_sides=coil_sides,
        magnets=magnets,
        rotor_core=_annulus(geom.R_ri, r_mag_in),
        shaft=_disk(geom.R_ri),
    )


def _extrude(poly: Polygon, z0: float, height: float) -> trimesh.Trimesh:
    parts = [poly] if poly.geom_type == "Polygon" else list(poly.geoms)
    # simplify(1 nm) drops the collinear points left by the boolean operations, on which
    # earcut otherwise makes overlapping triangles (a mesh that is not watertight)
    meshes = [trimesh.creation.extrude_polygon(shapely.orient_polygons(p.simplify(1e-9)), height) for p in parts]
    m = trimesh.util.concatenate(meshes)
    m.apply_translation([0.0, 0.0, z0])
    return m


def _end_turn(geom: Geometry, angle: float, far_end: bool) -> trimesh.Trimesh:
    """Half-annulus end turn around the tooth at ``angle``."""
    w_c = float(geom.slot_width(geom.R_sb - geom.d_3 / 2)) / 2
    r_in, r_out = geom.w_tb / 2, geom.w_tb / 2 + w_c
    half = _sector(r_in, r_out, 0.0, np.pi)  # local x tangential, local y axial (>= 0)
    m = trimesh.creation.extrude_polygon(shapely.orient_polygons(half), geom.d_3)  # local z radial
    t = np.array([-np.sin(angle), np.cos(angle), 0.0])
    r = np.array([np.cos(angle), np.sin(angle), 0.0])
    z = np.array([0.0, 0.0, 1.0])
    T = np.eye(4)
    if far_end:
        T[:3, :3] = np.c_[t, z, r]
        T[:3, 3] = r * (geom.R_sb - geom.d_3) + z * geom.L
    else:
        T[:3, :3] = np.c_[-t, -z, r]
        T[:3, 3] = r * (geom.R_sb - geom.d_3)
    m.apply_transform(T)
    return m


@dataclass(frozen=True)
class PartMass:
    name: str
    volume: float  # m^3 of the solid region
    density: float  # kg/m^3 effective (includes stacking or packing factor)
    mass: float  # kg
    inertia_axis: float  # kg m^2 about the machine axis


@dataclass
class MachineMesh:
    """Meshes and their mass properties."""

    meshes: dict  # name -> trimesh.Trimesh
    parts: list  # PartMass
    rotor_inertia: float  # kg m^2: rotor core + magnets + shaft

    @property
    def mass(self) -> float:
        return float(sum(p.mass for p in self.parts))

    def masses(self) -> dict:
        return {p.name: p.mass for p in self.parts}

    def to_dict(self) -> dict:
        return {"parts": [asdict(p) for p in self.parts], "mass": self.mass, "rotor_inertia": self.rotor_inertia}

    def scene(self) -> trimesh.Scene:
        colours = {
            "stator": [150, 150, 160, 255],
            "coils": [200, 110, 40, 255],
            "magnets": [60, 90, 200, 255],
            "rotor_core": [120, 120, 130, 255],
            "shaft": [90, 90, 90, 255],
        }
        scene = trimesh.Scene()
        for name, mesh in self.meshes.items():
            m = mesh.copy()
            m.visual.face_colors = colours.get(name, [180, 180, 180, 255])
            scene.add_geometry(m, geom_name=name, node_name=name)
        return scene

    def export_glb(self) -> bytes:
        """The machine as a binary glTF (GLB)."""
        return self.scene().export(file_type="glb")


def _axis_inertia(mesh: trimesh.Trimesh, density: float) -> tuple[float, float]:
    """Mass and moment of inertia about the z axis (parallel-axis theorem from the centroid)."""
    mesh = mesh.copy()
    mesh.density = density
    mp = mesh.mass_properties
    com = np.asarray(mp["center_mass"])
    return float(mp["mass"]), float(mp["inertia"][2, 2] + mp["mass"] * (com[0] ** 2 + com[1] ** 2))


def build_meshes(geom: Geometry, magnet: Magnet, steel: Steel, conductor: Conductor) -> MachineMesh:
    """Meshes of stator, coils, magnets, rotor core and shaft, with masses and inertia."""
    xs = cross_section(geom)
    L = geom.L
    meshes = {"stator": _extrude(xs.stator, 0.0, L)}
    coil_parts = []
    for k in range(geom.slots):
        # the coil around tooth k (at angle k theta_s) fills the half of slot k - 1 and the
        # half of slot k next to that tooth
        sides = (xs.coil_sides[(k - 1) % geom.slots][1], xs.coil_sides[k][0])
        coil_parts += [_extrude(side, 0.0, L) for side in sides]
        coil_parts += [_end_turn(geom, k * geom.theta_s, True), _end_turn(geom, k * geom.theta_s, False)]
    meshes["coils"] = trimesh.util.concatenate(coil_parts)
    meshes["magnets"] = trimesh.util.concatenate([_extrude(m, 0.0, L) for m in xs.magnets])
    meshes["rotor_core"] = _extrude(xs.rotor_core, 0.0, L)
    meshes["shaft"] = _extrude(xs.shaft, 0.0, L)
    dens = {
        "stator": steel.density * geom.stacking_factor,
        "coils": conductor.density * geom.packing_factor,
        "magnets": magnet.density,
        "rotor_core": steel.density * geom.stacking_factor,
        "shaft": SHAFT_DENSITY,
    }
    parts = []
    for name, mesh in meshes.items():
        mass, j = _axis_inertia(mesh, dens[name])
        parts.append(PartMass(name, float(mesh.volume), dens[name], mass, j))
    rotor = sum(p.inertia_axis for p in parts if p.name in ("magnets", "rotor_core", "shaft"))
    return MachineMesh(meshes, parts, float(rotor))
