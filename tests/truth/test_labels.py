"""Difficulty post-processing on hand-made label sequences; occlusion reasons and where keypoints are drawn."""

from synthsurg.format.gt_exact import KeypointFrame
from synthsurg.truth.labels import mark_difficult, short_gaps


def frame(code: str) -> KeypointFrame:
    """'.' labelled, 'd' difficult, 'x' not visible."""
    box = None if code == "x" else (0, 0, 4, 4)
    return KeypointFrame((1.0, 1.0), (0.0, 1.0), (0.0, 0.0, 50.0), code != "x", code == "d", "" if code == "." else "motion",
                         box, box)


def test_short_gaps_are_the_labelled_runs_between_unlabelled_frames():
    frames = [frame(c) for c in "..d.d..dx...d...."]
    #                            0123456789...
    assert short_gaps(frames, 2) == [3, 5, 6]  # not the leading run (0-1), the 3-run (9-11) or the tail
    assert short_gaps(frames, 3) == [3, 5, 6, 9, 10, 11]
    assert short_gaps(frames, 0) == []


def test_mark_difficult_adds_the_reason_to_visible_frames_only():
    seen, hard, hidden = frame("."), frame("d"), frame("x")
    out = mark_difficult([seen, hard, hidden, seen], [True, True, True, False], "span")
    assert out[0].difficult and out[0].reasons == "span" and out[1].reasons == "motion+span"
    assert out[2] == hidden and out[3] == seen


def test_occlusion_reasons_name_what_occludes_and_map_to_event_types():
    """A fake ray cast that blocks every ray with one surface code: the reason names that code's occluder
    class (tissue, an instrument, or a needle/thread, event n_o)."""
    import numpy as np

    from synthsurg.format.rectify import stereo_rectify
    from synthsurg.spec import TruthSpec
    from synthsurg.truth.events import frame_types
    from synthsurg.truth.keypoints import MaterialPoint
    from synthsurg.truth.labels import label_frame
    from synthsurg.world.timeline import build_world
    from tests.conftest import tiny_spec

    world = build_world(tiny_spec(tools={"passes_per_min": 0}), 0, 0)
    rig, state = world.rig, world.state(0)
    rect = stereo_rectify(rig.calibration(), rig.width_px, rig.height_px)
    centre = int(np.argmin(np.linalg.norm(state.tissue_mm[world.tissue.faces[:, 0]] - world.target_mm, axis=1)))
    point = [MaterialPoint(centre, (1 / 3, 1 / 3, 1 / 3))]

    def blocked_by(code):
        return lambda o, d: (np.full(len(o), 1.0), np.full(len(o), code))

    def reasons(code, occluders):
        return label_frame(state, point, world.tissue.faces, rect, rig.width_px, rig.height_px, TruthSpec(),
                           blocked_by(code), None, occluders)[0].reasons

    assert reasons(3, ("tool", "suture", "gauze")) == "occluded_gauze"
    assert frame_types("hidden_gauze", False) == {"g_o"}
    assert reasons(0, ("tool", "suture")) == "occluded_tissue"
    assert reasons(1, ("tool", "suture")) == "occluded_tool"
    assert reasons(2, ("tool", "suture")) == "occluded_suture"
    assert reasons(1, ()) == "occluded_tool"  # unnamed tools are instruments
    assert frame_types("occluded_suture", False) == {"n_o"} and frame_types("hidden_suture", True) == {"n_o", "d"}
    clear = label_frame(state, point, world.tissue.faces, rect, rig.width_px, rig.height_px, TruthSpec(),
                        lambda o, d: (np.full(len(o), np.inf), np.full(len(o), -1)), None, ("tool", "suture"))[0]
    assert clear.visible and "occluded" not in clear.reasons


def test_keypoints_come_from_the_middle_of_the_view_unless_anywhere():
    """choose_keypoints draws from faces whose centre projects within 0.2 width and 0.25 height of the
    view's middle; with central=False from anywhere in the view (a redraw's last resort)."""
    import numpy as np

    from synthsurg.format.rectify import stereo_rectify
    from synthsurg.spec import TruthSpec
    from synthsurg.truth.keypoints import to_rectified
    from synthsurg.truth.labels import KeypointSearch, LabelContext, TissueSurface, choose_keypoints
    from synthsurg.world.timeline import build_world
    from tests.conftest import tiny_spec

    world = build_world(tiny_spec(tools={"passes_per_min": 0}), 0, 0)
    rig, state, faces = world.rig, world.state(0), world.tissue.faces
    rect = stereo_rectify(rig.calibration(), rig.width_px, rig.height_px)
    w, h = rig.width_px, rig.height_px
    part = world.tissue.face_part() if len(world.tissue.parts) > 1 else None
    no_hits = lambda o, d: (np.full(len(o), np.inf), np.full(len(o), -1))  # noqa: E731  (nothing in front)

    def offsets(central):  # the chosen faces' centres in the left view, as fractions of the view from its middle
        out = []
        for k in range(12):
            p = choose_keypoints(state, TissueSurface(faces, world.tissue.uv, [m.albedo for m in world.maps], part),
                                 LabelContext(rect, w, h, TruthSpec(), no_hits), KeypointSearch(1, central=central),
                                 np.random.default_rng(k))[0]
            _, uv, _, _ = to_rectified(state.tissue_mm[faces[p.face]].mean(axis=0, keepdims=True),
                                       state.world_from_left, rect)
            out.append(np.abs(uv[0] - [w / 2, h / 2]) / [w, h])
        return np.array(out)

    mid, anywhere = offsets(True), offsets(False)
    assert np.all(mid < [0.2, 0.25])
    assert np.mean(np.any(anywhere >= [0.2, 0.25], axis=1)) > 0.25 and np.all(anywhere < 0.5)  # the middle: 20 %


def test_extra_keypoints_come_after_the_ones_drawn_without_them():
    """choose_keypoints(n, extra=k) starts with exactly choose_keypoints(n): candidates and reserves add to a
    one-candidate draw (the same rng draws, the same greedy order), and all are 3 sphere radii apart."""
    import numpy as np

    from synthsurg.format.rectify import stereo_rectify
    from synthsurg.spec import TruthSpec
    from synthsurg.truth.keypoints import positions
    from synthsurg.truth.labels import KeypointSearch, LabelContext, TissueSurface, choose_keypoints
    from synthsurg.world.timeline import build_world
    from tests.conftest import tiny_spec

    world = build_world(tiny_spec(tools={"passes_per_min": 0}), 0, 0)
    rig, state, faces = world.rig, world.state(0), world.tissue.faces
    rect = stereo_rectify(rig.calibration(), rig.width_px, rig.height_px)
    part = world.tissue.face_part() if len(world.tissue.parts) > 1 else None
    no_hits = lambda o, d: (np.full(len(o), np.inf), np.full(len(o), -1))  # noqa: E731  (nothing in front)

    def pick(n, extra):
        return choose_keypoints(state, TissueSurface(faces, world.tissue.uv, [m.albedo for m in world.maps], part),
                                LabelContext(rect, rig.width_px, rig.height_px, TruthSpec(), no_hits),
                                KeypointSearch(n, extra=extra), np.random.default_rng(3))

    for n in (1, 2):
        more = pick(n, 3)
        assert len(more) == n + 3 and more[:n] == pick(n, 0)
        x = positions(more, faces, state.tissue_mm)
        gaps = np.linalg.norm(x[:, None] - x[None], axis=2)[np.triu_indices(len(more), 1)]
        assert gaps.min() >= 3 * TruthSpec().sphere_radius_mm
