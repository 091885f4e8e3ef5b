"""Scene spec validation: one clear error naming the key."""

from pathlib import Path

import pytest

from synthsurg.errors import InputError
from synthsurg.spec import SCENES_DIR, load_plan, load_preset, spec_from_dict, spec_to_dict


@pytest.mark.parametrize("raw, needle", [
    ({"video": {"widht_px": 100}}, "unknown key video.widht_px"),
    ({"colour": 1}, "unknown key colour"),
    ({"video": {"width_px": 161}}, "must be even"),
    ({"video": {"fps_hz": -1}}, "video.fps_hz = -1 is out of range"),
    ({"video": {"n_frames": 2.5}}, "video.n_frames = 2.5 is not a valid int"),
    ({"rig": {"baseline_mm": [6, 4]}}, "rig.baseline_mm = [6, 4]: low > high"),
    ({"rig": {"baseline_mm": [1, 2, 3]}}, "rig.baseline_mm"),
    ({"camera": {"path": "drone"}}, "camera.path must be one of static, robotic, handheld"),
    ({"motion": {"rigid": "yes"}}, "motion.rigid = 'yes' is not a valid bool"),
    ({"tools": 3}, "tools must be a mapping"),
    ({"tissue": {"texture": "marble"}}, "tissue.texture = 'marble': not in"),
    ({"tissue": {"palette": "bone"}}, "tissue.palette must be one of abdomen, kidney, heart, liver"),
])
def test_bad_specs(raw, needle):
    with pytest.raises(InputError) as e:
        spec_from_dict(raw, "p.yaml")
    assert needle in str(e.value) and str(e.value).startswith("p.yaml: ")


@pytest.mark.parametrize("raw, needle", [
    ({"video": {"fps_hz": float("nan")}}, "video.fps_hz = nan is not finite"),
    ({"light": {"intensity": float("inf")}}, "light.intensity = inf is not finite"),
    ({"video": {"n_frames": float("inf")}}, "video.n_frames = inf is not finite"),
    ({"rig": {"baseline_mm": [4, float("nan")]}}, "rig.baseline_mm = [4, nan] is not finite"),
    ({"tissue": {"dome_mm": float("-inf")}}, "tissue.dome_mm = -inf is not finite"),
    ({"video": {"n_frames": 10 ** 400}}, "video.n_frames"),
])
def test_non_finite_numbers_are_refused(raw, needle):
    with pytest.raises(InputError) as e:
        spec_from_dict(raw, "p.yaml")
    assert str(e.value).startswith(f"p.yaml: {needle}")


@pytest.mark.parametrize("text, needle", [
    ("video: {fps_hz: .nan}", "video.fps_hz = nan is not finite"),
    ("truth: {difficult_motion_px: .inf}", "truth.difficult_motion_px = inf is not finite"),
    ("camera: {distance_mm: [-.inf, 50]}", "camera.distance_mm = [-inf, 50] is not finite"),
    ("tools: {passes_per_min: .NaN}", "tools.passes_per_min = nan is not finite"),
    ("mix: [default]\nmax_width_px: .inf", "max_width_px = inf is not finite"),
])
def test_non_finite_numbers_in_yaml_are_refused(tmp_path: Path, text, needle):
    p = tmp_path / "x.yaml"
    p.write_text(text + "\n")
    with pytest.raises(InputError) as e:
        load_plan(str(p))
    assert str(e.value) == f"{p}: {needle}"


def test_presets_load_and_round_trip():
    for path in sorted(SCENES_DIR.glob("*.yaml")):
        for spec in load_plan(str(path)).choices:
            assert spec_from_dict(spec_to_dict(spec)) == spec
    assert load_preset("default", {"video.width_px": 160}).video.width_px == 160


def test_mixed_scales_presets_down_and_draws_per_case():
    plan = load_plan("mixed")
    sizes = {s.name: (s.video.width_px, s.video.height_px, s.video.n_frames) for s in plan.choices}
    assert sizes["rigid-cadaver"] == (400, 320, 200)  # 1280x1024 x 0.3125
    assert sizes["nephrectomy-lowres"] == (400, 224, 200)  # 480x270 x 5/6 = 400x225, rounded to even
    assert sizes["handheld-abdomen"] == (400, 160, 200)  # 720x288 x 5/9
    assert sizes["beating-heart"] == (360, 288, 200)  # narrower than 480: native
    drawn = [plan.spec_for_case(0, c).name for c in range(40)]
    assert drawn[12] == "suturing"  # pinned (cases: {13: suturing}); the others drawn
    assert len(set(drawn[:12] + drawn[13:])) == 5 and drawn == [plan.spec_for_case(0, c).name for c in range(40)]
    assert load_plan("mixed", {"video.width_px": 96, "video.height_px": 64}).choices[0].video.width_px == 96


def test_bad_preset_file(tmp_path: Path):
    p = tmp_path / "x.yaml"
    p.write_text("video: [1, 2\n")
    with pytest.raises(InputError, match="garbled YAML"):
        load_preset(str(p))
