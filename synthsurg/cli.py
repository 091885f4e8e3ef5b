"""Command line: `python -m synthsurg {generate, evaluate} ...`; bad input -> one line, exit 2."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from synthsurg.errors import InputError


def _config_path(path: Path) -> Path:
    path = Path(path)
    if path.is_dir():
        path = path / "config.yaml"
    if not path.is_file():
        raise InputError(f"{path}: file not found (give a dataset folder or its config.yaml)")
    return path


def cmd_evaluate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from synthsurg.surgt.format import read_config
    from synthsurg.surgt.report import evaluate_subset, table, to_json
    from synthsurg.trackers import get_tracker

    config = read_config(_config_path(args.path))
    factory = get_tracker(args.tracker)
    subsets = [s for s in config.subsets if (s.name == args.subset if args.subset else s.is_to_evaluate)]
    if args.subset and not subsets:
        raise InputError(f"{config.path}: no subset {args.subset!r}")
    results = []
    for subset in subsets:
        with tqdm(total=None, desc=f"{subset.name} [{factory.name}]", unit="frame", file=sys.stderr,
                  disable=args.quiet) as bar:
            result = evaluate_subset(config, subset, factory, on_frame=lambda: bar.update())
        results.append(result)
        print(table(result))
        for e in result.tracker_errors:
            print(f"error: {e}", file=sys.stderr)
    if args.json:
        Path(args.json).write_text(json.dumps(to_json(results), indent=2) + "\n")
    return 3 if any(r.tracker_errors for r in results) else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="synthsurg", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    ev = sub.add_parser("evaluate", help="score a tracker on a SurgT-format dataset")
    ev.add_argument("path", type=Path, help="dataset folder or its config.yaml")
    ev.add_argument("--tracker", default="csrt", help="built-in name or module:Class (default: csrt)")
    ev.add_argument("--subset", choices=("validation", "test"), help="default: every subset with is_to_evaluate")
    ev.add_argument("--json", type=Path, help="write the scores as JSON here")
    ev.add_argument("--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(func=cmd_evaluate)

    from synthsurg.generate_cli import add_generate_parser
    add_generate_parser(sub)

    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
