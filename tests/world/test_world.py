"""World pieces with answers derived by hand."""

import cv2 as cv
import numpy as np
import pytest

from synthsurg.spec import RigSpec, TissueSpec, VideoSpec
from synthsurg.world.camera_path import look_at
from synthsurg.world.deform import HEART_CORE_MM, DeformParams, deform, shift_bound_mm
from synthsurg.world.rig import ideal_view, make_rig
from synthsurg.world.tissue import grid_faces, lobe_mm, make_tissue


def params(**kw):
    base = dict(breathing_hz=0.25, breathing_mm=3.0, breathing_phase=0.0, breathing_slide_mm=(0.0, 0.0),
                heartbeat_hz=1.0, heartbeat_mm=0.0, heartbeat_lateral_mm=0.0, heartbeat_phase=0.0,
                heart_centre_mm=(0.0, 0.0), heart_radius_mm=10.0, push_radius_mm=5.0, rigid=False)
    base.update(kw)
    return DeformParams(**base)


def test_breathing_peaks_a_quarter_period_in_and_push_dents():
    rest = np.array([[0.0, 0.0, 1.0], [10.0, 0.0, 2.0]])
    up = deform(rest, 1.0, params())  # sin(2 pi 0.25 1) = 1
    assert up[0, 2] == pytest.approx(4.0) and up[1, 2] == pytest.approx(5.0)
    assert deform(rest, 2.0, params())[:, 2] == pytest.approx([1.0, 2.0])  # half a period: back at rest
    pushed = deform(rest, 0.0, params(breathing_mm=0.0), contacts=[(0.0, 0.0, 2.0)])
    assert pushed[0, 2] == pytest.approx(-1.0)  # full depth under the tip
    assert pushed[1, 2] == pytest.approx(2.0 - 2.0 * np.exp(-100 / 50))  # Gaussian falloff, sigma 5 mm
    # the tip presses where the tissue is now: at full breath the point at rest (0, 0) has slid to (1, 0)
    slid_push = deform(rest, 1.0, params(breathing_mm=0.0, breathing_slide_mm=(1.0, 0.0)), contacts=[(1.0, 0.0, 2.0)])
    assert slid_push[0] == pytest.approx([1.0, 0.0, -1.0])
    assert np.array_equal(deform(rest, 1.0, params(rigid=True)), rest)
    slid = deform(rest, 1.0, params(breathing_slide_mm=(1.0, -2.0)))
    assert np.allclose(slid[:, :2], [[1.0, -2.0], [11.0, -2.0]])  # the whole organ slides at full breath


def test_systole_contracts_towards_the_heart_and_twists():
    rest = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])  # the heart's centre, and a point R = 10 mm away
    # the raised-cosine wave is 1 half a period in (t = 0.5 s at 1 Hz)
    out = deform(rest, 0.5, params(breathing_mm=0.0, heartbeat_mm=2.0, heartbeat_lateral_mm=1.0))
    g = np.exp(-0.5)  # the Gaussian at r = R
    c = 10 / np.hypot(10, HEART_CORE_MM)  # 1 / sqrt(2): 10 mm out, as far out as the core
    assert out[0] == pytest.approx([0.0, 0.0, 2.0])  # the centre only bulges
    assert out[1] == pytest.approx([10.0 - g * c, 0.5 * g * c, 2.0 * g])  # in by g c mm, twisted by half, bulged by 2 g
    far = deform(np.array([[40.0, 0.0, 0.0]]), 0.5, params(breathing_mm=0.0, heartbeat_lateral_mm=1.0,
                                                            heart_radius_mm=1e6))
    assert far[0, 0] == pytest.approx(40.0 - 40 / np.hypot(40, HEART_CORE_MM))  # far out: in by nearly the full 1 mm
    assert np.allclose(deform(rest, 1.0, params(breathing_mm=0.0, heartbeat_mm=2.0, heartbeat_lateral_mm=1.0)), rest)
    quarter = deform(rest, 0.25, params(breathing_mm=0.0, heartbeat_mm=2.0, heartbeat_lateral_mm=1.0))
    assert quarter[0, 2] == pytest.approx(1.0)  # a quarter period in: half contracted


def test_the_shift_bound_is_reached_by_breathing_and_holds_under_a_beat_and_dents():
    """Breathing alone moves every point by b (3, 4, 2) mm (slide and rise, b = sin(...) in [-1, 1]), so its
    bound sqrt(29) mm is reached at full breath, and a dent alone its depth under the tip. With a beat pulling
    in and twisting besides, and a tip pressing, no point at any time moves further than the bound; rigid
    tissue does not move."""
    breath = params(breathing_mm=2.0, breathing_slide_mm=(3.0, 4.0))
    assert shift_bound_mm(breath) == pytest.approx(np.sqrt(29))
    rest = np.array([[0.0, 0.0, 0.0], [25.0, -8.0, 3.0]])
    assert np.linalg.norm(deform(rest, 1.0, breath) - rest, axis=1) == pytest.approx([np.sqrt(29)] * 2)
    beat = params(breathing_mm=1.0, breathing_slide_mm=(0.5, -1.0), heartbeat_mm=0.8, heartbeat_lateral_mm=3.0,
                  heart_radius_mm=30.0)
    rng = np.random.default_rng(0)
    rest = rng.uniform(-60, 60, (4000, 3))
    tip = [(5.0, -3.0, 1.5)]
    most = max(np.linalg.norm(deform(rest, t, beat, tip) - rest, axis=1).max() for t in np.linspace(0, 4, 97))
    assert 0.5 * shift_bound_mm(beat, 1.5) < most <= shift_bound_mm(beat, 1.5)
    dent = deform(np.array([[5.0, -3.0, 0.0]]), 0.0, params(breathing_mm=0.0), tip)  # under the tip: its depth
    assert shift_bound_mm(params(breathing_mm=0.0), 1.5) == 1.5 and dent[0] == pytest.approx([5.0, -3.0, -1.5])
    assert shift_bound_mm(params(rigid=True), 2.0) == 0.0


def test_grid_faces_are_wound_towards_the_camera():
    n = 4
    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    v = np.stack([x.ravel(), y.ravel(), np.zeros(n * n)], 1)
    f = grid_faces(n)
    normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert len(f) == 2 * (n - 1) ** 2 and np.all(normals[:, 2] > 0) and np.allclose(normals[:, :2], 0)


def test_a_lobe_is_a_half_ellipse_across_a_bent_line_with_rounded_ends():
    # along y (90 deg) through (10, 5): 20 mm straight, 4 mm half width, 3 mm high
    x = np.array([10.0, 12.0, 10.0, 14.5, 10.0])
    y = np.array([5.0, 5.0, 17.0, 5.0, 19.5])
    h = lobe_mm(x, y, (10.0, 5.0), np.pi / 2, 0.0, 20.0, 4.0, 3.0)
    # centre; 2 mm across (e = 1/2); 2 mm past the straight part's end; beyond the flank; beyond the end
    assert h == pytest.approx([3.0, 3.0 * np.sqrt(0.75), 3.0 * np.sqrt(0.75), 0.0, 0.0])
    # bent by 0.1 / mm along x: the ridge follows y = 0.05 x^2
    bent = lobe_mm(np.array([4.0, 4.0]), np.array([0.8, 0.0]), (0.0, 0.0), 0.0, 0.1, 20.0, 4.0, 3.0)
    assert bent == pytest.approx([3.0, 3.0 * np.sqrt(1 - 0.8 ** 2 / 16)])


def test_lobes_stand_on_the_surface():
    flat = dict(dome_mm=(0.0, 0.0), bumps=0, grid=101, size_mm=100.0, lobe_height_mm=(5.0, 5.0),
                lobe_radius_mm=(10.0, 10.0))
    z = make_tissue(TissueSpec(**flat, lobes=3), np.random.default_rng(0)).vertices_mm[:, 2]
    assert z.min() == 0.0 and 4.9 < z.max() <= 5.0  # no lobe adds to another: the highest is one lobe's top
    assert np.array_equal(make_tissue(TissueSpec(**flat), np.random.default_rng(0)).vertices_mm[:, 2], np.zeros(101 ** 2))


def test_look_at_puts_the_target_on_the_optical_axis():
    pose = look_at(np.array([10.0, 5.0, 60.0]), np.array([0.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    cam = np.linalg.inv(pose)
    p = cam[:3, :3] @ np.zeros(3) + cam[:3, 3]
    assert p[:2] == pytest.approx([0, 0], abs=1e-12) and p[2] == pytest.approx(np.linalg.norm([10, 5, 60]))
    assert np.allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3)) and np.linalg.det(pose[:3, :3]) == pytest.approx(1)


def test_rectified_rig_and_distorted_rig():
    video = VideoSpec(width_px=160, height_px=128)
    rig = make_rig(RigSpec(rectified=True, baseline_mm=(5.0, 5.0), hfov_deg=(90.0, 90.0)), video,
                   np.random.default_rng(0))
    assert rig.k_left[0, 0] == pytest.approx(80.0)  # W / 2 / tan(45 deg)
    assert rig.t_mm.tolist() == [-5.0, 0.0, 0.0] and not np.any(rig.d_left) and not np.any(rig.d_right)
    d = make_rig(RigSpec(), video, np.random.default_rng(0))
    assert 4.0 <= np.linalg.norm(d.t_mm) <= 6.0 * 1.001 and np.any(d.d_left)
    view = ideal_view(d.k_left, d.d_left, 160, 128)
    # each raw pixel samples the ideal pixel of its own ray: distorting that ray lands back on the pixel
    jj, ii = np.meshgrid(np.arange(0, 160, 7.0), np.arange(0, 128, 7.0))
    ideal = np.stack([view.map_x[ii.astype(int), jj.astype(int)], view.map_y[ii.astype(int), jj.astype(int)]], -1)
    rays = np.column_stack([(ideal.reshape(-1, 2) - view.k_render[:2, 2]) / view.k_render[0, 0],
                            np.ones(ideal.size // 2)])
    back, _ = cv.projectPoints(rays, np.zeros(3), np.zeros(3), d.k_left, d.d_left)
    assert np.abs(back.reshape(-1, 2) - np.stack([jj.ravel(), ii.ravel()], 1)).max() < 1e-3
    assert view.map_x.min() >= 0 and view.map_x.max() <= 159  # every raw pixel's ray was rendered


def test_pose_between_frames_is_interpolated():
    from synthsurg.spec import spec_from_dict
    from synthsurg.world.timeline import build_world

    w = build_world(spec_from_dict({"video": {"n_frames": 5, "width_px": 64, "height_px": 48},
                                    "tissue": {"grid": 16, "texture_px": 64}}), 0, 0)
    assert np.array_equal(w.pose_at(2, 0.0), w.poses[2])
    mid = w.pose_at(2, 0.5)
    assert mid[:3, 3] == pytest.approx((w.poses[2][:3, 3] + w.poses[3][:3, 3]) / 2)
    assert np.allclose(mid[:3, :3] @ mid[:3, :3].T, np.eye(3))
    assert w.state(2, 0.5).t_s == pytest.approx(2.5 / 25)


def test_graspers_have_a_black_shaft_and_steel_jaws_that_open():
    from synthsurg.world.tools import CLEVIS_MM, CLIP, JAW, KINDS, PROBE, SHAFT, SHAFT_MM, tool_mesh

    g = tool_mesh("grasper", 2.5)
    assert len(g.part) == len(g.vertices_mm) and set(g.part) == {SHAFT, JAW}
    assert g.vertices_mm[g.part == JAW, 2].max() == pytest.approx(11.0 + CLEVIS_MM)  # 11 mm jaws and the clevis
    assert g.vertices_mm[g.part == SHAFT, 2].max() == pytest.approx(SHAFT_MM + 11.0 + CLEVIS_MM)
    assert g.vertices_mm[:, 2].min() == pytest.approx(0.0)  # the tip at the origin
    # each jaw turns about the hinge (x axis at z = 11): open by 30 degrees, a tip point (y0, 0) moves to
    # (y0 cos 30 + 11 sin 30 * side, 11 - 11 cos 30 + y0 sin 30 * side) -- check it on the jaws' tip vertices
    opened = g.opened(30.0)
    for side in (1, -1):
        tip = (g.jaw == side) & (g.vertices_mm[:, 2] < 1e-9)
        y0 = g.vertices_mm[tip, 1]
        a = np.radians(30.0) * side
        assert np.allclose(opened[tip, 1], np.cos(a) * y0 + np.sin(a) * 11.0)
        assert np.allclose(opened[tip, 2], 11.0 - np.cos(a) * 11.0 + np.sin(a) * y0)
    assert np.array_equal(opened[g.jaw == 0], g.vertices_mm[g.jaw == 0])  # clevis and shaft stay
    assert np.array_equal(g.opened(0.0), g.vertices_mm)
    p = tool_mesh("probe", 4.0)
    assert np.all(p.part[p.vertices_mm[:, 2] > 8.5] == SHAFT)  # the 8 mm block is grey plastic
    assert np.all(p.part[p.vertices_mm[:, 2] < 5.5] == PROBE)
    assert CLIP in tool_mesh("clip_applier", 2.5).part
    for kind in KINDS:  # every kind's tip at the origin, its shaft up +z
        m = tool_mesh(kind, 2.5)
        assert m.vertices_mm[:, 2].min() == pytest.approx(0.0, abs=1e-9) and m.vertices_mm[:, 2].max() > SHAFT_MM


def test_jaws_open_and_close_during_a_pass():
    from synthsurg.world.tools import ToolPass

    tp = ToolPass("grasper", 2.0, 4.0, (0.0, 0.0, 5.0), (10.0, 0.0, 5.0), (0.0, 0.0, 1.0), 0.0, 0.0, 0.5)
    assert tp.jaw_deg(2.0) == 0.0 and tp.jaw_deg(3.0) == pytest.approx(30.0) and tp.jaw_deg(4.0) == pytest.approx(0.0)
    assert ToolPass("hook", 2.0, 4.0, (0.0, 0.0, 5.0), (10.0, 0.0, 5.0), (0.0, 0.0, 1.0), 0.0).jaw_deg(3.0) == 0.0


def test_tool_passes_follow_the_rate_one_per_slot():
    from synthsurg.spec import ToolsSpec
    from synthsurg.world.tools import sample_passes

    def passes(rate, duration_s):
        return sample_passes(ToolsSpec(passes_per_min=(rate, rate), pass_s=(2.0, 2.0)), duration_s, np.zeros(3), 50.0,
                             np.random.default_rng(0))

    p = passes(6.0, 30.0)  # 6 per minute over 30 s: 3 passes, one in each 10 s slot
    assert len(p) == 3 and all(10 * i <= q.start_s <= 10 * i + 8 for i, q in enumerate(p))
    assert len(passes(6.0, 4.0)) == 1 and passes(0.0, 60.0) == []  # a short video still gets one; rate 0: none


def test_a_dwelling_tool_stops_mid_pass_and_presses_throughout():
    from synthsurg.world.tools import ToolPass

    # 4 s of travel from x = -40 to 40 mm at 20 mm/s, stopped 2 s at x = 0 after the first 2 s
    tp = ToolPass("grasper", 10.0, 6.0, (-40.0, 0.0, 5.0), (40.0, 0.0, 5.0), (0.0, 0.0, 1.0), 2.0, 2.0)
    flat = lambda x, y: 0.0  # noqa: E731
    assert tp.tip(11.0, flat)[0] == pytest.approx(-20.0)  # travelling
    assert tp.tip(15.0, flat)[0] == pytest.approx(20.0)  # travelling again, 2 s later than without the dwell
    during = np.array([tp.tip(t, flat) for t in np.linspace(12.0, 14.0, 41)])
    assert np.abs(during[:, 0]).max() <= ToolPass.SWAY_MM and np.ptp(during[:, 0]) > 1.0  # sways around x = 0
    assert np.allclose(during[:, 1:], [0.0, -2.0])  # pressed 2 mm below the surface (z = 0) all along
    assert np.allclose(tp.tip(12.0 + 1e-6, flat), tp.tip(12.0, flat), atol=1e-4)  # no jump into the dwell
    assert np.allclose(tp.tip(14.0 + 1e-6, flat), tp.tip(14.0 - 1e-6, flat), atol=1e-4)  # nor out of it
    assert tp.active(15.9) and not tp.active(16.1)
    # without touching, over an 8 mm lobe at -30 < x < -10 the tip (5 mm over the target) rides 0.5 mm over it
    over = ToolPass("grasper", 10.0, 4.0, (-40.0, 0.0, 5.0), (40.0, 0.0, 5.0), (0.0, 0.0, 1.0), 0.0)
    lobe = lambda x, y: 8.0 if -30 < x < -10 else 0.0  # noqa: E731
    assert over.tip(11.0, lobe) == pytest.approx([-20.0, 0.0, 8.5])
    assert over.tip(10.4, lobe) == pytest.approx([-32.0, 0.0, 5.0])  # before it: on its path


def test_robotic_camera_target_stays_within_its_wander_radius():
    from synthsurg.spec import CameraSpec
    from synthsurg.world.camera_path import camera_views

    spec = CameraSpec(path="robotic", move_mm=(30.0, 40.0), wander_mm=10.0, move_s=(0.5, 1.0), hold_s=(0.1, 0.5))
    views = camera_views(spec, np.arange(0, 60, 0.04), np.random.default_rng(0))
    r = np.hypot(views[:, 0], views[:, 1])
    assert r.max() <= 10.0 + 1e-9 and np.ptp(views[:, 0]) > 10.0  # moves across the disc, never out of it


def test_a_robotic_camera_keeps_its_distance_to_the_patch_not_to_the_organ_under_its_target():
    from synthsurg.spec import CameraSpec
    from synthsurg.world.camera_path import camera_poses, camera_views

    spec = CameraSpec(path="robotic", move_mm=(30.0, 40.0), wander_mm=10.0, move_s=(0.5, 1.0), hold_s=(0.1, 0.5),
                      distance_mm=(60.0, 80.0), zoom_mm=(-5.0, 5.0))  # the lens stays well over the step
    times = np.arange(0, 20, 0.04)
    views = camera_views(spec, times, np.random.default_rng(0))

    def organ_step(x, y):  # the bed at 1 mm, an organ 20 mm tall beyond x = 4 mm
        return np.where(np.asarray(x) > 4.0, 20.0, 1.0)

    poses = camera_poses(spec, times, np.random.default_rng(0), organ_step)
    eye, forward = poses[:, :3, 3], poses[:, :3, 2]
    aim = eye + views[:, 2:3] * forward  # the point the optical axis reaches at the view's distance
    assert (views[:, 0] > 4.0).any() and (views[:, 0] < 4.0).any()  # the target crosses the step
    assert np.allclose(aim, np.column_stack([views[:, 0], views[:, 1], np.ones(len(times))]))


def test_a_robotic_lens_keeps_its_clearance_over_a_pile_under_it_and_a_hand_follows_the_tissue():
    from synthsurg.world.camera_path import CLEARANCE_MM, aim_heights_mm, pose_from_view

    def pile(x, y):  # the bed at 1 mm, a pile of loops 60 mm tall beyond y = 4 mm
        return np.where(np.asarray(y) > 4.0, 60.0, 1.0)

    views = np.array([[0.0, 0.0, 50.0, 0.0, 0.0, 0.0],  # over the bed: aims at the middle's height
                      [0.0, 10.0, 50.0, 0.0, 0.0, 0.0],  # straight over the pile: lens 15 mm above it
                      [0.0, 0.0, 20.0, 30.0, 90.0, 0.0],  # target on the bed, lens 10 mm out (+y) over the pile
                      [0.0, 0.0, 20.0, 30.0, 270.0, 0.0]])  # lens 10 mm out the other way: over the bed
    assert CLEARANCE_MM == 15.0
    high = 60 + 15 - 20 * np.cos(np.radians(30))
    assert aim_heights_mm(views, pile, "robotic") == pytest.approx([1.0, 60 + 15 - 50, high, 1.0])
    assert aim_heights_mm(views, pile, "static") == pytest.approx([1.0, 60.0, 1.0, 1.0])  # the height under the target
    lens = pose_from_view(views[2], high)[:3, 3]
    assert lens == pytest.approx([0.0, 10.0, 75.0])  # 15 mm over the pile under it


def test_a_hand_lifts_the_scope_smoothly_and_ahead_of_what_it_must_clear():
    from synthsurg.world.camera_path import smooth_rise

    heights = np.array([0.0, 0, 0, 0, 10, 0, 0, 0, 0])
    # the largest within 2 frames: 0 0 10 10 10 10 10 0 0; then the mean over 1 frame either side
    want = np.array([0, 10 / 3, 20 / 3, 10, 10, 10, 20 / 3, 10 / 3, 0])
    assert smooth_rise(heights, 2) == pytest.approx(want)
    assert np.all(smooth_rise(heights, 2) >= heights)


def test_a_handheld_camera_drifting_over_an_organ_step_follows_half_of_it_without_jumping():
    from synthsurg.spec import CameraSpec
    from synthsurg.world.camera_path import HAND_GAIN, camera_poses, camera_views

    spec = CameraSpec(path="handheld", drift_mm=12.0, distance_mm=(60.0, 60.0), tremor_deg=0.0)
    times = np.arange(0, 30, 0.04)
    views = camera_views(spec, times, np.random.default_rng(0))

    def organ_step(x, y):  # the bed at 1 mm, an organ 20 mm tall beyond x = 4 mm
        return np.where(np.asarray(x) > 4.0, 20.0, 1.0)

    poses = camera_poses(spec, times, np.random.default_rng(0), organ_step)
    eye = poses[:, :3, 3]
    flat = camera_poses(spec, times, np.random.default_rng(0), lambda x, y: np.ones(np.shape(x)))[:, :3, 3]
    under = organ_step(views[:, 0], views[:, 1])
    assert under[0] == 1.0 and np.abs(np.diff(under)).max() == 19.0  # starts on the bed; then jumps 19 mm
    # the same drift over flat tissue at the bed's height: the eyes differ by half the smoothed height over
    # the bed; a mean over 13 frames (6 either side: 0.25 s at 25 Hz) of heights of 1 or 20 mm moves at most
    # 19/13 a frame, and the hand follows half of that
    assert HAND_GAIN == 0.5
    lift = eye[:, 2] - flat[:, 2]
    assert np.allclose(eye[:, :2], flat[:, :2]) and lift.min() == 0.0 and lift.max() == pytest.approx(9.5)
    assert np.abs(np.diff(lift)).max() <= 9.5 / 13 + 1e-9


def test_a_hand_rises_over_a_pile_under_its_lens_beyond_what_it_would_follow():
    from synthsurg.world.camera_path import aim_heights_mm

    def pile(x, y):  # the bed at 1 mm, a pile of loops 60 mm tall beyond y = 4 mm
        return np.where(np.asarray(y) > 4.0, 60.0, 1.0)

    views = np.array([[0.0, y, 30.0, 0.0, 0.0, 0.0] for y in (0, 0, 10, 10, 10)])  # straight down from 30 mm
    # the height under the target 1 1 60 60 60, the largest within a frame 1 60 60 60 60, half its rise
    # followed: 1 30.5 30.5 30.5 30.5; but the lens must stay 15 mm over the pile: aim 60 + 15 - 30 = 45
    assert aim_heights_mm(views, pile, "handheld", 1) == pytest.approx([1.0, 45.0, 45.0, 45.0, 45.0])
    views[:, 2] = 50.0  # from 50 mm away, half the rise keeps the lens 30.5 + 50 - 60 = 20.5 mm over the pile
    assert aim_heights_mm(views, pile, "handheld", 1) == pytest.approx([1.0, 30.5, 30.5, 30.5, 30.5])


def test_a_needle_driver_pass_brings_its_needle_and_thread_through_a_stitch():
    from synthsurg.spec import ToolsSpec
    from synthsurg.world.tools import BITE_MM, PULL, STITCH_DEPTH_MM, STITCH_RINGS, SUTURE, TAIL_MM, TAIL_RINGS, \
        THREAD, THREAD_MM, needle_line_mm, rotation_to, sample_passes, suture_vertices, tool_mesh

    passes = sample_passes(ToolsSpec(kind="needle_driver", passes_per_min=(6.0, 6.0)), 10.0, np.zeros(3), 60.0,
                           np.random.default_rng(0))
    assert [p.kind for p in passes] == ["needle_driver", SUTURE]
    driver, suture = passes
    assert suture.start_s == driver.start_s and suture.entry_mm == driver.entry_mm
    a, b = np.array(suture.anchor_mm[:2]), np.array(suture.stitch_mm[:2])
    assert np.linalg.norm(b - a) == pytest.approx(BITE_MM)
    mesh = tool_mesh(SUTURE, 2.5)

    def flat(x, y):
        return np.zeros(np.shape(x))

    def thread_at(t):
        tip = driver.tip(t, flat)
        v = suture_vertices(tip, rotation_to(np.array(driver.axis)), suture, t, flat)
        assert v.shape == mesh.vertices_mm.shape  # the topology is fixed; only vertices move
        return tip, v[mesh.part == THREAD].reshape(-1, 6, 3).mean(axis=1)  # ring centres along the thread

    tip, thread = thread_at(driver.start_s + driver.duration_s / 2)
    needle_tail = needle_line_mm()[-1] @ rotation_to(np.array(driver.axis)).T + tip
    assert np.allclose(thread[0], needle_tail, atol=1e-6)
    enter = len(thread) - STITCH_RINGS - TAIL_RINGS - 1  # the ring where it goes into the (flat) tissue
    free, through, loose = thread[:enter], thread[enter + 1:enter + 1 + STITCH_RINGS], thread[enter + 1 + STITCH_RINGS:]
    assert free[:, 2].min() >= THREAD_MM  # from the needle it lies over the tissue
    assert thread[enter] == pytest.approx([*a, 0.0], abs=1e-9) and loose[0] == pytest.approx([*b, 0.0], abs=1e-9)
    s = np.arange(1, STITCH_RINGS + 1) / (STITCH_RINGS + 1)
    assert through[:, 2] == pytest.approx(-STITCH_DEPTH_MM * np.sin(np.pi * s))  # through the tissue, under it
    assert loose[1:, 2] == pytest.approx(THREAD_MM + 0.3)  # the loose end lies on the tissue beyond the exit
    away = (b - a) / BITE_MM
    for t, pulled in ((driver.start_s, 0.0), (driver.start_s + driver.duration_s / 2, 0.5),
                      (driver.start_s + driver.duration_s, 1.0)):
        loose = thread_at(t)[1][-TAIL_RINGS:]
        assert loose[-1, :2] == pytest.approx(b + away * TAIL_MM * (1 - PULL * pulled))  # drawn in by the pull


def test_a_gauze_swab_hangs_from_the_pinch_and_lies_flat_once_laid():
    from synthsurg.spec import ToolsSpec
    from synthsurg.world.tools import GAUZE, GAUZE_LIFT_MM, GAUZE_MM, gauze_vertices, sample_passes, tool_mesh

    mesh = tool_mesh(GAUZE, 2.5)

    def flat(x, y):
        return 0.0

    laid = gauze_vertices(mesh, np.array([5.0, -3.0, GAUZE_LIFT_MM]), 0.0, flat)
    assert np.allclose(laid[:, 2], GAUZE_LIFT_MM) and np.allclose(laid[:, :2], mesh.vertices_mm[:, :2] + [5.0, -3.0])
    turned = gauze_vertices(mesh, np.array([0.0, 0.0, GAUZE_LIFT_MM]), np.pi / 2, flat)
    assert np.allclose(np.sort(np.ptp(turned[:, :2], axis=0)), [GAUZE_MM, GAUZE_MM])  # a quarter turn: the same square
    h = 6.0  # pinched 6 mm over the tissue: the cloth within 6 mm of the pinch hangs below it, the rest lies flat
    hung = gauze_vertices(mesh, np.array([0.0, 0.0, h + GAUZE_LIFT_MM]), 0.0, flat)
    r = np.linalg.norm(mesh.vertices_mm[:, :2], axis=1)
    assert np.allclose(hung[r > h, 2], GAUZE_LIFT_MM)
    assert np.allclose(hung[r <= h, 2], h + GAUZE_LIFT_MM - r[r <= h])  # straight down from the pinch
    assert np.allclose(np.linalg.norm(hung[:, :2], axis=1), np.where(r <= h, 0.25 * r, 0.25 * h + r - h))
    passes = sample_passes(ToolsSpec(kind="grasper", gauze=1.0, passes_per_min=(6.0, 6.0), touch_fraction=0.0), 10.0,
                           np.zeros(3), 60.0, np.random.default_rng(0))
    assert [p.kind for p in passes] == ["grasper", GAUZE] and passes[0].touch_mm > 0  # it goes down to lay the swab


def test_a_laid_swab_spans_a_shoulder_between_two_of_its_vertices():
    """A 2 mm knob of tissue under the middle of one edge (its vertices 1.2 mm apart, both on flat tissue):
    those two vertices rise 2 mm so that the edge clears it by the lift; every other vertex stays down."""
    from synthsurg.world.tools import GAUZE, GAUZE_GRID, GAUZE_LIFT_MM, gauze_vertices, tool_mesh

    mesh = tool_mesh(GAUZE, 2.5)  # vertex (i, j) at (-12 + 1.2 j, -12 + 1.2 i): (10, 10) at the origin

    def knob(x, y):
        return np.where(np.hypot(np.asarray(x) - 0.6, y) < 0.3, 2.0, 0.0)

    laid = gauze_vertices(mesh, np.array([0.0, 0.0, GAUZE_LIFT_MM]), 0.0, knob)
    raised = np.zeros(GAUZE_GRID * GAUZE_GRID, bool)
    raised[[10 * GAUZE_GRID + 10, 10 * GAUZE_GRID + 11]] = True
    assert np.allclose(laid[raised, 2], GAUZE_LIFT_MM + 2.0) and np.allclose(laid[~raised, 2], GAUZE_LIFT_MM)


def test_a_swab_is_laid_on_the_nearest_source_still_bleeding_then():
    import dataclasses

    from synthsurg.world.blood import Bleed
    from synthsurg.world.tools import GAUZE, ToolPass, swabs_to_bleeding

    # a grasper carrying a swab over x from -10 to 10 at y = 0 (its pinch comes down at the origin, at 1 s),
    # then a hook; two sources bleed at 1 s: (5, 3) and, farther, (20, 0); (1, 1) starts only at 1.5 s
    grasper = ToolPass("grasper", 0.0, 2.0, (-10.0, 0.0, 5.0), (10.0, 0.0, 5.0), (0.0, 0.0, 1.0), 0.05, 1.0)
    passes = [grasper, dataclasses.replace(grasper, kind=GAUZE), dataclasses.replace(grasper, kind="hook")]

    def bleed(x, y, start_s):
        return Bleed(x, y, start_s, 10.0, 3.0, 1.0, (1.0, 0.0), 50.0)

    moved = swabs_to_bleeding(passes, (bleed(20.0, 0.0, 0.0), bleed(5.0, 3.0, 0.5), bleed(1.0, 1.0, 1.5)))
    for tp in moved[:2]:
        assert tp.entry_mm == pytest.approx((-5.0, 3.0, 5.0)) and tp.exit_mm == pytest.approx((15.0, 3.0, 5.0))
    assert moved[2] == passes[2]
    assert swabs_to_bleeding(passes, (bleed(1.0, 1.0, 1.5),)) == passes  # nothing bleeds yet at 1 s
    alone = swabs_to_bleeding(passes[1:], (bleed(5.0, 3.0, 0.5),))  # no carrier before it: only the swab moves
    assert alone[0].entry_mm == pytest.approx((-5.0, 3.0, 5.0)) and alone[1] == passes[2]
