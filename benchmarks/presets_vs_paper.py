"""Each case preset against the SurgT paper's matching case: dataset statistics and CSRT scores.

Renders `--videos` videos of `--frames` frames per preset at its native resolution (or
`--resolution`), runs `stats` and CSRT on them, and prints measured next to paper values.

    python benchmarks/presets_vs_paper.py [--presets rigid-cadaver ...] [--frames 250] [--videos 1] [--out DIR]
        [--paper PATH]   # default: benchmarks/reference/surgt_paper_figures.yaml
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import yaml

from synthsurg.pipeline import generate
from synthsurg.spec import load_preset
from synthsurg.format.surgt import read_config
from synthsurg.surgt.report import evaluate_subset
from synthsurg.surgt.stats import subset_stats
from synthsurg.trackers import get_tracker

# the SurgT paper's figures, in the repository with their source (benchmarks/reference/README.md)
PAPER = Path(__file__).resolve().parent / "reference" / "surgt_paper_figures.yaml"
# preset -> (subset, case) of the paper whose description it imitates
MATCH = {"rigid-cadaver": ("test", "case_1"), "kidney-probe": ("validation", "case_2"),
         "nephrectomy-lowres": ("validation", "case_3"), "beating-heart": ("test", "case_4"),
         "handheld-abdomen": ("test", "case_5")}
# ncc: zero-mean TM_CCOEFF_NORMED; ncc_ccorr: non-zero-mean TM_CCORR_NORMED (docs/presets.md: the paper's NCC, whose
# definition it does not give, fits the second; both are printed against its one value)
STATS = ("vel_2d_px_per_frame", "vel_3d_mm_per_frame", "distance_range_mm", "ignore_pct", "discontinuities", "ncc",
         "ncc_ccorr")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--paper", type=Path, default=PAPER)
    ap.add_argument("--presets", nargs="+", default=list(MATCH))
    ap.add_argument("--frames", type=int, default=250)
    ap.add_argument("--videos", type=int, default=1)
    ap.add_argument("--resolution")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    paper = yaml.safe_load(args.paper.read_text())
    root = args.out or Path(tempfile.mkdtemp())
    print("| preset (paper case) | res | " + " | ".join(STATS) + " | CSRT rob_2d | CSRT acc_2d | render s |")
    print("|---" * (len(STATS) + 5) + "|")
    for name in args.presets:
        over = {"video.n_frames": args.frames}
        if args.resolution:
            w, h = (int(x) for x in args.resolution.split("x"))
            over.update({"video.width_px": w, "video.height_px": h})
        spec = load_preset(name, over)
        t0 = time.perf_counter()
        out = root / name
        generate(spec, out, n=args.videos, seed=args.seed, per_case=args.videos, overwrite=True, progress=False)
        t_render = time.perf_counter() - t0
        config = read_config(out / "config.yaml")
        subset = next(s for s in config.subsets if s.videos)
        st = dataclasses.asdict(subset_stats(subset)["overall"])
        scores = evaluate_subset(config, subset, get_tracker("csrt")).scores.stats
        sub, case = MATCH[name]
        ref = paper["dataset_characteristics"][sub][case]
        csrt = paper.get("csrt_test_cases", {}).get(case) if sub == "test" else None
        cells = [f"{st[k]:.3f} ({ref['ncc']})" if k == "ncc_ccorr" else f"{st[k]:.2f} ({ref[k]})" for k in STATS]
        rob = f"{scores.rob_2d:.3f}" + (f" ({csrt['rob_2d']})" if csrt else " (-)")
        acc = f"{scores.acc:.3f}" + (f" ({csrt['acc_2d']})" if csrt else " (-)")
        print(f"| {name} ({sub} {case}) | {spec.video.width_px}x{spec.video.height_px} | " + " | ".join(cells)
              + f" | {rob} | {acc} | {t_render:.0f} |", flush=True)


if __name__ == "__main__":
    main()
