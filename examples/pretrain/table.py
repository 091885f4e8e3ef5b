"""Markdown rows from `python -m synthsurg evaluate --json` files: the table of docs/pretraining.md.

    python -m examples.pretrain.table LABEL=scores.json [LABEL=scores.json ...]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def row(label: str, path: Path) -> str:
    d = json.loads(Path(path).read_text())["test"]
    return f"| {label} | {d['eao']:.3f} | {d['rob_2d']:.3f} | {d['acc_2d']:.3f} |"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or any("=" not in a for a in args):
        print("usage: python -m examples.pretrain.table LABEL=scores.json ...", file=sys.stderr)
        return 2
    print("| tracker | EAO | Rob 2D | Acc 2D |\n|---|---|---|---|")
    for a in args:
        label, _, path = a.partition("=")
        if not Path(path).is_file():
            print(f"error: {path}: file not found", file=sys.stderr)
            return 2
        print(row(label, Path(path)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
