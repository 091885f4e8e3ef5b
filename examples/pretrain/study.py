"""The pretraining study, one resumable command (docs/pretraining.md):

    python -m examples.pretrain.study --out DIR [--smoke] [--device cpu|cuda] [--variant V]

Every render, training run and score is a step whose output is written atomically under DIR and skipped
when a rerun finds it, so the command resumes where it stopped; `--report-only` writes the report from
the steps finished so far. DIR gets commit.txt (each commit that ran steps there, one a line), specs/
(every derived preset YAML; each set's spec.yaml lies in its folder), sets/ (the renders), models/,
steps/ (one JSON per step), results.json, results.md and the plots.

Pre-registered contrasts (on the test set's per-video AJ; 95 % hierarchical-bootstrap CIs over videos
and seeds; a gain is claimed only where the CI excludes 0):
  C1  self-supervised (contrastive random walk) - random init
  C1b self-supervised (known synthetic warps) - random init: the second objective
  C2  supervised on exact GT tracks - random init (the positive control)
  share  C1 / C2 and C1b / C2: the part of the supervised gain that self-supervision recovers
  C3  domain shift: self-supervised on the generic `default` preset - on the test presets (same video
      count and budget), on the in-domain test presets and on the hold-out preset
  scaling  self-supervised at three training-set sizes
  ablations  self-supervised with one generator feature off (image formation, instruments, organs,
      deformation, domain randomisation) - with it on (same scenes, same count and budget), on the whole
      test set and on the hold-out preset
Seeds: a pilot of PILOT_SEEDS per learned arm measures each arm's between-seed SD sigma of validation AJ;
the arm then gets n = ceil(15.7 sigma^2 / 0.02^2) seeds (at most --max-seeds), and the steps that train
the known-warp arm (scaling, C3, ablations) get that arm's n.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
TEST_PRESETS = ("rigid-cadaver", "kidney-probe", "nephrectomy-lowres", "handheld-abdomen", "beating-heart")
HOLDOUT = "beating-heart"
TRAIN_PRESETS = tuple(p for p in TEST_PRESETS if p != HOLDOUT)
SHIFT_PRESET = "default"
ABLATIONS = {  # generator feature -> the spec keys that turn it off
    "image formation": {"optics": {"vignetting": 0.0, "noise_levels": 0.0, "auto_exposure": False, "smoke": 0.0,
                                   "interlace": False, "motion_blur_px": 0.0}},
    "instruments": {"tools": {"passes_per_min": 0}},
    "organs": {"organs": {"solid": 0, "bowel": 0, "fat": 0, "fascia": 0}},
    "deformation": {"motion": {"rigid": True}},
    "domain randomisation": {"organs": {"hue_deg": [-4.0, -4.0], "saturation": [1.0, 1.0], "gloss": [1.3, 1.3],
                                        "vessel_density": [1.0, 1.0]}},
}
DELTA_AJ = 0.02
OBJECTIVES = {"supervised": "supervised", "selfsup": "crw", "warp": "warp"}  # learned arm -> its objective
# the self-supervised arm that the scaling, ablation and domain-shift steps train: the known-warp one, chosen
# after the pilot, where the random walk never left its initial weights (docs/pretraining.md says so)
FEATURE_ARM = "warp"
POLL_S = 30.0  # how often a process waiting for another's pilot run looks again
SEEDS = {"test": 100, "val": 200, "train": 300, "shift": 400}  # + preset index; disjoint sets


@dataclass(frozen=True)
class Plan:
    resolution: str = "160x128"
    frames: int = 120  # test and validation clips
    train_frames: int = 60  # training clips (every training set)
    tracks: int = 320
    spp: int = 1
    test_presets: tuple[str, ...] = TEST_PRESETS
    train_presets: tuple[str, ...] = TRAIN_PRESETS
    test_per_preset: int = 8
    val_per_preset: int = 1
    train_per_preset: int = 3  # the training pool; smaller sizes are its first videos per preset
    scaling_per_preset: tuple[int, ...] = (1, 2, 3)
    ablation_per_preset: int = 2  # the ablation and domain-shift sets, against the pool's first 2 per preset
    pilot_seeds: int = 2
    max_seeds: int = 10
    max_steps: int = 500
    eval_every: int = 100
    patience: int = 2
    long_steps: int = 3000  # the budget check: the main trained arms again, up to this many steps
    long_patience: int = 3
    long_seeds: int = 3
    batch: int = 4
    real_pairs: int = 10  # real-clip proxies: stereo pairs used, warped frames
    real_warp_frames: int = 24


SMOKE = Plan(resolution="128x96", frames=8, train_frames=8, tracks=24, test_presets=("rigid-cadaver", HOLDOUT),
             train_presets=("rigid-cadaver",), test_per_preset=1, val_per_preset=1, train_per_preset=1,
             scaling_per_preset=(1,), ablation_per_preset=1, pilot_seeds=2, max_seeds=1, max_steps=2,
             eval_every=1, patience=1, long_steps=3, long_patience=1, long_seeds=1, batch=2, real_pairs=2,
             real_warp_frames=4)


def atomic_json(path: Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True))
    tmp.replace(path)


def log(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


class Study:
    def __init__(self, out: Path, plan: Plan, device: str = "cpu", variant: str | None = None,
                 real_clip: Path | None = None):
        self.out, self.plan, self.device, self.variant = Path(out), plan, device, variant
        self.real_clip = real_clip
        self.work_done = 0  # steps actually run (not skipped) in this process
        self.held_elsewhere: list[str] = []  # units another process of this study was running
        self._cache: dict = {}
        self._locks: dict[str, object] = {}

    def claim(self, unit: str) -> bool:
        """Take the lock of one unit of work (a learned run or a baseline) for this process; False when
        another process of the study holds it (it runs the unit, and this one moves on)."""
        if unit in self._locks:
            return True
        (self.out / "steps").mkdir(parents=True, exist_ok=True)
        f = open(self.out / "steps" / f".{unit}.lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            self.held_elsewhere.append(unit)
            log(f"{unit}: another process of the study is running it")
            return False
        self._locks[unit] = f  # released when the process ends
        return True

    def done(self, *steps: str) -> bool:
        return all((self.out / "steps" / f"{name}.json").is_file() for name in steps)

    # -- steps ------------------------------------------------------------------------------------
    def step(self, name: str, fn):
        path = self.out / "steps" / f"{name}.json"
        if path.is_file():
            return json.loads(path.read_text())
        log(f"step {name}")
        t0 = time.perf_counter()
        result = fn()
        result["seconds"] = round(time.perf_counter() - t0, 1)
        atomic_json(path, result)
        self.work_done += 1
        return result

    # -- renders ----------------------------------------------------------------------------------
    def spec_yaml(self, preset: str, ablation: str | None) -> str:
        """A preset name, or the path of a derived YAML (in DIR/specs/) with one feature off."""
        if ablation is None:
            return preset
        import yaml

        path = self.out / "specs" / f"{preset}--no-{ablation.replace(' ', '-')}.yaml"
        if not path.is_file():
            path.parent.mkdir(parents=True, exist_ok=True)
            body = {"mix": [preset], **ABLATIONS[ablation]}
            tmp = path.with_name(path.name + ".tmp")
            tmp.write_text(f"# {preset} with {ablation} off (examples.pretrain.study)\n" + yaml.safe_dump(body))
            tmp.replace(path)
        return str(path)

    def render(self, set_name: str, preset: str, seed: int, n: int, ablation: str | None = None,
               frames: int | None = None) -> Path:
        """DIR/sets/SET/PRESET: n videos of one preset, rendered by the public CLI into a temporary folder
        and renamed when complete."""
        final = self.out / "sets" / set_name / preset
        if final.is_dir():
            return final
        final.parent.mkdir(parents=True, exist_ok=True)
        with open(final.parent / f".{preset}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # another process of this study may be rendering it
            if not final.is_dir():
                self._render(final, set_name, preset, seed, n, ablation, frames)
        return final

    def _render(self, final: Path, set_name: str, preset: str, seed: int, n: int, ablation: str | None,
                frames: int | None) -> None:
        spec = self.spec_yaml(preset, ablation)
        tmp = final.with_name(f".tmp-{preset}")
        if tmp.exists():
            shutil.rmtree(tmp)  # a render of this study that did not finish
        p = self.plan
        cmd = [sys.executable, "-m", "synthsurg", "generate", "--n", str(n), "--videos-per-case", "4", "--preset", spec,
               "--resolution", p.resolution, "--frames", str(frames or p.frames), "--spp", str(p.spp), "--tracks", str(p.tracks),
               "--seed", str(seed), "--out", str(tmp), "--quiet"]
        if self.variant:
            cmd += ["--variant", self.variant]
        log(f"render {set_name}/{preset} ({n} videos)")
        t0 = time.perf_counter()
        subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
        tmp.rename(final)
        atomic_json(self.out / "steps" / f"render-{set_name}-{preset}.json",
                    {"command": cmd[1:], "videos": n, "seconds": round(time.perf_counter() - t0, 1)})
        self.work_done += 1

    def set_folders(self, set_name: str) -> list[tuple[str, Path]]:
        p = self.plan
        if set_name in ("test", "val"):
            presets, n = p.test_presets, p.test_per_preset if set_name == "test" else p.val_per_preset
            return [(pr, self.render(set_name, pr, SEEDS[set_name] + TEST_PRESETS.index(pr), n)) for pr in presets]
        if set_name == "train":
            return [(pr, self.render("train", pr, SEEDS["train"] + TEST_PRESETS.index(pr), p.train_per_preset,
                                     frames=p.train_frames)) for pr in p.train_presets]
        if set_name == "shift":
            n = p.ablation_per_preset * len(p.train_presets)
            return [(SHIFT_PRESET, self.render("shift", SHIFT_PRESET, SEEDS["shift"], n, frames=p.train_frames))]
        if set_name.startswith("no-"):
            abl = set_name[3:].replace("-", " ")
            return [(pr, self.render(set_name, pr, SEEDS["train"] + TEST_PRESETS.index(pr), p.ablation_per_preset, abl,
                                     p.train_frames)) for pr in p.train_presets]
        raise ValueError(set_name)

    def videos(self, set_name: str, per_preset: int | None = None) -> list[tuple[str, Path]]:
        """(PRESET/CASE/VIDEO, folder) of a set, the first per_preset of each preset's videos."""
        from examples.pretrain.data import video_folders

        out = []
        for preset, folder in self.set_folders(set_name):
            vs = video_folders(folder)
            out += [(f"{preset}/{n}", f) for n, f in (vs[:per_preset] if per_preset else vs)]
        return out

    def labelled(self, set_name: str, per_preset: int | None = None):
        from examples.pretrain.data import read_labelled

        key = ("lab", set_name, per_preset)
        if key not in self._cache:
            self._cache[key] = [read_labelled(n, f) for n, f in self.videos(set_name, per_preset)]
        return self._cache[key]

    def frames_only(self, set_name: str, per_preset: int | None = None):
        """Left-view frames of a set's videos, read without any ground-truth file (the self-supervised arm)."""
        from examples.pretrain.data import read_frames_left

        key = ("frames", set_name, per_preset)
        if key not in self._cache:
            self._cache[key] = [read_frames_left(f) for _, f in self.videos(set_name, per_preset)]
        return self._cache[key]

    def points_videos(self, set_name: str):
        from synthsurg.points.score import load_points_video

        key = ("pv", set_name)
        if key not in self._cache:
            self._cache[key] = list(zip(self.labelled(set_name),
                                        [load_points_video(n, f) for n, f in self.videos(set_name)]))
        return self._cache[key]

    # -- arms -------------------------------------------------------------------------------------
    def baseline(self, name: str) -> dict:
        """A classical or reference row: its parameters tuned on val (mean AJ), then scored on test."""
        from examples.pretrain import evaluate as ev
        from examples.pretrain import flow_trackers as ft
        from examples.pretrain.model import IdentityFeatures
        from synthsurg.format.tracker import PointTrackerFactory
        from synthsurg.trackers import get_point_tracker
        from synthsurg.trackers.points import LKPointTracker

        def run():
            if name == "identity":
                net = IdentityFeatures()
                head, val, _ = ev.tune_head(net, self.labelled("val"))
                return {"params": asdict(head), "val_aj": val, "test": ev.score_head(net, self.labelled("test"), head)}
            if name in ("points-static", "points-oracle", "points-lk"):
                return {"params": {"built-in defaults": True}, "test": ev.score_factory(get_point_tracker(name),
                                                                                        self.points_videos("test"))}
            if name == "lk-tuned":
                grid = [{"win_px": w, "fb_threshold_px": fb} for w in (15, 21, 31) for fb in (0.5, 1.0, 2.0, 4.0)]
                cls = LKPointTracker
            else:
                grid = [{"fb_threshold_px": fb} for fb in (0.5, 1.0, 2.0, 4.0)]
                cls = {"dis": ft.DISPointTracker, "farneback": ft.FarnebackPointTracker, "rlof": ft.RLOFPointTracker}[name]

            def fac(kw):
                return PointTrackerFactory(name, lambda l, r, q, ctx: cls(l, r, q, **kw))

            val = {}
            for lab, pv in self.points_videos("val"):  # video-major, so the flow cache serves every grid point
                for i, kw in enumerate(grid):
                    val.setdefault(i, []).append(ev.score_factory(fac(kw), [(lab, pv)])[lab.name]["aj"])
            best = max(val, key=lambda i: np.mean(val[i]))
            return {"params": grid[best], "val_aj": float(np.mean(val[best])),
                    "val_grid": [{**grid[i], "val_aj": float(np.mean(v))} for i, v in val.items()],
                    "test": ev.score_factory(fac(grid[best]), self.points_videos("test"))}

        if not self.done(f"baseline-{name}") and not self.claim(f"baseline-{name}"):
            return None
        return self.step(f"baseline-{name}", run)

    def train_set_data(self, arm: str, train_set: str, per_preset: int | None):
        return self.labelled(train_set, per_preset) if arm == "supervised" else self.frames_only(train_set, per_preset)

    def tag(self, arm: str, seed: int | str, train_set: str = "train", per_preset: int | None = None,
            long: bool = False) -> str:
        """A learned run's name (of its model and steps; report.TAG parses it); seed "*" globs all seeds."""
        return (f"{arm}-{train_set}{'' if per_preset is None else f'-{per_preset}pp'}"
                f"{f'-{self.plan.long_steps}steps' if long else ''}-s{seed}")

    def learned(self, arm: str, seed: int, train_set: str = "train", per_preset: int | None = None,
                long: bool = False) -> dict | None:
        """Train (or, for `random`, only initialise) one encoder, tune its head on val, score it on test;
        long: with the budget check's step cap and patience. None when another process of the study is
        running it."""
        from examples.pretrain import evaluate as ev
        from examples.pretrain.model import HeadConfig, load_checkpoint, n_parameters, save_checkpoint
        from examples.pretrain.train import TrainConfig, init_encoder, train

        if train_set == "train" and per_preset == self.plan.train_per_preset:
            per_preset = None  # the whole pool
        p = self.plan
        steps, patience = (p.long_steps, p.long_patience) if long else (p.max_steps, p.patience)
        tag = self.tag(arm, seed, train_set, per_preset, long)
        ckpt = self.out / "models" / f"{tag}.pt"
        if not self.done(f"train-{tag}", f"score-{tag}") and not self.claim(tag):
            return None

        def fit():
            if arm == "random":
                net, curves = init_encoder(seed), {}
            else:
                cfg = TrainConfig(OBJECTIVES[arm], seed, batch=p.batch,
                                  max_steps=steps, eval_every=p.eval_every, patience=patience,
                                  device=self.device)
                net, curves = train(cfg, self.train_set_data(arm, train_set, per_preset), self.labelled("val"), log)
                net = net.cpu()
            save_checkpoint(ckpt, net, HeadConfig(), {"arm": arm, "seed": seed, "train_set": train_set,
                                                      "per_preset": per_preset, "max_steps": steps})
            return {"curves": curves, "n_parameters": n_parameters(net), "checkpoint": ckpt.name,
                    "train_videos": 0 if arm == "random" else len(self.videos(train_set, per_preset))}

        fitted = self.step(f"train-{tag}", fit)

        def score():
            net, _, meta = load_checkpoint(ckpt)
            head, val, _ = ev.tune_head(net, self.labelled("val"))
            save_checkpoint(ckpt, net, head, meta)
            return {"head": asdict(head), "val_aj": val, "test": ev.score_head(net, self.labelled("test"), head)}

        scored = self.step(f"score-{tag}", score)
        return {**fitted, **scored, "tag": tag}

    # -- the whole study --------------------------------------------------------------------------
    def seeds_for(self, arms_runs: dict[str, list[dict]]) -> dict[str, tuple[float, int]]:
        """{arm: (between-seed SD of its pilot's validation AJ, the seeds it needs, within the plan's bounds)}."""
        from examples.pretrain.stats import seeds_needed

        p, out = self.plan, {}
        for arm, runs in arms_runs.items():
            v = [r["val_aj"] for r in runs if r is not None]
            sigma = float(np.std(v, ddof=1)) if len(v) > 1 else 0.0
            out[arm] = sigma, min(max(seeds_needed(sigma, DELTA_AJ), p.pilot_seeds), p.max_seeds)
        return out

    def run(self, part: str = "all") -> None:
        """Every step, most important first. Several processes can share one study folder: each skips the
        learned runs and baselines another one holds, and waits for a set another one is rendering. part
        `selfsup`, `warp` or `supervised`: only that arm's pilot seeds; `main`: everything else."""
        p = self.plan
        self.out.mkdir(parents=True, exist_ok=True)
        seen = (self.out / "commit.txt").read_text().splitlines() if (self.out / "commit.txt").is_file() else []
        if (commit := git_commit()) not in seen:  # every commit that ran steps here, the renders' first
            (self.out / "commit.txt").write_text("".join(f"{c}\n" for c in seen + [commit]))
        atomic_json(self.out / "plan.json", asdict(p))
        if part in ("selfsup", "warp", "supervised"):
            for s in range(p.pilot_seeds):
                self.learned(part, s)
            return
        self.labelled("test"), self.labelled("val")
        for b in ("points-static", "points-oracle", "points-lk"):
            self.baseline(b)
        arms = ("random",) + (("supervised", "selfsup", "warp") if part == "all" else ())
        main = {arm: [] for arm in arms}
        for s in range(p.pilot_seeds):  # seed-major: C1 and C2 are complete after each round
            for arm in arms:
                main[arm].append(self.learned(arm, s))
        for b in ("identity", "lk-tuned", "dis", "farneback"):
            self.baseline(b)
        while any(r is None for runs in main.values() for r in runs):  # the seed count needs every pilot run
            time.sleep(POLL_S)  # another process is running one; take it over if that process has gone
            main = {arm: [self.learned(arm, s) for s in range(p.pilot_seeds)] for arm in arms}
        if self.real_clip is not None and all((self.out / "steps" / f"score-{a}-train-s0.json").is_file()
                                              for a in ("random", "supervised", "selfsup", "warp")):
            self.step("real-proxies", lambda: self.real_proxies())
        need = self.seeds_for(main)
        log("between-seed SD of val AJ -> seeds: " + ", ".join(f"{a} {sd:.4f} -> {n}" for a, (sd, n) in need.items()))
        n_of = {arm: need.get(arm, (0.0, p.pilot_seeds))[1] for arm in ("random", "supervised", "selfsup", "warp")}
        seeds = range(n_of[FEATURE_ARM])  # the feature arm's seeds for every contrast it trains
        for s in seeds:  # which synthetic data helps: each ablation and C3 against the pool's same-size slice
            self.learned(FEATURE_ARM, s, per_preset=p.ablation_per_preset)
            for abl in ABLATIONS:
                self.learned(FEATURE_ARM, s, "no-" + abl.replace(" ", "-"))
            self.learned(FEATURE_ARM, s, "shift")
        for arm, n in n_of.items():  # the main arms' seeds past the pilot's
            for s in range(p.pilot_seeds, n):
                self.learned(arm, s)
        for k in p.scaling_per_preset:  # the data-scaling curve's other sizes
            if k not in (p.train_per_preset, p.ablation_per_preset):
                for s in seeds:
                    self.learned(FEATURE_ARM, s, per_preset=k)
        self.baseline("rlof")
        for s in range(p.long_seeds):  # the budget check: do C2 and C1b grow with training run to convergence?
            for arm in ("supervised", "warp"):
                self.learned(arm, s, long=True)
        for s in range(p.pilot_seeds):  # the one ablation whose CI excluded 0 at the registered budget, again
            self.learned(FEATURE_ARM, s, per_preset=p.ablation_per_preset, long=True)
            self.learned(FEATURE_ARM, s, "no-domain-randomisation", long=True)
        long_scored = [f"score-{self.tag(a, 0, long=True)}" for a in ("supervised", "warp")]
        if self.real_clip is not None and self.done(*long_scored):
            self.step("real-proxies-long", lambda: self.real_proxies(long=True))

    def real_proxies(self, long: bool = False) -> dict:
        """The real-clip proxies of each main arm's best validation seed (long: the budget check's runs)."""
        from examples.pretrain.real_proxies import run_proxies

        ckpts = {}
        for arm in ("supervised", "warp") if long else ("random", "supervised", "selfsup", "warp"):
            runs = {f.stem[len("score-"):]: json.loads(f.read_text())["val_aj"]
                    for f in (self.out / "steps").glob(f"score-{self.tag(arm, '*', long=long)}.json")}
            if runs:
                name = f"{arm} ({self.plan.long_steps} steps)" if long else arm
                ckpts[name] = self.out / "models" / f"{max(runs, key=runs.get)}.pt"
        return run_proxies(self.real_clip, ckpts, self.plan.real_pairs, self.plan.real_warp_frames)


def git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True,
                               text=True, check=True).stdout.strip()
        return out.strip() + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m examples.pretrain.study", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True, help="study folder (created; rerun to resume)")
    ap.add_argument("--smoke", action="store_true", help="every step on tiny data (minutes)")
    ap.add_argument("--device", default="cpu", help="torch device for training: cpu (default) or cuda")
    ap.add_argument("--variant", help="Mitsuba variant for the renders (e.g. cuda_ad_rgb), passed to generate")
    ap.add_argument("--real-clip", type=Path, default=ROOT / "tests" / "format" / "real_clip",
                    help="real stereo clip folder (video.mp4, calibration.yaml) for the proxies")
    ap.add_argument("--max-seeds", type=int, help="cap on the seeds per arm (default: the plan's)")
    ap.add_argument("--jobs", type=int, default=1,
                    help="processes sharing the study's steps (default 1; each takes the runs no other one holds)")
    ap.add_argument("--threads", type=int, help="torch threads per process (default: the cores / --jobs)")
    ap.add_argument("--report-only", action="store_true", help="only write the report from the finished steps")
    ap.add_argument("--part", choices=("all", "main", "selfsup", "warp", "supervised"), default="all",
                    help="run a share of the steps, for processes at once (selfsup, warp, supervised: that arm's pilot "
                         "seeds; main: the rest)")
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f"--jobs {args.jobs}: must be at least 1")
    import torch

    torch.set_num_threads(args.threads or max(1, (os.cpu_count() or 1) // args.jobs))
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        print(f"error: --device {args.device}: torch sees no CUDA device", file=sys.stderr)
        return 2
    plan = SMOKE if args.smoke else Plan()
    if args.max_seeds:
        plan = replace(plan, max_seeds=args.max_seeds)
    study = Study(args.out, plan, args.device, args.variant, args.real_clip)
    t0 = time.perf_counter()
    helpers = []
    if not args.report_only and args.jobs > 1:  # the same command in jobs - 1 more processes, one step each at a time
        rest = list(argv if argv is not None else sys.argv[1:])
        cmd = [sys.executable, "-m", "examples.pretrain.study", *rest, "--jobs", "1",
               "--threads", str(args.threads or max(1, (os.cpu_count() or 1) // args.jobs))]
        helpers = [subprocess.Popen(cmd, cwd=ROOT) for _ in range(args.jobs - 1)]
    if not args.report_only:
        study.run(args.part)
        failed = [h.args for h in helpers if h.wait() != 0]
        if failed:
            print(f"error: {len(failed)} of the study's other processes failed (their log is above)", file=sys.stderr)
            return 1
        if helpers:
            study.run(args.part)  # anything a process skipped while another held it is finished now
    from examples.pretrain.report import write_report

    write_report(args.out)
    log(f"done in {time.perf_counter() - t0:.0f} s ({study.work_done} steps run)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
