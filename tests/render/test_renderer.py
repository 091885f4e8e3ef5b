"""The ground truth against the renderer itself: the written calibration is the one the images obey.

GT is computed from the simulation; here Mitsuba is asked independently where things are:
its own camera rays through the pixel our calibration gives, and its AOV (position, shape index).
Mitsuba puts pixel i's centre at i + 0.5 and OpenCV at i; a half-pixel slip fails these tests.
"""

import cv2 as cv
import numpy as np
import pytest

from synthsurg.render.renderer import BOTH, MitsubaRenderer, part_key, tool_key
from synthsurg.spec import TruthSpec
from synthsurg.format.rectify import stereo_rectify
from synthsurg.truth.keypoints import MaterialPoint, positions, to_rectified
from synthsurg.truth.labels import label_frame
from synthsurg.world.rig import ideal_view
from synthsurg.world.timeline import build_world
from tests.conftest import tiny_spec


def setup(spec, seed=3, video=0):
    world = build_world(spec, seed, video)
    rig = world.rig
    views = tuple(ideal_view(k, d, rig.width_px, rig.height_px) for k, d in
                  ((rig.k_left, rig.d_left), (rig.k_right, rig.d_right)))
    rect = stereo_rectify(rig.calibration(), rig.width_px, rig.height_px)
    return world, views, rect, MitsubaRenderer(world, views, 1, "llvm_ad_rgb")


def ideal_pixel(rect, view, r_rect_to_cam, uv_rect, k_render):
    """Rectified pixel -> the ideal (rendered) view's pixel, through the rectified ray."""
    p = rect.p1 if view == 0 else rect.p2
    ray = np.linalg.solve(p[:, :3], np.array([uv_rect[0], uv_rect[1], 1.0]))  # direction in the rectified frame
    d = r_rect_to_cam @ ray
    h = k_render @ (d / d[2])
    return h[:2]


ORGANS = {"solid": 1, "bowel": 2, "fat": 1, "fascia": 1, "spread_mm": 12.0}


@pytest.fixture(scope="module", params=["bed", "organs"])
def scene(request):
    """The bed alone, and the bed with organs lying on it (each organ its own Mitsuba shape)."""
    return setup(tiny_spec(tools={"passes_per_min": 0}, organs=ORGANS if request.param == "organs" else {}))


@pytest.fixture(scope="module")
def organ_scene():
    return setup(tiny_spec(tools={"passes_per_min": 0}, organs=ORGANS))


def test_mitsuba_rays_hit_the_points_of_every_organ(organ_scene):
    """Material points on each organ, projected with our calibration: Mitsuba's own rays through those pixels
    hit the very triangle (the organ's shape's triangle mapped back to the whole tissue mesh) and the point,
    within 0.05 rectified px."""
    world, views, rect, renderer = organ_scene
    rng = np.random.default_rng(1)
    state = world.state(9)
    renderer.update(state)
    for part in world.tissue.parts:
        faces = np.arange(part.first_face, part.first_face + part.n_faces)
        centroid = state.tissue_mm[world.tissue.faces[faces]].mean(axis=1)
        _, uv_c, _, front = to_rectified(centroid, state.world_from_left, rect)
        inside = front & (uv_c[:, 0] > 5) & (uv_c[:, 0] < world.rig.width_px - 5) & (uv_c[:, 1] > 5) \
            & (uv_c[:, 1] < world.rig.height_px - 5)
        chosen = rng.choice(faces[inside], size=min(300, inside.sum()), replace=False)
        points = [MaterialPoint(int(f), tuple(rng.dirichlet([1, 1, 1]))) for f in chosen]
        x = positions(points, world.tissue.faces, state.tissue_mm)
        _, uv_l, _, _ = to_rectified(x, state.world_from_left, rect)
        px = np.array([ideal_pixel(rect, 0, rect.r1.T, uv, views[0].k_render) for uv in uv_l])
        o, d = renderer.camera_rays(0, px)
        t, what, face, _ = renderer.surface_hits(o, d)
        same = (what == 0) & (face == chosen)  # seen (not behind another organ or its own far side)
        assert same.sum() >= 20, part.kind
        hit = o + t[:, None] * d / np.linalg.norm(d, axis=1, keepdims=True)
        _, hl, _, _ = to_rectified(hit[same], state.world_from_left, rect)
        assert np.abs(hl - uv_l[same]).max() < 0.05, part.kind
        assert np.all(what[~same] >= 0)  # the rest hit something too: an organ in front (none fell between)


def test_only_changed_shapes_are_uploaded(organ_scene):
    world, views, rect, renderer = organ_scene
    renderer.update(world.state(3))
    before = dict(renderer._uploaded)
    renderer.update(world.state(3))
    assert all(renderer._uploaded[k] is v for k, v in before.items())  # nothing moved: nothing uploaded
    renderer.update(world.state(4))
    assert all(renderer._uploaded[k] is not before[k] for k in before if k.startswith(("tissue", "organ")))


def test_a_new_renderer_is_at_frame_0_so_its_first_update_uploads_nothing():
    """The shapes are made where frame 0 has them (the tissue moved and dented, the tools where their passes put
    them), so a video's first update moves nothing and rebuilds no acceleration structure."""
    world, views, rect, renderer = setup(tiny_spec(tools={"passes_per_min": [6.0, 6.0]}, organs=ORGANS))
    state = world.state(0)
    assert not np.array_equal(state.tissue_mm, world.tissue.vertices_mm) and len(state.tools_mm) > 0
    for i, vertices, _ in renderer._parts:
        assert np.array_equal(renderer._uploaded[part_key(i)], state.tissue_mm[vertices].astype(np.float32))
    for i, v in enumerate(state.tools_mm):
        assert np.array_equal(renderer._uploaded[tool_key(i)], v.astype(np.float32))
    before = dict(renderer._uploaded)
    renderer.update(state)
    assert renderer._uploaded.keys() == before.keys() and all(renderer._uploaded[k] is v for k, v in before.items())


def test_no_rays_give_no_hits(organ_scene):
    t, what, face, uv = organ_scene[3].surface_hits(np.zeros((0, 3)), np.zeros((0, 3)))
    assert t.shape == what.shape == face.shape == (0,) and uv.shape == (0, 2)
    assert t.dtype == uv.dtype == np.float64 and what.dtype == face.dtype == np.int64


def test_mitsuba_rays_through_our_pixels_hit_the_point(scene):
    world, views, rect, renderer = scene
    rng = np.random.default_rng(0)
    n = world.tissue.grid
    mid = [(i * n + j) for i in range(n // 3, 2 * n // 3, 3) for j in range(n // 3, 2 * n // 3, 3)]
    faces = np.flatnonzero(np.isin(world.tissue.faces[:, 0], mid))[:60]
    points = [MaterialPoint(int(f), tuple(rng.dirichlet([1, 1, 1]))) for f in faces]
    for frame in (0, 17):
        state = world.state(frame)
        renderer.update(state)
        x = positions(points, world.tissue.faces, state.tissue_mm)
        _, uv_l, uv_r, _ = to_rectified(x, state.world_from_left, rect)
        worst = 0.0
        for view, uvs, r_rect, pose in ((0, uv_l, rect.r1, state.world_from_left),
                                        (1, uv_r, rect.r2, state.world_from_right)):
            px = np.array([ideal_pixel(rect, view, r_rect.T, uv, views[view].k_render) for uv in uvs])
            o, d = renderer.camera_rays(view, px)
            t, what = renderer.first_hits(o, d)
            hit = o + t[:, None] * d / np.linalg.norm(d, axis=1, keepdims=True)
            ok = what == 0
            assert ok.mean() > 0.9
            _, hl, hr, _ = to_rectified(hit[ok], state.world_from_left, rect)
            worst = max(worst, np.abs((hl if view == 0 else hr) - uvs[ok]).max())
        assert worst < 0.05  # rectified pixels


def test_raw_frame_remap_points_at_the_projection(scene):
    """Raw pixel = cv.projectPoints with the written M, D; the raw image samples the ideal render there."""
    world, views, rect, renderer = scene
    state = world.state(5)
    renderer.update(state)
    rig = world.rig
    n = world.tissue.grid
    # centroids of triangles near the middle (a ray through a vertex or an edge may slip between triangles)
    mid = (n // 2) * (n - 1) + n // 2  # the triangle whose first corner is the middle vertex
    x = state.tissue_mm[world.tissue.faces[[mid + k for k in range(-6, 7, 3)]]].mean(axis=1)
    left_from_world = np.linalg.inv(state.world_from_left)
    raw, _ = cv.projectPoints((x @ left_from_world[:3, :3].T + left_from_world[:3, 3]), np.zeros(3), np.zeros(3),
                              rig.k_left, rig.d_left)
    raw = raw.reshape(-1, 2)
    mx, my = views[0].map_x, views[0].map_y
    ideal = np.stack([cv.remap(mx, raw[:, :1].astype(np.float32), raw[:, 1:].astype(np.float32), cv.INTER_LINEAR),
                      cv.remap(my, raw[:, :1].astype(np.float32), raw[:, 1:].astype(np.float32), cv.INTER_LINEAR)],
                     -1).reshape(-1, 2)
    o, d = renderer.camera_rays(0, ideal)
    t, what = renderer.first_hits(o, d)
    hit = o + t[:, None] * d / np.linalg.norm(d, axis=1, keepdims=True)
    back, _ = cv.projectPoints((hit @ left_from_world[:3, :3].T + left_from_world[:3, 3]), np.zeros(3), np.zeros(3),
                               rig.k_left, rig.d_left)
    assert np.all(what == 0) and np.abs(back.reshape(-1, 2) - raw).max() < 0.05  # raw pixels


def assert_at_pixel_centres(pos, on_tissue, world_from_cam, k):
    """Each pixel's mean tissue position projects to that pixel's centre (OpenCV convention)."""
    h, w = on_tissue.shape
    jj, ii = np.meshgrid(np.arange(w), np.arange(h))
    ok = on_tissue.ravel()
    p = pos.reshape(-1, 3)[ok]
    cam = np.linalg.inv(world_from_cam)
    xc = p @ cam[:3, :3].T + cam[:3, 3]
    u = k[0, 0] * xc[:, 0] / xc[:, 2] + k[0, 2]
    v = k[1, 1] * xc[:, 1] / xc[:, 2] + k[1, 2]
    du, dv = u - jj.ravel()[ok], v - ii.ravel()[ok]
    assert ok.mean() > 0.5
    assert abs(du.mean()) < 0.02 and abs(dv.mean()) < 0.02  # a convention slip would show as 0.5
    assert np.abs(du).max() < 0.6 and np.abs(dv).max() < 0.6  # each mean position lies in its own pixel


@pytest.mark.parametrize("view", [0, 1])
def test_aov_positions_project_to_pixel_centres(scene, view):
    world, views, rect, renderer = scene
    state = world.state(0)
    renderer.update(state)
    pos, shape = renderer.render_aov(view, spp=16)
    assert_at_pixel_centres(pos, shape == 0, (state.world_from_left, state.world_from_right)[view],
                            views[view].k_render)


def both_sensor(renderer) -> int:
    """The scene's index of the batch sensor that renders the frames."""
    return [s.id() for s in renderer.scene.sensors()].index(BOTH)


def test_one_render_call_shows_both_views_side_by_side(organ_scene):
    """The colour frames come from one batch sensor over both views (one render call a frame): its film's
    left half is the left view and its right half the right view, pixel for pixel, as the AOV of that very
    sensor shows (a swapped or shifted half fails)."""
    world, views, _, renderer = organ_scene
    state = world.state(0)
    renderer.update(state)
    pos, shape = renderer.render_aov(BOTH, spp=16)
    w = renderer.width_px
    assert shape.shape == (renderer.height_px, 2 * w)
    for view, pose in enumerate((state.world_from_left, state.world_from_right)):
        half = slice(view * w, (view + 1) * w)
        assert_at_pixel_centres(pos[:, half], shape[:, half] == 0, pose, views[view].k_render)
    both = both_sensor(renderer)
    film = np.array(renderer.mi.render(renderer.scene, sensor=both, spp=renderer.spp, seed=0))
    left, right = renderer.render(0)
    assert np.array_equal(left, film[:, :w]) and np.array_equal(right, film[:, w:]) and left.flags.c_contiguous


def test_frames_skip_bsdf_samples_without_changing_the_image(organ_scene):
    """The frames' direct integrator draws no BSDF samples: lit by the delta spot light alone, a BSDF-sampled ray
    never reaches a light, so the image is the default direct integrator's (emitter and BSDF samples), the
    same samples to float rounding (an area light or an environment would break this)."""
    world, _, _, renderer = organ_scene
    renderer.update(world.state(0))
    mi = renderer.mi
    both = both_sensor(renderer)
    full = np.array(mi.render(renderer.scene, sensor=both, integrator=mi.load_dict({"type": "direct"}),
                              spp=renderer.spp, seed=0))
    fast = np.concatenate(renderer.render(0), axis=1)
    assert fast.mean() > 0.02
    assert np.abs(fast - full).max() < 1e-4


def test_tool_covering_the_keypoint_pixel_means_not_visible():
    spec = tiny_spec(tools={"passes_per_min": 1, "kind": "probe", "shaft_radius_mm": 6.0, "pass_s": [0.96, 0.96],
                            "height_mm": [2.0, 2.0], "touch_fraction": 0.0},
                     video={"n_frames": 24}, camera={"path": "static"})
    world, views, rect, renderer = setup(spec, seed=5)
    truth = TruthSpec()
    state = world.state(0)
    renderer.update(state)
    # a point near where the camera looks, which the probe passes over
    centre = np.argmin(np.linalg.norm(state.tissue_mm[world.tissue.faces[:, 0]] - world.target_mm, axis=1))
    points = [MaterialPoint(int(centre), (1 / 3, 1 / 3, 1 / 3))]
    covered_seen = clear_seen = 0
    previous = None
    for f in range(world.n_frames):
        state = world.state(f)
        renderer.update(state)
        previous = label_frame(state, points, world.tissue.faces, rect, world.rig.width_px, world.rig.height_px,
                               truth, renderer.first_hits, previous)
        kp = previous[0]
        for view, uv, r_rect in ((0, kp.uv_left, rect.r1), (1, kp.uv_right, rect.r2)):
            px = ideal_pixel(rect, view, r_rect.T, uv, views[view].k_render)
            j, i = int(round(px[0])), int(round(px[1]))
            _, shape = renderer.render_aov(view, spp=4, seed=f)
            patch = shape[max(i - 1, 0):i + 2, max(j - 1, 0):j + 2]
            if np.all(patch >= 1):  # coded as in first_hits: 0 tissue, 1 the tool
                covered_seen += 1
                assert not kp.visible and "occluded_tool" in kp.reasons
            elif np.all(patch == 0) and view == 0:
                clear_seen += 1
    assert covered_seen >= 2 and clear_seen >= 2  # the pass really covered and uncovered the point


@pytest.mark.parametrize("organs", [{}, {"solid": 1, "spread_mm": 0.0}, {"bowel": 1, "spread_mm": 0.0}])
def test_blood_pool_renders_where_the_blood_map_puts_it(organs):
    """A pool off the target in x and y (a flipped or shifted map would move it) darkens the pixels around
    its centre's projection, and only there; an exactly rectified rig renders two distinct views. With a
    solid organ under the target, the pool lies on the organ (whose uv is the bed's planar map); on a bowel
    loop, whose uv is its own chart, it lies there too (the blood map laid over the chart's atlas)."""
    import dataclasses

    from synthsurg.world.blood import Bleed, BloodMap
    from synthsurg.world.organs import grid_nearest

    spec = tiny_spec(tools={"passes_per_min": 0}, motion={"rigid": True}, rig={"rectified": True}, organs=organs)
    world, views, rect, _ = setup(spec)
    x, y = world.target_mm[:2] + np.array([6.0, 4.0])
    if organs:  # the pool lies on that organ
        top = int(grid_nearest(world.tissue.top_part, spec.tissue.size_mm, x, y))
        assert world.tissue.parts[top].kind in organs
    pool = Bleed(float(x), float(y), -1.0, 1e6, 2.0, 1.0, (1.0, 0.0), 1e9)  # grown to 2 mm at once
    world = dataclasses.replace(world, blood=BloodMap((pool,), spec.tissue.size_mm, 800, np.zeros((800, 800))))
    renderer = MitsubaRenderer(world, views, 2, "llvm_ad_rgb")
    state = world.state(0)
    renderer.update(dataclasses.replace(state, blood=np.zeros_like(state.blood)))
    clean = renderer.render(0)
    renderer.update(state)
    bloody = renderer.render(0)
    assert not np.array_equal(clean[0], clean[1])  # the right view is not the left one
    for view, r_rect in ((0, rect.r1), (1, rect.r2)):
        changed = np.abs(bloody[view] - clean[view]).sum(-1) > 0.01
        rows, cols = np.nonzero(changed)
        _, uv_l, uv_r, _ = to_rectified(np.array([[x, y, world.surface_z(x, y)]]), state.world_from_left, rect)
        want = ideal_pixel(rect, view, r_rect.T, (uv_l if view == 0 else uv_r)[0], views[view].k_render)
        assert len(rows) > 10 and np.hypot(cols.mean() - want[0], rows.mean() - want[1]) < 1.0
        assert np.hypot(cols - want[0], rows - want[1]).max() < 8  # a 4 mm pool at this scale: a few pixels
        gb_bloody, gb_clean = bloody[view][changed][:, 1:], clean[view][changed][:, 1:]
        if not organs:
            assert (gb_bloody < gb_clean).all(axis=1).mean() > 0.9  # red: less G, B
        else:  # over the dark-red organ, fresh blood (brighter red, less green and blue than it) is redder
            r_bloody, r_clean = bloody[view][changed][:, 0].mean(), clean[view][changed][:, 0].mean()
            assert np.all(r_bloody / gb_bloody.mean(axis=0) > 2 * r_clean / gb_clean.mean(axis=0))


@pytest.mark.parametrize("kind", ["suture", "gauze"])
def test_a_thread_or_swab_over_the_keypoint_occludes_it_as_what_it_is(kind):
    """A needle driver's thread lying over the tissue, or a swab laid on it: the tissue point right behind one
    of its points (Mitsuba's own rays: first it, then the tissue) is occluded, and the reason names it
    (occluded_suture, event n_o; occluded_gauze, event g_o)."""
    from synthsurg.world.tools import SUTURE, THREAD, tool_mesh

    tools = {"kind": "needle_driver"} if kind == SUTURE else {"kind": "grasper", "gauze": 1.0, "dwell_s": [0.4, 0.4]}
    spec = tiny_spec(tools={**tools, "passes_per_min": 60, "pass_s": [0.9, 0.9], "height_mm": [2, 2],
                            "offset_mm": [0, 0], "touch_fraction": 0.0},
                     video={"n_frames": 24}, camera={"path": "static"}, motion={"rigid": True})
    world, views, rect, renderer = setup(spec, seed=2)
    assert world.occluders[1] == kind
    tp = world.passes[1]
    frame = int(round((tp.start_s + 0.5 * tp.duration_s) * spec.video.fps_hz))
    state = world.state(frame)
    renderer.update(state)
    if kind == SUTURE:
        part = tool_mesh(SUTURE, spec.tools.shaft_radius_mm).part
        rings = state.tools_mm[1][part == THREAD].reshape(-1, 6, 3).mean(axis=1)
        samples = rings[len(rings) // 4:-len(rings) // 4:4]  # thread points away from its ends
    else:
        samples = state.tools_mm[1][::37]  # swab vertices all over it
    eye = state.world_from_left[:3, 3]
    found = 0
    for p in samples:
        d = (p - eye) / np.linalg.norm(p - eye)
        t, what, _, _ = renderer.surface_hits(eye[None], d[None])
        if what[0] != 2:
            continue  # this thread point is hidden itself (by the driver) or missed between triangles
        origin, what2 = eye, what
        for _ in range(4):  # through the thread (its front, then its back) to the tissue behind it
            origin = origin + (t[0] + 1e-3) * d
            t, what2, face, uv = renderer.surface_hits(origin[None], d[None])
            if what2[0] != 2:
                break
        if what2[0] != 0:
            continue
        point = [MaterialPoint(int(face[0]), (1 - uv[0, 0] - uv[0, 1], uv[0, 0], uv[0, 1]))]
        kf = label_frame(state, point, world.tissue.faces, rect, world.rig.width_px, world.rig.height_px, TruthSpec(),
                         renderer.first_hits, None, world.occluders)[0]
        assert not kf.visible and f"occluded_{kind}" in kf.reasons.split("+"), kf.reasons
        found += 1
    assert found >= 3


def test_a_swab_laid_on_a_pool_turns_red_and_a_dry_one_stays_white():
    """The swab's pixels (Mitsuba's own AOV) mid-lay: red where the world bleeds under it (its stain map, soaked
    through over a pool wider than the swab), white cotton in the same world without blood."""
    import dataclasses

    from synthsurg.world.blood import Bleed, BloodMap

    spec = tiny_spec(tools={"kind": "grasper", "gauze": 1.0, "dwell_s": [0.4, 0.4], "passes_per_min": 60,
                            "pass_s": [0.9, 0.9], "height_mm": [2, 2], "offset_mm": [0, 0], "touch_fraction": 0.0},
                     video={"n_frames": 24}, camera={"path": "static"}, motion={"rigid": True})
    world, views, _, _ = setup(spec, seed=2)
    tp = world.passes[1]
    frame = int(round((tp.start_s + 0.5 * tp.duration_s) * spec.video.fps_hz))
    size = spec.tissue.size_mm
    pool = Bleed(*tp.tip(world.time_s(frame), world.surface_z)[:2], 0.0, 1.0e5, 30.0, 1.0, (1.0, 0.0), 100.0)
    colours = []
    for blood in (BloodMap((pool,), size, 64, np.zeros((64, 64))), None):
        w = dataclasses.replace(world, blood=blood)
        renderer = MitsubaRenderer(w, views, 2, "llvm_ad_rgb")
        renderer.update(w.state(frame))
        left, _ = renderer.render(0)
        _, codes = renderer.render_aov(0)
        swab = codes == 2  # tool 1, the swab
        assert swab.sum() > 50
        colours.append(left[swab].mean(axis=0))
    (r, g, b), (r0, g0, b0) = colours
    assert r > 5 * g and r > 5 * b  # soaked: blood red
    assert g0 > 0.8 * r0 and b0 > 0.8 * r0  # dry: white


def test_a_translucent_sheet_shows_what_it_lies_on():
    """A fascia sheet's look is blended with the part it lies on by its per-vertex opacity: at 0 its pixels
    are the bare scene's (the organ below shows through, 0.8 mm higher), at 1 its own, and at 0.5 exactly the
    mean of the two (the blend is linear in the BSDF, and with the delta spot light each sample's value
    depends on its pixel position alone, which the seed fixes)."""
    import dataclasses

    organs = {"solid": 1, "spread_mm": 0.0, "solid_radius_mm": [30, 30]}
    sheet = {"fascia": 1, "fascia_radius_mm": [12, 12], "fascia_opacity": [0.5, 0.5]}
    spec = tiny_spec(tools={"passes_per_min": 0}, motion={"rigid": True}, organs=organs | sheet)
    world, views, _, _ = setup(spec)
    assert [(p.kind, p.under) for p in world.tissue.parts] == [("bed", 0), ("solid", 0), ("fascia", 1)]
    first = world.tissue.parts[2].first_vertex

    def render(world, opacity):
        if opacity is not None:
            opacity = np.where(np.arange(len(world.tissue.vertices_mm)) >= first, opacity, 1.0)
        world = dataclasses.replace(world, tissue=dataclasses.replace(world.tissue, opacity=opacity))
        renderer = MitsubaRenderer(world, views, 4, "llvm_ad_rgb")
        renderer.update(world.state(0))
        return renderer.render(0)[0], renderer

    clear, renderer = render(world, 0.0)
    half, _ = render(world, 0.5)
    opaque, _ = render(world, None)  # no opacity: the sheet's own material alone
    bare_world, _, _, _ = setup(tiny_spec(tools={"passes_per_min": 0}, motion={"rigid": True}, organs=organs))
    assert np.array_equal(bare_world.tissue.vertices_mm, world.tissue.vertices_mm[:first])  # the same bed and organ
    bare_world = dataclasses.replace(bare_world, poses=world.poses)  # the camera aimed 0.8 mm lower: aim it alike
    bare, _ = render(bare_world, None)
    h, w = clear.shape[:2]
    jj, ii = np.meshgrid(np.arange(w), np.arange(h))
    _, _, face, _ = renderer.surface_hits(*renderer.camera_rays(0, np.column_stack([jj.ravel(), ii.ravel()])))
    on_sheet = (face >= world.tissue.parts[2].first_face).reshape(h, w)
    assert on_sheet.sum() > 200
    assert np.allclose(half[on_sheet], (clear[on_sheet] + opaque[on_sheet]) / 2, atol=1e-4)
    # at 0 the organ shows through as it does bare: its texture looked up on the sheet through the organ's own
    # chart (on the bed's planar map instead, which the organ no longer uses, this is 0.043)
    to_bare = np.abs(clear[on_sheet] - bare[on_sheet]).mean()
    assert to_bare < 0.03 * np.abs(opaque[on_sheet] - bare[on_sheet]).mean()
    far = ~cv.dilate(on_sheet.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)  # no sample on the sheet
    assert np.allclose(clear[far], bare[far], rtol=1e-5, atol=1e-6)  # equal but for float rounding


def test_the_plastics_are_made_once_per_kind_and_maps_and_the_blood_film_once(monkeypatch):
    """Each plastic tabulates its rough transmittance when made (about 13 ms of CPU): a scene makes two (wet
    and dry) per kind and maps of its parts, whichever uv shows them (the solid organ's chart, and the bed's
    planar map under the fascia sheet), and one film of blood however many of its parts bleed."""
    import dataclasses

    import mitsuba as mi

    from synthsurg.world.blood import Bleed, BloodMap

    organs = {"solid": 1, "spread_mm": 0.0, "solid_radius_mm": [30, 30], "fascia": 1, "fascia_radius_mm": [12, 12],
              "fascia_opacity": [0.5, 0.5]}
    world, views, _, _ = setup(tiny_spec(tools={"passes_per_min": 0}, motion={"rigid": True}, organs=organs))
    assert [(p.kind, p.under) for p in world.tissue.parts] == [("bed", 0), ("solid", 0), ("fascia", 1)]
    x, y = world.target_mm[:2]
    pool = Bleed(float(x), float(y), -1.0, 1e6, 2.0, 1.0, (1.0, 0.0), 1e9)
    blood = BloodMap((pool,), world.spec.tissue.size_mm, 200, np.zeros((200, 200)))
    world = dataclasses.replace(world, blood=blood)
    made = []

    def plastics(node) -> list:
        if not isinstance(node, dict):
            return []
        own = [node["alpha"]] if node.get("type") == "roughplastic" else []
        return own + [a for child in node.values() for a in plastics(child)]

    load_dict = mi.load_dict
    monkeypatch.setattr(mi, "load_dict", lambda d, *a, **k: made.extend(plastics(d)) or load_dict(d, *a, **k))
    MitsubaRenderer(world, views, 1, "llvm_ad_rgb")
    bed, solid, fascia = world.spec.tissue.roughness, (0.02, 0.12), (0.06, 0.25)
    want = [float(np.clip(r / world.gloss, 0.01, 1.0)) for r in bed + solid + fascia] + [0.04]
    assert sorted(made) == pytest.approx(sorted(want))


def test_a_renderer_is_freed_when_its_last_reference_goes(organ_scene):
    """No reference cycle holds a renderer (and its scene's textures and meshes) until the garbage collector
    runs: a process rendering video after video would otherwise keep several scenes alive (it kept about
    100 MB more over 9 videos while the materials were built by recursive closures)."""
    import gc
    import weakref

    world, views, _, _ = organ_scene
    renderer = MitsubaRenderer(world, views, 1, "llvm_ad_rgb")
    gone = weakref.ref(renderer)
    gc.disable()
    try:
        del renderer
        assert gone() is None
    finally:
        gc.enable()


def test_the_keypoint_chooser_reads_the_texel_that_mitsuba_shows():
    """truth.labels.texel_values (which texture contrast a candidate keypoint has) against Mitsuba's own bitmap
    look-up at the same uv (nearest texel, repeating): a flipped row would read another texel."""
    from synthsurg.render.mitsuba_env import import_mitsuba
    from synthsurg.truth.labels import texel_values

    mi = import_mitsuba("llvm_ad_rgb")
    image = np.random.default_rng(0).random((6, 10)).astype(np.float32)
    tex = mi.load_dict({"type": "bitmap", "bitmap": mi.Bitmap(image[..., None]), "raw": True,
                        "filter_type": "nearest"})
    uv = np.random.default_rng(1).uniform(-1.5, 2.5, (200, 2))
    si = mi.SurfaceInteraction3f()
    si.uv = mi.Point2f(uv[:, 0], uv[:, 1])
    assert np.array(tex.eval_1(si)) == pytest.approx(texel_values(image, uv))


def test_frames_do_not_depend_on_drjit_threads():
    """Every frame of a moving scene with organs and tools, rendered on one drjit thread and again on eight (more
    than the cores: their timing then varies most), at 2 spp: the same bytes. (Mitsuba's own normals, summed
    with atomic adds across threads, vary in their last bits.)"""
    import drjit as dr

    spec = tiny_spec(tissue={"grid": 160}, organs=ORGANS, video={"n_frames": 5})
    world, views, _, _ = setup(spec)
    renderer = MitsubaRenderer(world, views, 2, "llvm_ad_rgb")
    threads = dr.thread_count()
    frames = {}
    try:
        for n in (1, 8, 8):
            dr.set_thread_count(n)
            out = []
            for f in range(world.n_frames):
                renderer.update(world.state(f))
                out.append(np.concatenate(renderer.render(f), axis=1))
            frames.setdefault(n, []).append(np.stack(out))
    finally:
        dr.set_thread_count(threads)
    assert frames[1][0].mean() > 0.02
    assert all(np.array_equal(frames[1][0], x) for x in frames[8])
