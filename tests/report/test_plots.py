"""The report's figures carry the numbers of the result files: checked on the plotted data, not pixels."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synthsurg.report import plots
from synthsurg.surgt import metrics as m


def subset(curve, eao, n_min=2, n_max=4, cases=None, **top):
    return {"eao_curve": curve, "eao": eao, "n_min": n_min, "n_max": n_max, "cases": cases or {}, **top}


def test_the_eao_curve_is_the_json_curve():
    fig = plots.eao_curve("test", [("a", subset([0.9, 0.8, None, 0.5], 0.65)), ("b", subset([1.0, 0.25], 0.25))])
    ax = fig.axes[0]
    lines = ax.get_lines()
    assert [line.get_label() for line in lines] == ["a (EAO 0.650)", "b (EAO 0.250)"]
    x, y = lines[0].get_data()
    assert list(x) == [1, 2, 3, 4]  # sequence length 1.. (the curve's entry i is length i + 1)
    assert y[0] == 0.9 and y[1] == 0.8 and math.isnan(y[2]) and y[3] == 0.5  # null: no frame there, a gap
    assert list(lines[1].get_data()[1]) == [1.0, 0.25]


def test_the_shaded_window_holds_exactly_the_points_the_eao_averages():
    """The EAO of a curve (metrics.eao_score, the evaluator's own) is the mean of the plotted points inside
    the span: distinct values, so a span one length off on either side gives another mean."""
    curve = [0.9, 0.7, 0.4, 0.2, 0.1, 0.05]
    n_min, n_max = 2, 4
    eao = m.eao_score([curve], n_min, n_max)
    fig = plots.eao_curve("test", [("a", subset(curve, eao, n_min, n_max))])
    ax = fig.axes[0]
    x, y = ax.get_lines()[0].get_data()
    (span,) = ax.patches
    lo, hi = span.get_x(), span.get_x() + span.get_width()
    inside = [(xi, yi) for xi, yi in zip(x, y) if lo <= xi <= hi]
    assert len(inside) == n_max - n_min and np.mean([yi for _, yi in inside]) == pytest.approx(eao)
    assert all(abs(xi - lo) >= 0.25 and abs(xi - hi) >= 0.25 for xi in x)  # no point on an edge
    lengths = [int(xi) for xi, _ in inside]
    assert f"EAO window: lengths {lengths[0]}..{lengths[-1]}" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_importing_the_report_leaves_matplotlib_s_backend_alone(tmp_path):
    """A program with its own backend imports synthsurg.report, draws and saves a figure: its backend stays,
    and pyplot is never imported."""
    code = ("import sys, matplotlib; matplotlib.use('svg'); "
            "import synthsurg.report.build; from synthsurg.report import plots; "
            "plots.eao_curve('t', [('a', {'eao_curve': [1.0], 'eao': 1.0, 'n_min': 0, 'n_max': 1, 'cases': {}})])"
            ".savefig(sys.argv[1]); "
            "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)")
    png = tmp_path / "f.png"
    run = subprocess.run([sys.executable, "-c", code, str(png)], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).parents[2])
    assert run.stdout.split() == ["svg", "False"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def case(rob_2d, acc_2d, rob_3d, err_3d, eao=0.5):
    return {"rob_2d": rob_2d, "acc_2d": acc_2d, "rob_3d": rob_3d, "err_3d": err_3d, "eao": eao, "videos": {}}


def test_two_trackers_give_two_markers_per_panel_at_their_scores():
    a = subset([1.0], 1.0, rob_2d=0.9, acc_2d=0.7, rob_3d=0.8, err_3d=3.0,
               cases={"case_1": case(1.0, 0.75, 0.9, 2.0), "case_2": case(0.8, 0.65, 0.7, 4.0)})
    b = subset([0.5], 0.5, rob_2d=0.4, acc_2d=0.3, rob_3d=0.2, err_3d=9.0,
               cases={"case_1": case(0.5, 0.35, 0.3, 8.0)})
    fig = plots.accuracy_robustness("test", [("a", a), ("b", b)], "2d")
    overall, c1, c2 = [ax for ax in fig.axes if ax.get_visible()]
    assert overall.get_title() == "overall" and c1.get_title() == "case_1"
    got = [(line.get_label(), *map(float, np.ravel(line.get_data()))) for line in overall.get_lines()]
    assert got == [("a", 0.9, 0.7), ("b", 0.4, 0.3)]
    assert [(line.get_label(), *map(float, np.ravel(line.get_data()))) for line in c2.get_lines()] == [("a", 0.8, 0.65)]
    fig3 = plots.accuracy_robustness("test", [("a", a), ("b", b)], "3d")
    got3 = [tuple(map(float, np.ravel(line.get_data()))) for line in fig3.axes[0].get_lines()]
    assert got3 == [(0.8, 3.0), (0.2, 9.0)]


def test_case_bars_are_the_case_scores_and_a_missing_score_is_named():
    a = subset([1.0], 0.6, rob_2d=0.9, rob_3d=0.8, cases={"case_1": case(1.0, 0, 0.5, 0, eao=0.7)})
    b = subset([1.0], None, rob_2d=0.4, rob_3d=0.2, cases={"case_1": case(0.5, 0, 0.25, 0, eao=None)})
    fig = plots.case_bars("test", [("a", a), ("b", b)])
    eao_ax = fig.axes[0]
    heights = [p.get_height() for p in eao_ax.patches]
    assert heights == [0.7, 0.6, 0.0, 0.0]  # a: case_1, overall; b: no EAO (drawn as nothing)
    assert [t.get_text() for t in eao_ax.texts] == ["n/a", "n/a"]
    assert [p.get_height() for p in fig.axes[2].patches] == [0.5, 0.8, 0.25, 0.2]  # Rob 3D


def test_event_bars_show_the_scored_types_and_say_why_the_others_have_no_score():
    def ev(rob, acc, n_rob, n_acc, difficult, inside):
        return {"rob_2d": rob, "acc_2d": acc, "n_frames_rob": n_rob, "n_frames_acc": n_acc,
                "n_frames_difficult": difficult, "n_frames_inside": inside}

    events = {"i_o": ev(0.5, 0.75, 4, 2, 0, 4), "s": ev(None, None, 0, 0, 6, 6), "o": ev(None, None, 0, 0, 2, 5),
              "d": ev(None, None, 0, 0, 0, 3), "f": ev(None, None, 0, 0, 0, 0)}
    fig = plots.event_bars("test", [("a", subset([1.0], 1.0, events=events))])
    rob, acc = fig.axes[:2]
    assert [p.get_height() for p in rob.patches] == [0.5, 0.0, 0.0, 0.0]  # i_o, d, s, o (f: no frames, left out)
    assert [p.get_height() for p in acc.patches] == [0.75, 0.0, 0.0, 0.0]
    labels = [t.get_text() for t in acc.get_xticklabels()]
    assert labels == ["i_o: instrument occl.", "d: deformation (no scored frame)", "s: smoke (all difficult)",
                      "o: other (no scored frame)"]


def points_result(aj, within, jaccard, videos, presets=None, tissue_aj=None):
    thr = [1, 2, 4, 8, 16]
    overall = {"aj": aj, "delta_avg": float(np.mean(within)), "oa": 0.9,
               **{f"pts_within_{k}": v for k, v in zip(thr, within)}, **{f"jaccard_{k}": v for k, v in zip(thr, jaccard)}}
    d = {"schema_version": 2, "tapvid_thresholds_px": thr, "tapvid_pixels": "256x256", "overall": overall,
         "videos": {name: {"aj": v, "delta_avg": v, "oa": 1.0} for name, v in videos.items()}}
    if presets:
        d["presets"] = presets
    if tissue_aj is not None:
        d["tissue"] = {"overall": {"aj": tissue_aj, "delta_avg": 0.5, "oa": 0.5}, "videos": {}}
    return d


def test_tapvid_curves_and_aj_per_case_and_preset():
    d = points_result(0.5, [0.1, 0.3, 0.5, 0.7, 0.9], [0.05, 0.2, 0.4, 0.6, 0.8],
                      {"case_1/1": 0.2, "case_1/2": 0.4, "case_2/1": 0.9},
                      presets={"case_1/1": "beating-heart", "case_1/2": "suturing", "case_2/1": "suturing"},
                      tissue_aj=0.6)
    fig = plots.tapvid_curves([("lk", d)])
    within, jac = fig.axes
    x, y = within.get_lines()[0].get_data()
    assert list(x) == [1, 2, 4, 8, 16] and list(y) == [0.1, 0.3, 0.5, 0.7, 0.9]
    assert list(jac.get_lines()[0].get_data()[1]) == [0.05, 0.2, 0.4, 0.6, 0.8]
    by_case, by_preset = plots.aj_by_group([("lk", d)]).axes
    assert [p.get_height() for p in by_case.patches] == pytest.approx([0.3, 0.9])  # mean over each case's videos
    assert [t.get_text() for t in by_case.get_xticklabels()] == ["case_1", "case_2"]
    assert [p.get_height() for p in by_preset.patches] == pytest.approx([0.2, 0.65])
    tissue = plots.tissue_vs_all([("lk", d)]).axes[0]
    assert [p.get_height() for p in tissue.patches][:2] == [0.5, 0.6]  # AJ all, AJ tissue
