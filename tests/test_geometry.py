"""trimesh meshes: closed forms for areas, masses and inertia; the GLB file."""

import io

import numpy as np
import pytest
import trimesh

from motor_design.geometry import SHAFT_DENSITY, cross_section
from motor_design.parameters import end_turn_length


@pytest.fixture(scope="module")
def mesh(seed_result):
    return seed_result.mesh


def test_meshes_are_closed(mesh):
    for name, m in mesh.meshes.items():
        if name != "coils":  # coils are several closed bodies touching at the end turns
            assert m.is_watertight, name
        assert m.volume > 0


def test_rotor_inertia_closed_form(seed_result, mesh):
    """Rotor core and shaft are annulus and disk: J = m (r_i^2 + r_o^2) / 2. The polygons
    have 256 sides: the area error is (2 pi/256)^2 / 6 = 1e-4, hence 1e-3."""
    g = seed_result.geometry
    parts = {p.name: p for p in mesh.parts}
    ri, ro = g.R_ri, g.R_ro - g.l_m
    core = parts["rotor_core"]
    assert core.mass == pytest.approx(7650 * 0.95 * np.pi * (ro**2 - ri**2) * g.L, rel=1e-3)
    assert core.inertia_axis == pytest.approx(core.mass * (ri**2 + ro**2) / 2, rel=1e-3)
    shaft = parts["shaft"]
    assert shaft.inertia_axis == pytest.approx(SHAFT_DENSITY * np.pi * ri**4 * g.L / 2, rel=1e-3)
    # magnets: alpha_m of an annulus between R_ro - l_m and R_ro
    mag = parts["magnets"]
    vol = g.alpha_m * np.pi * (g.R_ro**2 - ro**2) * g.L
    assert mag.volume == pytest.approx(vol, rel=1e-3)
    assert mag.inertia_axis == pytest.approx(mag.mass * (ro**2 + g.R_ro**2) / 2, rel=1e-3)
    assert mesh.rotor_inertia == pytest.approx(core.inertia_axis + shaft.inertia_axis + mag.inertia_axis, rel=1e-12)


def test_stator_area_and_slots(seed_result, mesh):
    """Stator = annulus minus the slots; the drawn winding region agrees with eq 3.44
    within 5 % (eq 3.44 subtracts a w_tb x d_3 rectangle for the teeth; the drawn teeth
    are cut by arcs, an O((w_tb / 2 R)^2) = 4 % difference here; 2.5 % is found)."""
    g = seed_result.geometry
    xs = cross_section(g)
    coil_area = sum(a.area + b.area for a, b in xs.coil_sides) / g.slots
    assert coil_area == pytest.approx(g.A_s, rel=0.05)
    assert mesh.meshes["stator"].volume == pytest.approx(xs.stator.area * g.L, rel=1e-9)
    # stator area = annulus - slots (winding region + shoe region + openings)
    assert xs.stator.area < np.pi * (g.R_so**2 - g.R_si**2) - g.slots * coil_area


def test_end_turns_have_the_resistance_length(seed_result):
    """Each end turn is a half annulus whose mean length is the l_et of the resistance:
    its volume is l_et x w_c x d_3."""
    g = seed_result.geometry
    from motor_design.geometry import _end_turn

    w_c = float(g.slot_width(g.R_sb - g.d_3 / 2)) / 2
    et = _end_turn(g, 0.3, True)
    assert et.volume == pytest.approx(end_turn_length(g) * w_c * g.d_3, rel=1e-3)
    assert et.bounds[0, 2] == pytest.approx(g.L) and et.bounds[1, 2] == pytest.approx(g.L + g.w_tb / 2 + w_c, rel=1e-3)


def test_glb_round_trip(mesh):
    scene = trimesh.load(io.BytesIO(mesh.export_glb()), file_type="glb")
    assert set(scene.geometry) == {"stator", "coils", "magnets", "rotor_core", "shaft"}
    total = sum(g.volume for g in scene.geometry.values())
    assert total == pytest.approx(sum(m.volume for m in mesh.meshes.values()), rel=1e-6)


def test_mass_against_seed(seed_result, mesh):
    """Seed Table 3.14: 26 kg from Motor-CAD, housing included. The active parts of our
    (larger, 74 mm) rotor design weigh 23.6 kg; they must stay below the seed's total and
    above the iron alone."""
    assert 15 < mesh.mass < 26
    assert mesh.masses()["stator"] > mesh.masses()["coils"]
