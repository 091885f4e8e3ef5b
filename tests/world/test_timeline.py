"""The world's tissue height at a time: what tools ride over and a swab lies on."""

import dataclasses

import numpy as np
import pytest

from synthsurg.world.deform import DeformParams, deform
from synthsurg.world.organs import Part
from synthsurg.world.timeline import build_world
from synthsurg.world.tissue import TissueMesh, grid_faces
from synthsurg.world.tools import GAUZE, GAUZE_LIFT_MM, ToolPass, tool_mesh
from tests.conftest import tiny_spec

SIZE_MM, GRID = 100.0, 21
BREATH = DeformParams(breathing_hz=0.25, breathing_mm=2.0, breathing_phase=0.0, breathing_slide_mm=(1.0, 0.0),
                      heartbeat_hz=1.0, heartbeat_mm=0.0, heartbeat_lateral_mm=0.0, heartbeat_phase=0.0,
                      heart_centre_mm=(0.0, 0.0), heart_radius_mm=30.0, push_radius_mm=3.0, rigid=False)
FULL_BREATH_S = 1.0  # sin(2 pi 0.25 Hz 1 s) = 1: raised 2 mm and slid 1 mm along +x


def plane_world(top_part=None, parts=None, **world):
    """The tiny scene's world with its tissue replaced by the plane z = 0.5 x + 3 (mm) and BREATH's motion."""
    spec = tiny_spec(video={"n_frames": 30}, tissue={"size_mm": SIZE_MM, "grid": GRID}, tools={"passes_per_min": 0})
    xs = np.linspace(-SIZE_MM / 2, SIZE_MM / 2, GRID)
    x, y = np.meshgrid(xs, xs)
    z = 0.5 * x + 3.0
    v = np.stack([x.ravel(), y.ravel(), z.ravel()], 1)
    parts = parts or (Part("bed", None, 0, len(v), 0, 2 * (GRID - 1) ** 2),)
    tissue = TissueMesh(v, grid_faces(GRID), v[:, :2] / 10, GRID, np.eye(2, 3), parts, z, top_part)
    return dataclasses.replace(build_world(spec, 0, 0), tissue=tissue, deform=BREATH, **world)


def test_the_tissue_height_now_is_that_of_the_rest_point_that_moved_there():
    world = plane_world()
    x, y = np.array([-20.0, 0.0, 30.0]), np.array([5.0, 0.0, -10.0])
    assert world.surface_z(x, y) == pytest.approx(0.5 * x + 3.0)  # at rest
    # at full breath the plane has slid 1 mm along +x and risen 2 mm: 0.5 (x - 1) + 3 + 2
    assert world.surface_z(x, y, FULL_BREATH_S) == pytest.approx(0.5 * (x - 1.0) + 5.0)
    point = world.surface_z(30.0, -10.0, FULL_BREATH_S)
    assert isinstance(point, float) and point == pytest.approx(0.5 * 29.0 + 5.0)  # a float for a point


def test_the_height_now_follows_the_slide_of_the_organ_on_top_there():
    top = np.zeros((GRID, GRID), np.int64)
    top[:, GRID // 2 + 1:] = 1  # an organ topmost from the grid's column at x = 5 mm on, sliding 2 mm more along +x
    parts = (Part("bed", None, 0, GRID * GRID, 0, 2 * (GRID - 1) ** 2), Part("solid", "liver", 0, 0, 0, 0, (2.0, 0.0)))
    world = plane_world(top, parts)
    # over the organ the rest point is 3 mm back: 0.5 (20 - 3) + 5; over the bed 1 mm back: 0.5 (-20 - 1) + 5
    assert world.surface_z(np.array([20.0, -20.0]), np.zeros(2), FULL_BREATH_S) == pytest.approx([13.5, -5.5])


def test_a_laid_swab_lies_on_the_breathing_tissue_and_the_grasper_presses_it_there():
    # a swab pass over the plane from x = -10 to 10, stopped at its middle from 0.5 to 1.5 s, pressing 0.05 mm
    swab = ToolPass(GAUZE, 0.0, 2.0, (-10.0, 0.0, 20.0), (10.0, 0.0, 20.0), (0.0, 0.0, 1.0), 0.05, 1.0)
    world = plane_world(tool_meshes=(tool_mesh(GAUZE, 2.5),), passes=(swab,))
    state = world.state(25)  # 1 s at 25 Hz: full breath, mid-dwell
    cloth = state.tools_mm[0]
    # the tissue there now is the plane 0.5 (x - 1) + 5: the whole swab lies GAUZE_LIFT_MM over it
    assert cloth[:, 2] == pytest.approx(0.5 * (cloth[:, 0] - 1.0) + 5.0 + GAUZE_LIFT_MM, abs=1e-5)
    (cx, cy, depth), = state.contacts
    tip = swab.tip(1.0, lambda x, y: world.surface_z(x, y, FULL_BREATH_S))
    assert tip == pytest.approx([cx, cy, 0.5 * (cx - 1.0) + 5.0 - 0.05])  # 0.05 mm into the tissue where it is now
    # and the tissue there is dented to the tip: the rest point 1 mm behind it, moved, is at the tip's height
    moved = deform(np.array([[cx - 1.0, cy, 0.5 * (cx - 1.0) + 3.0]]), FULL_BREATH_S, BREATH, state.contacts)
    assert moved[0] == pytest.approx(tip) and depth == pytest.approx(0.05)


def test_a_state_without_blood_is_the_same_geometry():
    """state(blood=False) leaves out only the blood map: every vertex, tool and pose as with it."""
    spec = tiny_spec(tools={"passes_per_min": [6.0, 6.0]}, blood={"bleeds_per_min": [300.0, 300.0], "offset_mm": [0, 2]})
    world = build_world(spec, 0, 0)
    full, bare = world.state(20), world.state(20, blood=False)
    assert full.blood is not None and full.blood.max() > 0 and bare.blood is None
    assert np.array_equal(full.tissue_mm, bare.tissue_mm) and len(full.tools_mm) == len(bare.tools_mm) > 0
    assert all(np.array_equal(a, b) for a, b in zip(full.tools_mm, bare.tools_mm))
    assert np.array_equal(full.world_from_left, bare.world_from_left) and full.contacts == bare.contacts


def test_the_tissue_of_some_vertices_is_those_rows_of_the_whole_tissue():
    """tissue_at(vertices=...) (the cull's pass over the vertices no frame has shown yet): the very values of
    those rows of the whole tissue, across two parts that slide apart and under a tip denting the tissue."""
    n = GRID * GRID
    parts = (Part("bed", None, 0, 200, 0, 0), Part("solid", "liver", 200, n - 200, 0, 0, (2.0, 0.0)))
    world = plane_world(parts=parts)
    dent = ((5.0, 0.0, 1.5),)
    some = np.array([0, 3, 199, 200, 201, 350, n - 1])
    whole = world.tissue_at(FULL_BREATH_S, dent)
    assert np.array_equal(world.tissue_at(FULL_BREATH_S, dent, some), whole[some])
    assert whole[300, 0] - world.tissue.vertices_mm[300, 0] == pytest.approx(3.0)  # the organ's 1 + 2 mm slide
    one = plane_world()  # a single part: the bed's own motion
    assert np.array_equal(one.tissue_at(FULL_BREATH_S, dent, some), one.tissue_at(FULL_BREATH_S, dent)[some])


def test_the_contacts_dent_the_states_tissue_and_are_made_once_per_time():
    """contacts(t): the tips pressing the tissue (the laid swab above: the grasper's tip 0.05 mm into it), which
    dent the state's tissue; made once per time and kept (the cull's pass and the frames meet the same times)."""
    swab = ToolPass(GAUZE, 0.0, 2.0, (-10.0, 0.0, 20.0), (10.0, 0.0, 20.0), (0.0, 0.0, 1.0), 0.05, 1.0)
    world = plane_world(tool_meshes=(tool_mesh(GAUZE, 2.5),), passes=(swab,))
    first = world.contacts(world.time_s(25))
    assert len(first) == 1 and first[0][2] == pytest.approx(0.05, abs=1e-3)
    assert world.contacts(world.time_s(25)) is first and world.state(25).contacts == first
    undented = world.tissue_at(FULL_BREATH_S).astype(np.float32).astype(np.float64)
    assert np.abs(world.state(25).tissue_mm - undented).max() == pytest.approx(0.05, abs=1e-3)  # the dent is there
    assert world.contacts(world.time_s(0)) == ()  # the pass has not reached the tissue yet


def test_a_video_paints_its_drawn_vessel_density_into_every_texture_and_changes_nothing_else():
    """organs.vessel_density 1: each organ's albedo is the library's (hue and saturation kept); 2: more vessel
    paint, 0: less (darker and lighter on the whole), in the albedo alone; the same geometry and poses."""
    from synthsurg.world.texture import load_maps

    plain, dense, sparse = (build_world(tiny_spec(organs={"fat": 1, "vessel_density": [d, d], "hue_deg": [0, 0],
                                                          "saturation": [1, 1]}), 0, 0) for d in (1.0, 2.0, 0.0))
    assert len({p.texture for p in plain.tissue.parts}) >= 2  # the bed's texture and the fat's
    for part, a, b, c in zip(plain.tissue.parts, plain.maps, dense.maps, sparse.maps):
        if part.texture:  # the bed's is procedural here
            assert np.array_equal(a.albedo, load_maps(part.texture).albedo)
        more, less = (m.albedo.astype(int) - a.albedo.astype(int) for m in (b, c))
        assert more.mean() < 0 < less.mean() and (more < -20).any() and (less > 20).any()
        assert all(np.array_equal(getattr(m, k), getattr(a, k)) for m in (b, c) for k in ("bump", "roughness"))
    assert np.array_equal(plain.poses, dense.poses) and np.array_equal(plain.tissue.vertices_mm, dense.tissue.vertices_mm)
