"""Scene composition: organ meshes with answers derivable on paper (counts, orientation, heights), and
the composed world (parts, envelope, each organ's own breathing slide)."""

import numpy as np
import pytest

from synthsurg.spec import OrgansSpec, TissueSpec
from synthsurg.world.organs import (RING_SECTORS, SINK_MM, TUBE_SECTORS, Bowel, Fascia, Fat, Solid, compose,
                                    _sinuous_line, fray_profile, grid_height_mm, outward, polar_patch)
from synthsurg.world.timeline import build_world
from synthsurg.world.tissue import make_tissue, with_organs
from tests.conftest import tiny_spec


def flat(x, y):
    return np.zeros(np.shape(x))


def signed_areas(xy, faces):
    a, b, c = xy[faces[:, 0]], xy[faces[:, 1]], xy[faces[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def edges_shared_twice(faces):
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return np.all(counts == 2)


def test_polar_patch_covers_the_unit_disk_counter_clockwise():
    radius, angle, faces = polar_patch(5, 12)
    assert len(radius) == 1 + 5 * 12 and radius[0] == 0 and np.isclose(radius.max(), 1)
    xy = np.stack([radius * np.cos(angle), radius * np.sin(angle)], 1)
    area = signed_areas(xy, faces)
    assert np.all(area > 0)  # every face counter-clockwise seen from +z: normals up, towards the camera
    # the faces tile the inscribed 12-gon of the outer ring: area 12 * sin(30 deg) / 2 = 3
    assert np.isclose(area.sum(), 3.0)


def test_solid_organ_height_is_its_height_at_the_centre_and_sinks_at_the_rim():
    s = Solid((10.0, -5.0), (20.0, 10.0), 0.0, 12.0, (0.0, 0.0))
    assert np.isclose(s.top(np.array([10.0]), np.array([-5.0]), flat)[0], 12.0)
    assert np.isclose(s.top(np.array([30.0 - 1e-9]), np.array([-5.0]), flat)[0], -SINK_MM, atol=1e-3)
    assert np.isnan(s.top(np.array([10.0]), np.array([6.0]), flat)[0])  # beyond the 10 mm half axis
    v, f = s.mesh(flat)
    assert np.all(signed_areas(v[:, :2], f) > 0) and np.isclose(v[:, 2].max(), 12.0, atol=0.05)


def test_bowel_loop_is_a_closed_tube_with_outward_normals_and_known_volume():
    line = np.stack([np.linspace(-30, 30, 76), np.zeros(76)], 1)  # straight, 60 mm, 0.8 mm steps
    b = Bowel(line, 5.0, 1e9)  # one fold as long as the loop: narrowed by a tenth throughout, radius 4.5 mm
    v, f = b.mesh(flat)
    assert edges_shared_twice(f)  # closed: every edge between exactly two faces
    p = v[f]
    volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6
    # a cylinder of radius 4.5 over 60 - 2 * 5 mm and two half-ellipsoids (4.5, 4.5, 5) as its rounded ends,
    # less the polygon's loss (28 sectors: area factor sin(2 pi / 28) * 28 / (2 pi) = 0.9916) and the cut tips
    tube = (np.pi * 4.5 ** 2 * 50 + 2 * 2 / 3 * np.pi * 4.5 ** 2 * 5) * 0.9916
    assert 0.98 * tube < volume < tube
    assert np.isclose(v[:, 2].max(), 0.6 * 5 + 4.5, atol=0.01)  # centre 60 % of the (unnarrowed) radius over the bed
    top = b.top(np.full(3, -0.4), np.array([0.0, 2.7, 6.0]), flat)  # over a centre-line point
    assert np.allclose(top[:2], [3 + 4.5, 3 + 3.6]) and np.isnan(top[2])  # sqrt(4.5^2 - 2.7^2) = 3.6; beyond


def test_outward_flips_an_inside_out_surface():
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=1)
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    assert np.array_equal(outward(v, f), f) and np.array_equal(outward(v, f[:, ::-1]), f)


def test_fat_lobule_top_is_the_highest_lobule():
    fat = Fat(np.array([[0.0, 0.0], [3.0, 0.0]]), np.array([4.0, 2.0]))
    top = fat.top(np.array([0.0, 3.0, 10.0]), np.array([0.0, 0.0, 0.0]), flat)
    # lobule centres at 0.3 * 0.55 * r over the bed, tops 0.55 * r over their centres
    assert np.isclose(top[0], 1.3 * 0.55 * 4)
    assert np.isclose(top[1], max(0.3 * 0.55 * 4 + 0.55 * 4 * np.sqrt(1 - 9 / 16), 1.3 * 0.55 * 2)) and np.isnan(top[2])


def test_grid_height_is_bilinear():
    z = np.array([[0.0, 1.0], [2.0, 3.0]])  # z = x_index + 2 * y_index over a 10 mm patch
    assert np.isclose(grid_height_mm(z, 10.0, 0.0, 0.0), 1.5)
    assert np.isclose(grid_height_mm(z, 10.0, -5.0, 5.0), 2.0)


def test_composed_tissue_parts_envelope_and_uv():
    t = TissueSpec(grid=60, bumps=0, dome_mm=(0.0, 0.0))
    bed = make_tissue(t, np.random.default_rng(0))
    assert with_organs(bed, OrgansSpec(), t.size_mm, "liver", np.random.default_rng(1)) is bed  # no organs: the bed
    spec = OrgansSpec(solid=1, bowel=2, fat=1, fascia=1, spread_mm=10.0)
    tissue = with_organs(bed, spec, t.size_mm, "liver", np.random.default_rng(1))
    assert [p.kind for p in tissue.parts] == ["bed", "solid", "bowel", "bowel", "fat", "fascia"]
    assert sum(p.n_vertices for p in tissue.parts) == len(tissue.vertices_mm)
    assert sum(p.n_faces for p in tissue.parts) == len(tissue.faces)
    for p in tissue.parts:  # each part's faces index its own vertices only
        f = tissue.faces[p.faces]
        assert f.min() >= p.first_vertex and f.max() < p.first_vertex + p.n_vertices
    assert np.array_equal(tissue.vertices_mm[:len(bed.vertices_mm)], bed.vertices_mm)
    assert np.all(tissue.envelope_mm >= bed.envelope_mm) and tissue.envelope_mm.max() > 5  # organs stand on the bed
    # where the bed is topmost the envelope is the bed; where an organ is, it stands over the bed
    on_bed = tissue.top_part == 0
    assert np.array_equal(tissue.envelope_mm[on_bed], bed.envelope_mm[on_bed])
    assert np.all(tissue.envelope_mm[~on_bed] > bed.envelope_mm[~on_bed])
    assert set(np.unique(tissue.top_part)) <= set(range(len(tissue.parts))) and (~on_bed).any()
    uv = np.column_stack([tissue.vertices_mm[:, :2], np.ones(len(tissue.vertices_mm))]) @ tissue.uv_from_xy.T
    planar = np.ones(len(uv), bool)
    for i, (part, owner) in enumerate(zip(tissue.parts, tissue.charted)):
        planar[part.vertices] = owner is None
        if part.kind in ("solid", "bowel"):  # a solid organ or a bowel loop: its own chart
            assert owner == i
        elif part.kind == "fascia":  # a sheet: the chart of the solid organ under it (through any sheets), if any
            below = tissue.charted[part.under]
            assert owner == (below if below is not None and tissue.parts[below].kind == "solid" else None)
        else:
            assert owner is None
    assert np.allclose(tissue.uv[planar], uv[planar])  # every other part: the bed's planar map
    # the same draws give the same organs
    again = compose(bed.vertices_mm, bed.faces, bed.grid, t.size_mm, spec, "liver", np.random.default_rng(1))
    assert np.array_equal(again[0], tissue.vertices_mm) and np.array_equal(again[1], tissue.faces)


def test_each_organ_slides_over_the_bed_by_its_own_amount():
    spec = tiny_spec(tissue={"grid": 40}, organs={"solid": 1, "bowel": 1, "spread_mm": 10},
                     motion={"heartbeat_mm": [0, 0], "heartbeat_lateral_mm": [0, 0]}, tools={"passes_per_min": 0})
    world = build_world(spec, 0, 0)
    d = world.deform
    t = (0.25 - d.breathing_phase / (2 * np.pi)) / d.breathing_hz  # sin(...) = 1: a full breath
    moved = world.tissue_at(t) - world.tissue.vertices_mm
    for part in world.tissue.parts:
        want = np.array(d.breathing_slide_mm) + np.array(part.slide_mm)
        assert np.allclose(moved[part.vertices, :2], want, atol=1e-9)
        assert np.allclose(moved[part.vertices, 2], d.breathing_mm, atol=1e-9)
    assert len({p.slide_mm for p in world.tissue.parts}) == 3  # the bed's own (0, 0) and two drawn ones


def test_a_fascia_sheet_frays_from_its_opacity_to_nothing_at_the_rim():
    fray = np.linspace(0.2, 0.5, RING_SECTORS)
    sheet = Fascia((0.0, 0.0), (10.0, 6.0), 0.0, 0.6, fray)
    radius, angle, _ = polar_patch(24)
    op = sheet.vertex_opacity()
    assert op.shape == radius.shape and op[0] == 0.6  # the middle: its opacity
    assert np.all(op[radius == 1] == 0)  # the rim: nothing
    per_angle = np.concatenate([[1.0], np.tile(fray, 24)])
    assert np.all(op[1 - radius >= per_angle] == 0.6)  # opaque-most inside each angle's fray
    rings = op[1:].reshape(24, RING_SECTORS)  # rings outwards, one column per angle
    assert np.all(np.diff(rings, axis=0) <= 0)  # fading monotonically outwards
    k = np.argmin(np.abs(1 - radius[1:RING_SECTORS * 24 + 1:RING_SECTORS] - 0.1))  # a ring at 1 - r = 0.1
    t = (1 - radius[1 + k * RING_SECTORS]) / 0.2  # at the narrowest fray (0.2): smoothstep of t
    assert np.isclose(rings[k, 0], 0.6 * t * t * (3 - 2 * t))
    assert np.all(Fascia((0.0, 0.0), (10.0, 6.0), 0.0).vertex_opacity() == 1)  # the default: opaque


def test_fray_profile_spans_its_range():
    fray = fray_profile(np.random.default_rng(0), 0.15, 0.45)
    assert fray.shape == (RING_SECTORS,) and np.isclose(fray.min(), 0.15) and np.isclose(fray.max(), 0.45)
    assert np.abs(np.diff(fray)).max() < 0.1  # neighbouring angles fade alike


def test_a_translucent_sheet_records_what_it_mostly_lies_on():
    t = TissueSpec(grid=60, bumps=0, dome_mm=(0.0, 0.0))
    bed = make_tissue(t, np.random.default_rng(0))
    over_solid = OrgansSpec(solid=1, fascia=1, spread_mm=0.0, solid_radius_mm=(30.0, 30.0),
                            fascia_radius_mm=(10.0, 10.0), fascia_opacity=(0.5, 0.5))
    tissue = with_organs(bed, over_solid, t.size_mm, "liver", np.random.default_rng(1))
    assert [(p.kind, p.under) for p in tissue.parts] == [("bed", 0), ("solid", 0), ("fascia", 1)]
    fascia = tissue.parts[2]
    assert np.all(tissue.opacity[:fascia.first_vertex] == 1) and tissue.opacity[fascia.first_vertex] == 0.5
    assert tissue.opacity[fascia.vertices].min() == 0
    on_bed = with_organs(bed, OrgansSpec(fascia=1, fascia_opacity=(0.5, 0.5)), t.size_mm, "liver",
                         np.random.default_rng(1))
    assert [(p.kind, p.under) for p in on_bed.parts] == [("bed", 0), ("fascia", 0)]
    opaque = with_organs(bed, OrgansSpec(solid=1, fascia=1, fascia_opacity=(1.0, 1.0)), t.size_mm, "liver",
                         np.random.default_rng(1))
    assert opaque.opacity is None  # opaque sheets: no opacity at all, and the same draws as before it existed


def test_a_bowel_loops_chart_runs_along_and_around_it_at_the_textures_scale():
    """A loop on a flat bed: neighbouring vertices are as far apart in its chart as on its surface (along it:
    from ring centre to ring centre; round a ring: its arc at the nominal radius against its chord), where the
    planar map from above squeezes the flanks to nothing."""
    loop = Bowel(_sinuous_line((0.0, 0.0), 0.3, 80.0, np.random.default_rng(4)), 5.0, 25.0)

    def flat(x, y):
        return np.zeros(np.shape(x))

    v, _ = loop.mesh(flat)
    k = TUBE_SECTORS
    rings = v[:-2].reshape(-1, k, 3)
    chart = loop.chart(v, flat)[:-2].reshape(len(rings), k, 2)
    along_3d = np.linalg.norm(np.diff(rings.mean(axis=1), axis=0), axis=-1)  # from ring centre to ring centre
    assert np.diff(chart[..., 0], axis=0) == pytest.approx(np.broadcast_to(along_3d[:, None], (len(rings) - 1, k)))
    chord = np.linalg.norm(rings - np.roll(rings, -1, axis=1), axis=-1)
    arc = np.abs(chart[..., 1] - np.roll(chart[..., 1], -1, axis=1))
    seam = arc[0].argmax()  # the one step that wraps round from 2 pi r back to 0, under the loop
    keep = np.arange(k) != seam
    # the arc at the nominal radius against the ring's chord at its own radius (a tenth less at a fold)
    radius = np.linalg.norm(rings - rings.mean(axis=1, keepdims=True), axis=-1).mean(axis=1, keepdims=True)
    want = np.broadcast_to((5.0 / radius) * (np.pi / k) / np.sin(np.pi / k), arc.shape)
    body = slice(10, -10)  # away from the rounded ends, where the radius falls to a quarter
    assert arc[body][:, keep] / chord[body][:, keep] == pytest.approx(want[body][:, keep], rel=1e-9)
    assert rings[:, (seam + 1) % k, 2] == pytest.approx(rings[..., 2].min(axis=1))  # around 0: the bottom
