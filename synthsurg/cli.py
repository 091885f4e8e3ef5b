"""Command line: `python -m synthsurg {generate, evaluate, stats, preview, scenarios, verify, points, export, report} ...`.

Bad input: one line naming the file, field or frame, exit 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from synthsurg.errors import InputError
from synthsurg.files import atomic_write_text
from synthsurg.parallel import default_jobs


def _config_path(path: Path) -> Path:
    path = Path(path)
    if path.is_dir():
        path = path / "config.yaml"
    if not path.is_file():
        raise InputError(f"{path}: file not found (give a dataset folder or its config.yaml)")
    return path


def _jobs(value: str) -> int:
    try:
        n = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--jobs must be a whole number, got {value!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"--jobs must be at least 1, got {n}")
    return n


def cmd_evaluate(args: argparse.Namespace) -> int:
    import functools

    from tqdm import tqdm

    from synthsurg.format.surgt import read_config
    from synthsurg.surgt.protocol import load_video
    from synthsurg.surgt.report import dumps, evaluate_subset, event_breakdown, event_line, read_events, table, \
        to_json, unscorable
    from synthsurg.trackers import get_tracker

    config = read_config(_config_path(args.path))
    factory = get_tracker(args.tracker)
    subsets = config.selected(args.subset)
    results = []
    breakdown: dict = {}
    for subset in subsets:
        # every video's files are read once before the progress bar starts, so that bad input is one line
        frames = {(v.case, v.video): len(load_video(v.path).gt[0]) for v in subset.videos}
        with tqdm(total=sum(frames.values()), desc=f"{subset.name} [{factory.name}]", unit="frame", file=sys.stderr,
                  disable=args.quiet) as bar:
            if args.jobs > 1 and len(subset.videos) > 1:  # each process makes its own tracker (lambdas do not pickle)
                result = evaluate_subset(config, subset, functools.partial(get_tracker, args.tracker), jobs=args.jobs,
                                         on_video=lambda v: bar.update(frames[(v.case, v.video)]))
            else:
                result = evaluate_subset(config, subset, factory, on_frame=bar.update)
        results.append(result)
        print(table(result))
        for line in unscorable(result):
            print(line, file=sys.stderr)
        if args.events is not None:
            breakdown[subset.name] = event_breakdown(result, read_events(subset, Path(args.events) if args.events else None))
            print(f"by event type (frames inside the events of {args.events or 'events_K.json'}):")
            for t, d in breakdown[subset.name].items():
                print(event_line(t, d))
        for e in result.tracker_errors:
            print(f"error: {e}", file=sys.stderr)
    if args.json:
        out = to_json(results, factory.name, str(config.path.parent))
        for name, d in breakdown.items():
            out[name]["events"] = d
        atomic_write_text(Path(args.json), dumps(out))
    return 3 if any(r.tracker_errors for r in results) else 0


def cmd_stats(args: argparse.Namespace) -> int:
    import dataclasses

    from synthsurg.format.surgt import read_config
    from synthsurg.surgt.stats import stats_table, subset_stats

    config = read_config(_config_path(args.path))
    out = {}
    for subset in config.subsets:
        if subset.videos and (args.subset is None or subset.name == args.subset):
            per_case = subset_stats(subset, config.is_to_rectify)
            print(stats_table(subset.name, per_case))
            out[subset.name] = {c: dataclasses.asdict(s) for c, s in per_case.items()}
    if args.json:
        atomic_write_text(Path(args.json), json.dumps(out, indent=2) + "\n")
    return 0


def cmd_preview(args: argparse.Namespace) -> int:
    from synthsurg.format.names import is_within
    from synthsurg.format.surgt import read_config
    from synthsurg.surgt.preview import animated, contact_sheet

    config = read_config(_config_path(args.path))
    for subset in config.subsets:
        for v in subset.videos:
            out = (args.out / subset.name / v.case / v.video) if args.out else v.path
            if args.out and not is_within(out, args.out):  # the names are single components (read_config)
                raise InputError(f"{config.path}: {subset.name} video {v.case}/{v.video} would be previewed outside "
                                 f"--out {args.out}")
            out.mkdir(parents=True, exist_ok=True)
            print(contact_sheet(v.path, out / "preview_sheet.png"))
            print(animated(v.path, out / "preview.gif"))
            root = config.path.parent
            if (root / "run.json").is_file() and (v.path / "gt_exact_0.csv").is_file():  # generated here
                from synthsurg.pipeline import world_of
                from synthsurg.view3d import render_world

                world, points = world_of(root, v.case, v.video)
                print(render_world(world, out / "preview_scene3d.png", points))
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    from synthsurg.scenarios import POINT_SCENARIOS, SCENARIOS, run, run_points

    if args.list or not args.run:
        for s in [*SCENARIOS.values(), *POINT_SCENARIOS.values()]:
            print(f"{s.name:<24} tracker {s.tracker}\n    {s.description}")
        return 0
    names = [*SCENARIOS, *POINT_SCENARIOS] if args.run == "all" else [args.run]
    for name in names:
        if name not in SCENARIOS and name not in POINT_SCENARIOS:
            raise InputError(f"unknown scenario {name!r}; known: {', '.join([*SCENARIOS, *POINT_SCENARIOS])}, all")
    if args.out is None and any(name in SCENARIOS for name in names):  # the point scenarios write nothing
        raise InputError("scenarios --run needs --out DIR")
    failures = []
    for name in names:
        if name in POINT_SCENARIOS:
            got, wrong = run_points(POINT_SCENARIOS[name])
        else:
            got, wrong = run(SCENARIOS[name], args.out / name)
        failures += wrong
        shown = ", ".join(f"{k} {v:.6g}" if v is not None else f"{k} -" for k, v in got.items())
        print(f"{'FAIL' if wrong else 'ok  '} {name}: {shown}")
    for w in failures:
        print(f"error: {w}", file=sys.stderr)
    return 1 if failures else 0


def cmd_points(args: argparse.Namespace) -> int:
    import functools

    from tqdm import tqdm

    from synthsurg.format.surgt import read_config
    from synthsurg.parallel import process_map
    from synthsurg.points import score as ps

    config = read_config(_config_path(args.path))
    subsets = config.selected(args.subset)
    entries = [v for s in subsets for v in s.videos]
    if not entries:
        raise InputError(f"{config.path}: no videos to score")
    names = [f"{v.case}/{v.video}" for v in entries]
    if len(set(names)) != len(names):
        raise InputError(f"{config.path}: a video id appears in more than one subset; choose one with --subset")
    videos = [ps.load_points_video(n, v.path) for n, v in zip(names, entries)]  # bad input before any work
    if args.predictions is not None:
        known = [f"{v.case}/{v.video}" for s in config.subsets for v in s.videos]
        preds = ps.read_predictions(args.predictions, names, known)
        source, make, desc = str(args.predictions), None, ""
    else:
        from synthsurg.trackers import get_point_tracker

        name = get_point_tracker(args.tracker).name  # an unknown tracker: one line before any work
        preds, source, desc = {}, f"tracker {name}", f"points [{name}]"
        make = functools.partial(get_point_tracker, args.tracker)
    work = functools.partial(_points_one, make_factory=make, mode=args.mode, rectify=config.is_to_rectify,
                             native_px=args.native_px, source=str(args.predictions) if args.predictions else "")
    frames = [v.tracks["occluded_left"].shape[1] for v in videos]
    with tqdm(total=sum(frames), desc=desc, unit="frame", file=sys.stderr,
              disable=args.quiet or make is None) as bar:  # scoring a file takes no time worth a bar
        done = process_map(work, [(v, preds.get(v.name)) for v in videos], args.jobs if make else 1,
                           lambda i, r: bar.update(frames[i]))
    errors = [e for _, errs, _, _ in done for e in errs]
    scores = [score for _, _, score, _ in done]
    if args.predictions is None and args.save_predictions:
        ps.write_predictions(args.save_predictions, {v.name: pred for v, (pred, _, _, _) in zip(videos, done)})
    total_scores = ps.overall(scores)
    print(ps.table(scores, total_scores, args.mode, args.native_px))
    for e in errors:
        print(f"error: {e}", file=sys.stderr)
    if args.json:
        out = ps.to_json(scores, total_scores, args.mode, args.native_px, source, errors,
                         tissue={v.name: t for v, (_, _, _, t) in zip(videos, done)},
                         presets=_presets(config.path.parent),
                         worst=ps.worst_video(scores, {v.name: pred for v, (pred, _, _, _) in zip(videos, done)},
                                              {v.name: v.tracks for v in videos}, args.mode))
        atomic_write_text(Path(args.json), json.dumps(out, indent=2) + "\n")
    return 3 if errors else 0


def _points_one(item, **kw):
    """One video of `points` (a worker's unit of work): its predictions, errors, scores, tissue-only scores."""
    from synthsurg.points.score import video_scores

    video, pred = item
    return video_scores(video, pred, **kw)


def _presets(root: Path) -> dict[str, str]:
    """CASE/VIDEO -> the preset it was generated with, from a generated dataset's manifest.json ({} otherwise)."""
    try:
        manifest = json.loads((root / "manifest.json").read_text(encoding="utf-8"))
        return {f"{v['case']}/{v['video']}": str(v["preset"]) for v in manifest["videos"]}
    except (OSError, ValueError, KeyError, TypeError):
        return {}


def cmd_report(args: argparse.Namespace) -> int:
    try:
        from synthsurg.report.build import build_report
    except ModuleNotFoundError as e:
        if e.name not in ("matplotlib", "PIL"):
            raise
        raise InputError(f"report needs {e.name}: pip install 'synthsurg[viz]'") from None

    page, _ = build_report(args.results, args.out, args.dataset)
    print(page)
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    from synthsurg.verify import verify

    path = Path(args.path)
    problems = verify(path.parent if path.is_file() else path)
    for p in problems:
        print(f"error: {p}", file=sys.stderr)
    if not problems:
        print(f"{args.path}: ok")
    return 1 if problems else 0


def cmd_export(args: argparse.Namespace) -> int:
    from synthsurg.points.export import export

    names = export(_config_path(args.path), args.format, args.out, args.resize, args.subset,
                   warn=lambda line: print(f"warning: {line}", file=sys.stderr))
    videos = "1 video" if len(names) == 1 else f"{len(names)} videos"
    print(f"{args.out}: {videos} with their point tracks, {args.format} format")
    return 0


def main(argv: list[str] | None = None) -> int:
    from synthsurg import __version__

    parser = argparse.ArgumentParser(prog="synthsurg", description=__doc__)
    parser.add_argument("--version", action="version", version=f"synthsurg {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    ev = sub.add_parser("evaluate", help="score a tracker on a SurgT-format dataset")
    ev.add_argument("path", type=Path, help="dataset folder or its config.yaml")
    ev.add_argument("--tracker", default="csrt", help="built-in name or module:Class (default: csrt)")
    ev.add_argument("--subset", choices=("validation", "test"), help="default: every subset with is_to_evaluate")
    ev.add_argument("--json", type=Path, help="write the scores as JSON here")
    ev.add_argument("--events", nargs="?", const="", metavar="ANNOTATIONS",
                    help="also break the scores down by event type: events_K.json beside the GT, or the annotations "
                         "folder of the SurgT event annotations (<Subset>/case_C_V_events.json)")
    ev.add_argument("--jobs", type=_jobs, default=default_jobs(), metavar="N",
                    help="score N videos at a time, in N processes (default: this machine's cores); the scores are "
                         "the same for any N")
    ev.add_argument("--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(func=cmd_evaluate)

    st = sub.add_parser("stats", help="the SurgT paper's case-description table for a dataset")
    st.add_argument("path", type=Path, help="dataset folder or its config.yaml")
    st.add_argument("--subset", choices=("validation", "test"))
    st.add_argument("--json", type=Path, help="write the numbers as JSON here")
    st.set_defaults(func=cmd_stats)

    pv = sub.add_parser("preview", help="contact sheet PNG and animated GIF per video, with the GT boxes; "
                        "for datasets generated here also a 3D view of the scene (pyvista)")
    pv.add_argument("path", type=Path, help="dataset folder or its config.yaml")
    pv.add_argument("--out", type=Path, help="write here (default: into each video folder)")
    pv.set_defaults(func=cmd_preview)

    sc = sub.add_parser("scenarios", help="known-answer datasets for the metrics, each with its paired tracker")
    sc.add_argument("--list", action="store_true", help="list the scenarios and their closed-form answers")
    sc.add_argument("--run", metavar="NAME", help="build and score one scenario (or all)")
    sc.add_argument("--out", type=Path, help="where --run writes the datasets")
    sc.set_defaults(func=cmd_scenarios)

    pt = sub.add_parser("points", help="score point tracks (a predictions file or a point tracker) against the "
                        "dataset's exact tracks (tracks.npz): TAP-Vid AJ, <delta avg, OA; STIR delta_avg in 2D and 3D")
    pt.add_argument("path", type=Path, help="dataset folder or its config.yaml (generated with --tracks N)")
    src = pt.add_mutually_exclusive_group(required=True)
    src.add_argument("--predictions", type=Path, metavar="FILE.npz",
                     help="predicted tracks: CASE/VIDEO/points_left [Q, T, 2], CASE/VIDEO/occluded_left [Q, T], "
                          "optionally CASE/VIDEO/points_right (see synthsurg/points/score.py)")
    src.add_argument("--tracker", metavar="NAME|module:Class",
                     help="a streaming point tracker: points-static, points-oracle, points-lk, or module:Class")
    pt.add_argument("--mode", choices=("first", "strided"), default="first",
                    help="queries: each track's first visible frame (default), or every 5 frames (TAP-Vid strided)")
    pt.add_argument("--native-px", action="store_true", help="TAP-Vid thresholds in native pixels (default: at 256x256)")
    pt.add_argument("--subset", choices=("validation", "test"), help="default: every subset with is_to_evaluate")
    pt.add_argument("--json", type=Path, help="write the scores as JSON here")
    pt.add_argument("--save-predictions", type=Path, metavar="FILE.npz",
                    help="with --tracker: write its predictions in the --predictions layout")
    pt.add_argument("--jobs", type=_jobs, default=default_jobs(), metavar="N",
                    help="track and score N videos at a time, in N processes (default: this machine's cores); the "
                         "scores are the same for any N")
    pt.add_argument("--quiet", action="store_true", help="no progress bar")
    pt.set_defaults(func=cmd_points)

    rp = sub.add_parser("report", help="an HTML report of result files (evaluate --json, points --json): EAO curves, "
                        "accuracy-robustness plots, per-case and per-event bars, TAP-Vid curves, a sortable table and, "
                        "with --dataset, an overlay clip of each tracker's worst video")
    rp.add_argument("results", type=Path, nargs="+", metavar="RESULT.json")
    rp.add_argument("--out", type=Path, required=True, help="folder for index.html and its img/ (made if missing)")
    rp.add_argument("--dataset", type=Path, help="the dataset the boxes were scored on: adds the overlay clips")
    rp.set_defaults(func=cmd_report)

    vf = sub.add_parser("verify", help="self-checks of a generated dataset (checksums, GT consistency)")
    vf.add_argument("path", type=Path, help="dataset folder")
    vf.set_defaults(func=cmd_verify)

    ex = sub.add_parser("export", help="write a generated dataset's videos and exact point tracks (tracks.npz) "
                        "as TAP-Vid, Kubric (CoTracker), TAPVid-3D or STIR data")
    ex.add_argument("path", type=Path, help="dataset folder or its config.yaml (made with generate --tracks N)")
    ex.add_argument("--format", required=True, choices=("tapvid", "kubric", "tapvid3d", "stir"))
    ex.add_argument("--out", type=Path, required=True,
                    help="new file (tapvid: the pickle) or folder (kubric, tapvid3d, stir) to write")
    ex.add_argument("--resize", type=int, metavar="S", help="tapvid, kubric: frames resized to S x S (e.g. 256)")
    ex.add_argument("--subset", choices=("validation", "test"),
                    help="default: every subset with is_to_evaluate, as points scores; videos are named CASE_VIDEO")
    ex.set_defaults(func=cmd_export)

    from synthsurg.generate_cli import add_generate_parser
    add_generate_parser(sub)

    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except InputError as e:
        print(f"error: {' '.join(str(e).splitlines())}", file=sys.stderr)  # one line, whatever the message holds
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
