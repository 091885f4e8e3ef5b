"""Event spans from per-frame flags."""

from synthsurg.truth.events import events, frame_types, runs


def test_runs_are_inclusive_and_zero_based():
    assert runs([False, True, True, False, True]) == [(1, 2), (4, 4)]
    assert runs([]) == [] and runs([True]) == [(0, 0)]


def test_types_from_reasons_and_events_layout():
    assert frame_types("occluded_tool", False, False) == {"i_o"}
    assert frame_types("out_of_view+occluded_tool", True, True) == {"o_f", "i_o", "d", "s"}
    assert frame_types("motion+highlight", False, False) == {"f", "o"}
    per_frame = [[set(), {"i_o"}, {"i_o", "d"}, set()], [{"o_f"}, set(), set(), {"o_f"}]]
    assert events(per_frame) == [
        {"type": "i_o", "start_frame": 1, "end_frame": 2, "keypoint": 0},
        {"type": "d", "start_frame": 2, "end_frame": 2, "keypoint": 0},
        {"type": "o_f", "start_frame": 0, "end_frame": 0, "keypoint": 1},
        {"type": "o_f", "start_frame": 3, "end_frame": 3, "keypoint": 1},
    ]
