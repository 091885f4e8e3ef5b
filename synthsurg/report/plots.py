"""The report's figures, each a matplotlib Figure drawn from result files alone.

Figures are made without pyplot, each on its own Agg canvas: importing this changes no process-wide
matplotlib state (the backend of a program that imports synthsurg.report stays its own).

Box results (`evaluate --json`), per subset, one colour per tracker: the EAO curve, the accuracy-robustness
plots (2D: Rob 2D against Acc 2D; 3D: Rob 3D against Err 3D), per-case bars, per-event bars. Point results
(`points --json`): the TAP-Vid curves, AJ per case and per preset, tissue-only against all tracks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from synthsurg.format.events import EVENT_TYPES

EVENT_NAMES = {"i_o": "instrument occl.", "g_o": "gauze occl.", "n_o": "needle/suture occl.", "o_o": "organ occl.",
               "o_f": "out of frame", "f": "fast motion", "d": "deformation", "s": "smoke", "o": "other"}
Series = Sequence[tuple[str, dict]]  # (tracker label, its subset's numbers), in the report's tracker order


def colour(i: int):
    return matplotlib.colormaps["tab10"](i % 10)


def new_figure(**kw) -> Figure:
    """A Figure on its own Agg canvas (savefig writes PNG), outside pyplot's figure manager."""
    fig = Figure(**kw)
    FigureCanvasAgg(fig)
    return fig


def _num(x) -> float:
    return math.nan if x is None else float(x)


def eao_curve(subset: str, series: Series) -> Figure:
    """Expected overlap against sequence length (the merged sub-sequences' per-frame mean), the EAO window
    shaded; each tracker's EAO in the legend. The curve's entry i is the (i + 1)-th frame after the init
    frame, drawn at length i + 1; the EAO averages entries N_min..N_max - 1 (metrics.eao_score), which
    are the lengths N_min + 1..N_max: the span covers exactly those."""
    fig = new_figure(figsize=(7, 3.6), layout="constrained")
    ax = fig.subplots()
    n_min, n_max = series[0][1]["n_min"], series[0][1]["n_max"]
    ax.axvspan(n_min + 0.5, n_max + 0.5, color="0.9", label=f"EAO window: lengths {n_min + 1}..{n_max}")
    for i, (label, d) in enumerate(series):
        y = np.array([_num(v) for v in d["eao_curve"]])
        eao = d.get("eao")
        ax.plot(np.arange(1, len(y) + 1), y, color=colour(i), lw=1.5,
                label=f"{label} (EAO {eao:.3f})" if eao is not None else f"{label} (EAO -)")
    longest = max(len(d["eao_curve"]) for _, d in series)
    ax.set(xlabel="sequence length [frames]", ylabel="expected overlap", ylim=(0, 1.02), xlim=(0, longest + 1),
           title=f"{subset}: expected overlap")
    ax.legend(loc="upper right", fontsize=8)
    return fig


def _grid(n: int, size: float = 2.7):
    cols = min(n, 4)
    rows = -(-n // cols)
    fig = new_figure(figsize=(size * cols + 0.6, size * rows + 0.5), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    return fig, axes.ravel()[:n]


def accuracy_robustness(subset: str, series: Series, dim: str) -> Figure:
    """One panel overall and one per case, one marker per tracker: 2D Rob 2D (x) against Acc 2D (y), 3D
    Rob 3D (x) against Err 3D in mm (y, lower is better)."""
    cases = list(dict.fromkeys(c for _, d in series for c in d["cases"]))
    fig, axes = _grid(1 + len(cases))
    x_key, y_key = ("rob_2d", "acc_2d") if dim == "2d" else ("rob_3d", "err_3d")
    for ax, (name, where) in zip(axes, [("overall", None), *((c, c) for c in cases)]):
        for i, (label, d) in enumerate(series):
            s = d if where is None else d["cases"].get(where)
            if s is None:
                continue
            ax.plot([_num(s.get(x_key))], [_num(s.get(y_key))], marker="o" if where is None else "s", ls="none",
                    ms=8, color=colour(i), label=label, clip_on=False, zorder=3)  # a marker on the edge stays whole
        ax.set_title(name, fontsize=9)
        ax.set_xlim(-0.03, 1.05)
        if dim == "2d":
            ax.set_ylim(-0.03, 1.05)
        else:
            ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.set_xlabel("Rob 2D" if dim == "2d" else "Rob 3D", fontsize=8)
        ax.set_ylabel("Acc 2D" if dim == "2d" else "Err 3D [mm]", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7, loc="lower left" if dim == "2d" else "upper left")
    fig.suptitle(f"{subset}: accuracy-robustness, {dim.upper()}", fontsize=10)
    return fig


def _grouped_bars(ax, groups: list[str], series: Series, value) -> None:
    """Bars per group, one per tracker side by side; value(d, group) -> number or None (no bar, 'n/a')."""
    width = 0.8 / max(len(series), 1)
    x = np.arange(len(groups))
    for i, (label, d) in enumerate(series):
        vals = np.array([_num(value(d, g)) for g in groups])
        pos = x - 0.4 + width * (i + 0.5)
        ax.bar(pos, np.nan_to_num(vals), width, color=colour(i), label=label)
        for p, v in zip(pos, vals):  # what a bar of no height means
            if math.isnan(v) or v == 0:
                ax.text(p, 0.01, "n/a" if math.isnan(v) else "0", rotation=90, ha="center", va="bottom", fontsize=6,
                        color="0.4")
    ax.set_xticks(x, groups, rotation=30 if len(groups) > 4 else 0, ha="right" if len(groups) > 4 else "center",
                  fontsize=7)
    ax.tick_params(axis="y", labelsize=7)
    ax.grid(axis="y", alpha=0.3)


def _legend_above(fig, ax, n: int) -> None:
    """The trackers' legend above the panels, clear of the bars."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper center", ncols=min(n, 5), fontsize=7, frameon=False)


def case_bars(subset: str, series: Series) -> Figure:
    """EAO, Rob 2D and Rob 3D per case and overall, one bar per tracker."""
    cases = list(dict.fromkeys(c for _, d in series for c in d["cases"]))
    groups = [*cases, "overall"]
    width = min(14.0, max(6.0, 0.5 * len(groups) * max(len(series), 1) + 2))
    fig = new_figure(figsize=(width, 7), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for ax, key, name in zip(axes, ("eao", "rob_2d", "rob_3d"), ("EAO", "Rob 2D", "Rob 3D")):
        _grouped_bars(ax, groups, series, lambda d, g: (d if g == "overall" else d["cases"].get(g, {})).get(key))
        ax.set_ylabel(name, fontsize=8)
        ax.set_ylim(0, 1.05)
    _legend_above(fig, axes[0], len(series))
    axes[0].set_title(f"{subset}: per case", fontsize=10)
    return fig


def _event_note(events: list[dict], g: str) -> str:
    """What a type with no scored frame (for any tracker) is labelled: all its frames difficult (outside the
    protocol's scores), or none scored (not visible, or not tracked)."""
    es = [e.get(g, {}) for e in events]
    if any(e.get("n_frames_rob") or e.get("n_frames_acc") for e in es):
        return ""
    if all(e.get("n_frames_difficult") and e.get("n_frames_difficult") == e.get("n_frames_inside") for e in es):
        return " (all difficult)"
    return " (no scored frame)"


def event_bars(subset: str, series: Series) -> Figure:
    """Rob 2D and Acc 2D inside the events of each type that has frames, one bar per tracker; a type with no
    scored frame says why under its group (all difficult, or none scored)."""
    events = [d.get("events", {}) for _, d in series]
    groups = [t for t in EVENT_TYPES if any(e.get(t, {}).get(k) for e in events for k in
                                            ("n_frames_rob", "n_frames_acc", "n_frames_difficult", "n_frames_inside"))]
    width = min(14.0, max(6.5, 0.55 * len(groups) * max(len(series), 1) + 2))
    fig = new_figure(figsize=(width, 5.6), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for ax, key, name in zip(axes, ("rob_2d", "acc_2d"), ("Rob 2D", "Acc 2D")):
        _grouped_bars(ax, groups, series, lambda d, g: d.get("events", {}).get(g, {}).get(key))
        ax.set_ylabel(f"{name} inside the events", fontsize=8)
        ax.set_ylim(0, 1.05)
    labels = [f"{g}: {EVENT_NAMES.get(g, g)}{_event_note(events, g)}" for g in groups]
    axes[1].set_xticks(np.arange(len(groups)), labels, rotation=30, ha="right", fontsize=7)
    _legend_above(fig, axes[0], len(series))
    axes[0].set_title(f"{subset}: by event type", fontsize=10)
    return fig


# ---------------------------------------------------------------------------------------------- points


def tapvid_curves(series: Series) -> Figure:
    """Per tracker, overall: the share of points within each TAP-Vid threshold, and the Jaccard per threshold."""
    fig = new_figure(figsize=(8, 3.4), layout="constrained")
    axes = fig.subplots(1, 2)
    for i, (label, d) in enumerate(series):
        thr = d["tapvid_thresholds_px"]
        o = d["overall"]
        for ax, key in zip(axes, ("pts_within", "jaccard")):
            ax.plot(thr, [_num(o.get(f"{key}_{k:g}")) for k in thr], marker="o", color=colour(i),
                    label=f"{label} ({'<d avg' if key == 'pts_within' else 'AJ'} "
                          f"{_num(o.get('delta_avg' if key == 'pts_within' else 'aj')):.3f})")
    px = series[0][1].get("tapvid_pixels", "")
    for ax, name in zip(axes, ("share within threshold", "Jaccard at threshold")):
        ax.set_xscale("log", base=2)
        ax.set(xlabel=f"threshold [px, {px}]", ylabel=name, ylim=(0, 1.02))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle("point tracks: TAP-Vid curves", fontsize=10)
    return fig


def _mean_by(d: dict, group_of) -> dict[str, float]:
    groups: dict[str, list[float]] = {}
    for video, m in d["videos"].items():
        g = group_of(video)
        if g is not None:
            groups.setdefault(g, []).append(_num(m.get("aj")))
    return {g: float(np.mean(v)) for g, v in groups.items()}


def aj_by_group(series: Series) -> Figure:
    """AJ averaged over the videos of each case, and of each preset where the dataset says which."""
    by_case = [(label, _mean_by(d, lambda v: v.split("/")[0])) for label, d in series]
    by_preset = [(label, _mean_by(d, lambda v, p=d.get("presets", {}): p.get(v))) for label, d in series]
    has_presets = any(p for _, p in by_preset)
    fig = new_figure(figsize=(10 if has_presets else 6, 3.4), layout="constrained")
    axes = fig.subplots(1, 2 if has_presets else 1, squeeze=False)
    for ax, groups_of, name in zip(axes[0], (by_case, by_preset), ("case", "preset")):
        groups = list(dict.fromkeys(g for _, gs in groups_of for g in gs))
        _grouped_bars(ax, groups, [(label, gs) for label, gs in groups_of], lambda gs, g: gs.get(g))
        ax.set(ylabel="AJ", ylim=(0, 1.05), title=f"AJ per {name}")
        ax.legend(fontsize=7)
    return fig


def tissue_vs_all(series: Series) -> Figure:
    """AJ, <d avg and OA over all tracks against the tracks on the tissue alone (tools' points left out)."""
    keys = ("aj", "delta_avg", "oa")
    groups = [f"{k} {w}" for k in ("AJ", "<d avg", "OA") for w in ("all", "tissue")]

    def value(d, g):
        k = keys[("AJ", "<d avg", "OA").index(g.rsplit(" ", 1)[0])]
        src = d["overall"] if g.endswith("all") else d.get("tissue", {}).get("overall", {})
        return src.get(k)

    fig = new_figure(figsize=(7, 3.2), layout="constrained")

    ax = fig.subplots()
    _grouped_bars(ax, groups, series, value)
    ax.set(ylim=(0, 1.05), title="all tracks against tissue-only tracks (overall)")
    ax.legend(fontsize=7)
    return fig
