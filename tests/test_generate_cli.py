"""`generate` arguments: --set for any spec key (checked as a preset's keys are), --list-presets, --version."""

import argparse
import re

import pytest

from synthsurg.cli import main
from synthsurg.generate_cli import add_generate_arguments
from synthsurg.pipeline import plan_from_args
from synthsurg.spec import SCENES_DIR, parse_override, preset_summary


def _plan(*argv: str):
    p = argparse.ArgumentParser()
    add_generate_arguments(p)
    return plan_from_args(p.parse_args(list(argv)))


def test_set_reaches_every_preset_of_a_mix_and_wins_over_the_flags():
    plan = _plan("--preset", "mixed", "--frames", "20", "--set", "tools.passes_per_min=0", "--set",
                 "video.stack=vertical", "--set", "tissue.dome_mm=[1, 3]", "--set", "video.n_frames=30",
                 "--set", "optics.interlace=true")
    assert len(plan.choices) == 5
    for spec in plan.choices:
        assert spec.tools.passes_per_min == (0.0, 0.0) and spec.video.stack == "vertical"
        assert spec.tissue.dome_mm == (1.0, 3.0) and spec.video.n_frames == 30 and spec.optics.interlace is True
    # the mix's scaling to 400 px wide still applies; the keys not set keep the presets' own values
    assert {(s.name, s.video.width_px) for s in plan.choices} >= {("beating-heart", 360), ("kidney-probe", 400)}


def test_parse_override_reads_yaml_values():
    assert parse_override("tools.passes_per_min=2.5") == ("tools.passes_per_min", 2.5)
    assert parse_override(" video.spp =4") == ("video.spp", 4)
    assert parse_override("tissue.dome_mm=[1,3]") == ("tissue.dome_mm", [1, 3])


@pytest.mark.parametrize("setting, line", [
    ("tools.cout=0", "error: --set tools.cout: unknown spec key (did you mean tools.gauze, tools.offset_mm, "
                     "tools.push_mm?); docs/spec.md lists every key"),
    ("nothing.like.it=1", "error: --set nothing.like.it: unknown spec key; docs/spec.md lists every key"),
    ("tools=1", "error: --set tools: unknown spec key (did you mean tools.kind, tools.gauze?); docs/spec.md lists "
                "every key"),
    ("tools.passes_per_min=-1", "error: --set: tools.passes_per_min = -1 is out of range [0, 120]"),
    ("video.spp=2.5", "error: --set: video.spp = 2.5 is not a valid int"),
    ("video.stack=diagonal", "error: --set: video.stack must be one of horizontal, vertical, got 'diagonal'"),
    ("optics.interlace=maybe", "error: --set: optics.interlace = 'maybe' is not a valid bool"),
    ("tissue.dome_mm=[3, 1]", "error: --set: tissue.dome_mm = [3, 1]: low > high"),
    ("video.width_px=161", "error: --set: video.width_px and video.height_px must be even for H.264 (yuv420p), "
                           "got 161x270"),
    ("video.spp=[1", "error: --set video.spp: '[1' is not a YAML value"),
    ("video.spp", "error: --set 'video.spp': expected KEY=VALUE, e.g. tools.passes_per_min=0"),
])
def test_a_bad_set_is_one_line_naming_the_key_before_anything_is_written(setting, line, tmp_path, capsys):
    out = tmp_path / "ds"
    assert main(["generate", "--n", "1", "--out", str(out), "--set", setting]) == 2
    assert capsys.readouterr().err == line + "\n"
    assert not out.exists()


def test_list_presets_gives_each_name_size_and_first_sentence(capsys):
    assert main(["generate", "--list-presets"]) == 0
    rows = [re.split(r"\s{2,}", line) for line in capsys.readouterr().out.splitlines()]
    assert [r[0] for r in rows] == sorted(p.stem for p in SCENES_DIR.glob("*.yaml"))
    got = {r[0]: r[1:] for r in rows}
    assert got["beating-heart"][0] == "360x288 at 25 Hz" and got["kidney-probe"][0] == "1280x1024 at 30 Hz"
    assert got["mixed"][0] == "mix of 5, <= 400 px wide"
    assert all(len(r) == 3 and r[2] for r in rows)  # every preset says what it shows


def test_preset_summary_of_hand_made_presets(tmp_path):
    one = tmp_path / "one.yaml"
    one.write_text("# A test scene, e.g. for this. More words\n# here.\n\n# not this\n"
                   "video: {width_px: 200, height_px: 100, fps_hz: 30}\n")
    assert preset_summary(str(one)) == ("200x100 at 30 Hz", "A test scene, e.g. for this.")
    mix = tmp_path / "mix.yaml"
    mix.write_text("mix: [default, beating-heart]\n")
    assert preset_summary(str(mix)) == ("mix of 2", "")


def test_version_and_no_arguments(capsys):
    import synthsurg

    for argv in (["--version"], ["generate", "--version"]):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 0 and capsys.readouterr().out == f"synthsurg {synthsurg.__version__}\n"
    assert main([]) == 0
    shown = capsys.readouterr().out
    assert shown.startswith("usage: synthsurg [-h] [--version] COMMAND ...")
    assert all(f"    {c} " in shown or f"    {c}\n" in shown for c in ("generate", "evaluate", "points", "export"))
