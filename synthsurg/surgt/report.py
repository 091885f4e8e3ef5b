"""Score a dataset subset: videos -> cases -> subset, frame-weighted, plus EAO; tables and JSON."""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable


from synthsurg.parallel import process_map
from synthsurg.surgt import metrics as m
from synthsurg.format.events import EVENT_TYPES
from synthsurg.format.events import read_events as read_events_file
from synthsurg.format.surgt import DatasetConfig, Subset
from synthsurg.surgt.protocol import FrameRecords, VideoResult, evaluate_video
from synthsurg.format.tracker import TrackerFactory


@dataclass(frozen=True)
class Scores:
    stats: m.Stats
    eao: float


@dataclass(frozen=True)
class CaseResult:
    scores: Scores
    videos: dict[str, Scores]


@dataclass(frozen=True)
class SubsetResult:
    name: str
    scores: Scores
    cases: dict[str, CaseResult]
    videos: tuple[VideoResult, ...]
    n_min: int = 0  # the EAO window
    n_max: int = 0

    @property
    def tracker_errors(self) -> list[str]:
        return [e for v in self.videos for e in v.tracker_errors]


def _curves(videos) -> list:
    return [k.curve for v in videos for k in v.keypoints]


def summarise(subset: Subset, videos: list[VideoResult]) -> SubsetResult:
    """Merge per-video results as the reference does: video -> case -> subset, EAO over all keypoints."""
    cases = {}
    case_stats = []
    for case in subset.cases():
        vids = [v for v in videos if v.case == case]
        stats = m.merge_stats([v.stats for v in vids])
        case_stats.append(stats)
        cases[case] = CaseResult(
            Scores(stats, m.eao_score(_curves(vids), subset.n_min, subset.n_max)),
            {v.video: Scores(v.stats, m.eao_score(_curves([v]), subset.n_min, subset.n_max)) for v in vids},
        )
    total = Scores(m.merge_stats(case_stats), m.eao_score(_curves(videos), subset.n_min, subset.n_max))
    return SubsetResult(subset.name, total, cases, tuple(videos), subset.n_min, subset.n_max)


def evaluate_subset(config: DatasetConfig, subset: Subset, factory: TrackerFactory | Callable[[], TrackerFactory],
                    on_frame: Callable[[], None] | None = None, jobs: int = 1,
                    on_video: Callable[[VideoResult], None] | None = None) -> SubsetResult:
    """Score every video of a subset. jobs > 1: the videos in that many processes (synthsurg.parallel), each
    making its tracker by calling `factory`, which must then be a picklable callable returning the factory
    (trackers are made by lambdas, which do not pickle); each video is scored on its own, so every score is
    the same for any jobs. on_frame: after each frame (jobs 1 only); on_video: after each video."""
    if jobs > 1 and len(subset.videos) > 1:
        if isinstance(factory, TrackerFactory):
            raise ValueError("evaluate_subset: jobs > 1 needs a picklable callable that makes the tracker factory")
        fn = functools.partial(_evaluate_one, make_factory=factory, cfg=config.results,
                               is_to_rectify=config.is_to_rectify)
    else:
        made = factory if isinstance(factory, TrackerFactory) else factory()

        def fn(v):
            return evaluate_video(v, made, config.results, config.is_to_rectify, on_frame=on_frame)
    videos = process_map(fn, subset.videos, jobs, (lambda i, v: on_video(v)) if on_video else None)
    return summarise(subset, videos)


def _evaluate_one(entry, make_factory: Callable[[], TrackerFactory], cfg, is_to_rectify: bool) -> VideoResult:
    """One video in a worker process."""
    return evaluate_video(entry, make_factory(), cfg, is_to_rectify)


def unscorable(result: SubsetResult) -> list[str]:
    """One line per video that adds nothing to a score: a keypoint without an anchor, or scores that are NaN
    (the reference's merge of zero weights), or no EAO."""
    out = []
    for v in result.videos:
        eao = result.cases[v.case].videos[v.video].eao
        why = [f"keypoint {k.keypoint} has no anchor" for k in v.keypoints if not k.anchors]
        if not math.isfinite(v.stats.rob_2d):
            why.append("its scores are NaN")
        if eao is None or not math.isfinite(eao):
            why.append("its EAO window holds no scored frame")
        if why:
            out.append(f"warning: {result.name}/{v.case}/{v.video} cannot be scored: {'; '.join(why)}")
    return out


def _fmt(x: float, spec: str) -> str:
    return "-" if x is None or not math.isfinite(x) or x >= 1e18 else format(x, spec)


def table(result: SubsetResult) -> str:
    """The paper's table: one row per case and the subset's overall row."""
    head = f"{'':<14}{'Rob 2D':>8}{'Acc 2D':>8}{'Err 2D [px]':>16}{'Rob 3D':>8}{'Err 3D [mm]':>16}{'EAO':>8}"
    rows = [f"{result.name.upper()}", head]

    def row(name: str, s: Scores) -> str:
        st = s.stats
        e2 = f"{_fmt(st.err_2d, '.1f')} +/- {_fmt(st.err_2d_std, '.1f')}" if st.n_f_2d else "-"
        e3 = f"{_fmt(st.err_3d, '.2f')} +/- {_fmt(st.err_3d_std, '.1f')}" if st.n_f_3d else "-"
        acc = _fmt(st.acc, ".3f") if st.n_f_2d else "-"
        return (f"{name:<14}{_fmt(st.rob_2d, '.3f'):>8}{acc:>8}{e2:>16}{_fmt(st.rob_3d, '.3f'):>8}{e3:>16}"
                f"{_fmt(s.eao, '.3f'):>8}")

    for case, c in result.cases.items():
        rows.append(row(case, c.scores))
    rows.append(row("overall", result.scores))
    return "\n".join(rows)


SCHEMA_VERSION = 2
"""The layout of `evaluate --json` (docs/report.md); 2 added the per-anchor records and the EAO curve."""


def _num(x):
    return None if x is None or not math.isfinite(x) or x >= 1e18 else x


def _stats_json(st: m.Stats) -> dict:
    return {"rob_2d": _num(st.rob_2d), "acc_2d": _num(st.acc), "err_2d": _num(st.err_2d),
            "err_2d_std": _num(st.err_2d_std), "rob_3d": _num(st.rob_3d), "err_3d": _num(st.err_3d),
            "err_3d_std": _num(st.err_3d_std), "n_frames_2d": st.n_f_2d, "n_frames_rob": st.n_f_rob,
            "n_frames_3d": st.n_f_3d}


def _scores_json(s: Scores) -> dict:
    return {**_stats_json(s.stats), "eao": _num(s.eao)}


def _box_json(b) -> list[float] | None:
    return None if b is None else [float(x) for x in b]


def anchor_json(rec: FrameRecords, st: m.Stats) -> dict:
    """One anchor: its scores, and per frame from the one after the init frame to the last the tracker saw,
    the IoU and the 3D error the protocol computed (null: not scored there) and the tracker's boxes."""
    first = None if rec.init_frame is None else rec.init_frame + 1
    last = max(rec.boxes, default=(first or 1) - 1)
    frames = range(first, last + 1) if first is not None else range(0)
    return {"anchor": rec.anchor, "init_frame": rec.init_frame, "first_frame": first,
            "fail_2d_frame": rec.fail_2d_frame, "fail_3d_frame": rec.fail_3d_frame, **_stats_json(st),
            "iou": [_num(rec.frame_iou.get(f)) for f in frames],
            "err_3d_mm": [_num(rec.frame_err_3d.get(f)) for f in frames],
            "box_left": [_box_json(rec.boxes.get(f, (None, None))[0]) for f in frames],
            "box_right": [_box_json(rec.boxes.get(f, (None, None))[1]) for f in frames]}


def _video_json(v: VideoResult, s: Scores) -> dict:
    return {**_scores_json(s), "keypoints": [
        {"keypoint": k.keypoint, "anchors": [anchor_json(r, st) for r, st in zip(k.records, k.anchor_stats)]}
        for k in v.keypoints]}


def to_json(results: list[SubsetResult], tracker: str = "", dataset: str = "") -> dict:
    """{schema_version, tracker, dataset, SUBSET: {rob_2d, acc_2d, ..., eao, n_min, n_max, eao_curve,
    cases: {case: {..., videos: {video: {..., keypoints: [{keypoint, anchors: [...]}]}}}}}}; NaN -> null.
    The layout is docs/report.md's."""
    out: dict = {"schema_version": SCHEMA_VERSION, "tracker": tracker, "dataset": dataset}
    for r in results:
        d = _scores_json(r.scores)
        d["n_min"], d["n_max"] = r.n_min, r.n_max
        d["eao_curve"] = [_num(x) for x in m.eao_curve(_curves(r.videos))]
        by_video = {(v.case, v.video): v for v in r.videos}
        d["cases"] = {case: {**_scores_json(c.scores),
                             "videos": {v: _video_json(by_video[(case, v)], s) for v, s in c.videos.items()}}
                      for case, c in r.cases.items()}
        d["tracker_errors"] = r.tracker_errors
        out[r.name] = d
    return out


def dumps(out: dict) -> str:
    """The JSON text of to_json: indented, but each anchor's record, and each list of numbers, on one line
    (per-frame lists would otherwise take a line per number)."""
    import json

    lines: list[str] = []

    def one_line(node) -> str:
        lines.append(json.dumps(node, separators=(", ", ": ")))
        return f"@line{len(lines) - 1}@"

    def compact(node, key=""):
        if isinstance(node, dict):
            return {k: compact(v, k) for k, v in node.items()}
        if isinstance(node, list):
            if key == "anchors" or not any(isinstance(x, (dict, list)) for x in node):
                return [one_line(x) for x in node] if key == "anchors" else one_line(node)
            return [compact(x) for x in node]
        return node

    text = json.dumps(compact(out), indent=2)
    return re.sub(r'"@line(\d+)@"', lambda mt: lines[int(mt.group(1))], text) + "\n"


EventMap = dict[tuple[str, str, int], list[dict]]  # (case, video, keypoint) -> events


def event_breakdown(result: SubsetResult, events: EventMap) -> dict[str, dict]:
    """Scores restricted to the frames inside events of each type (SurgT event annotation layout):
    rob_2d = robust frames / frames in the robustness denominator, acc_2d = mean IoU of the frames in
    the accuracy, both over every anchor of the keypoint the events belong to. n_frames_inside counts, per
    anchor, the event frames after its init frame that the evaluator read: each is in the denominator,
    difficult, or neither (not visible, or no longer tracked)."""
    totals = {t: [0, 0, 0.0, 0, 0, 0] for t in EVENT_TYPES}  # success, counted, iou sum, iou count, difficult, inside
    for v in result.videos:
        for (case, video, k), spans in events.items():
            if (case, video) != (v.case, v.video) or k >= len(v.keypoints):
                continue
            kp = v.keypoints[k]
            for e in spans:
                _add_event(totals, kp, e, v.n_frames_decoded)
    return {t: {"rob_2d": s / c if c else None, "acc_2d": i / n if n else None, "n_frames_rob": c, "n_frames_acc": n,
                "n_frames_difficult": d, "n_frames_inside": inside}
            for t, (s, c, i, n, d, inside) in totals.items()}


def event_line(kind: str, d: dict) -> str:
    """One row of the breakdown; a type with no scored frame says why: its frames were all difficult (left
    out by the protocol, e.g. smoke), none were scored (how many difficult, how many not visible or not
    tracked), or there were none."""
    inside, difficult = d.get("n_frames_inside", 0), d.get("n_frames_difficult", 0)
    if not d["n_frames_rob"] and not d["n_frames_acc"]:
        if not inside:
            why = "no frames inside these events"
        elif difficult == inside:
            why = f"all {difficult} frames difficult: outside the protocol's scores"
        else:
            why = f"no scored frame ({difficult} difficult, {inside - difficult} not visible or not tracked)"
        return f"  {kind:<4} {why}"
    rob = "-" if d["rob_2d"] is None else f"{d['rob_2d']:.3f}"
    acc = "-" if d["acc_2d"] is None else f"{d['acc_2d']:.3f}"
    more = f", {difficult} difficult left out" if difficult else ""
    return f"  {kind:<4} Rob 2D {rob:>6}  Acc 2D {acc:>6}  ({d['n_frames_rob']} frames{more})"


def _add_event(totals: dict, kp, e: dict, n_frames: int) -> None:
    frames = range(e["start_frame"], e["end_frame"] + 1)
    t = totals.setdefault(e["type"], [0, 0, 0.0, 0, 0, 0])
    for rec in kp.records:
        t[4] += sum(f in rec.difficult for f in frames)
        t[0] += sum(f in rec.success for f in frames)
        t[1] += sum(f in rec.counted for f in frames)
        ious = [rec.ious[f] for f in frames if f in rec.ious]
        t[2] += sum(ious)
        t[3] += len(ious)
        if rec.init_frame is not None:  # the frames read after the init frame, and any stepped after the video stopped
            read = range(max(frames.start, rec.init_frame + 1), min(frames.stop, n_frames))
            t[5] += len(read) + sum(f not in read and (f in rec.counted or f in rec.difficult) for f in frames)


def read_events(subset: Subset, annotations: Path | None = None) -> EventMap:
    """The events of each keypoint: events_K.json in the video folders (written here), or, from an
    annotations folder of the SurgT event annotations, <Subset>/case_C_V_events.json (keypoint 0)."""
    out = {}
    for v in subset.videos:
        if annotations is None:
            files = {int(p.stem.split("_")[1]): p for p in v.path.glob("events_*.json")
                     if p.stem.split("_")[1].isdigit()}
        else:
            files = {0: Path(annotations) / subset.name.capitalize() / f"{v.case}_{v.video}_events.json"}
        for k, path in files.items():
            if path.is_file():
                out[(v.case, v.video, k)] = read_events_file(path)["events"]
    return out
