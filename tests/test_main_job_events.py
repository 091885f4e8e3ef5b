"""The main job (`generate.py --n 50`, the mixed plan) pins a suturing case to bring the needle occlusion
(n_o) and fast motion (f): checked on that case's labels alone (ray casts, no image), with the draws of
every other case as they are without the pin (so their videos, and their events, are unchanged)."""

from synthsurg.format.events import EVENT_TYPES
from synthsurg.spec import Plan, load_plan
from synthsurg.stages import drawn_labels


def test_the_pin_changes_only_case_13():
    plan = load_plan("mixed")
    unpinned = Plan(plan.name, plan.choices)
    assert [plan.spec_for_case(0, c) for c in range(12)] == [unpinned.spec_for_case(0, c) for c in range(12)]
    pinned = plan.spec_for_case(0, 12)
    assert pinned.name == "suturing" and pinned.tools.kind == "needle_driver"
    assert (pinned.video.width_px, pinned.video.n_frames) == (400, 200)  # scaled as the mix's presets


def test_the_suturing_case_brings_needle_occlusion_and_fast_motion():
    plan = load_plan("mixed")
    spec = plan.spec_for_case(0, 12)
    found = set()
    for index in (48, 49):  # case_13 of `--n 50`: videos 49 and 50
        found |= {t for kp in drawn_labels(spec, 0, index) for types in kp.event_types for t in types}
    assert {"n_o", "f"} <= found <= set(EVENT_TYPES)
