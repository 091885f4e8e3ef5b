"""docs/spec.md is current, and its rows say what the dataclasses say."""

import re
from pathlib import Path

from synthsurg import spec_doc
from synthsurg.spec import SceneSpec, spec_fields

REPO = Path(spec_doc.__file__).resolve().parents[1]


def test_docs_spec_md_is_current():
    stored = (REPO / "docs" / "spec.md").read_text(encoding="utf-8")
    assert stored == spec_doc.render(), "docs/spec.md is stale: run `python -m synthsurg.spec_doc`"


def test_every_key_has_one_row_with_a_description():
    text = spec_doc.render()
    keys = re.findall(r"^\| `([a-z0-9_.]+)` \|", text, flags=re.M)
    assert keys == list(spec_fields()) and len(keys) > 100
    assert all(line.rstrip().endswith("|") and not line.endswith("|  |") for line in text.splitlines()
               if line.startswith("| `"))
    # hand-picked rows
    rows = {k: line for k, line in zip(keys, (x for x in text.splitlines() if x.startswith("| `")))}
    assert rows["video.width_px"] == "| `video.width_px` | int | px | 32 to 4096 | `480` | one view |"
    assert rows["video.stack"] == ("| `video.stack` | str |  | horizontal, vertical | `horizontal` | "
                                   "horizontal \\| vertical |")
    assert rows["rig.rectified"].startswith("| `rig.rectified` | bool |  |  | `false` | ")
    assert rows["tools.passes_per_min"].startswith("| `tools.passes_per_min` | range | 1/min | 0 to 120 | `[4, 8]` |")
    assert rows["blood.rate_mm2_s"].startswith("| `blood.rate_mm2_s` | range | mm²/s | 0.01 to 100000 | `[10, 40]` |")
    assert SceneSpec().light.intensity == 1.2e4 and "| `12000` |" in rows["light.intensity"]


def test_units_come_from_the_name_ending():
    got = {k: spec_doc.unit(k) for k in ("a.x_mm", "a.x_mm_s", "a.rate_mm2_s", "a.bend_per_mm", "a.n_per_min",
                                          "a.hold_s", "a.fps_hz", "a.k1", "a.n_frames", "a.hfov_deg", "a.gauze")}
    assert got == {"a.x_mm": "mm", "a.x_mm_s": "mm/s", "a.rate_mm2_s": "mm²/s", "a.bend_per_mm": "1/mm",
                   "a.n_per_min": "1/min", "a.hold_s": "s", "a.fps_hz": "Hz", "a.k1": "", "a.n_frames": "frames",
                   "a.hfov_deg": "deg", "a.gauze": ""}
