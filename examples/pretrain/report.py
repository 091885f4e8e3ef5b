"""The study's report from its finished steps: DIR/results.json, DIR/results.md and the plots
(DIR/pretraining_scaling.png, _ablations.png, _curves.png). Whatever has not finished is listed as
missing, never guessed."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from examples.pretrain import stats
from examples.pretrain.study import FEATURE_ARM

BASELINES = {"points-oracle": "oracle (GT replay)", "points-static": "static", "points-lk": "points-lk (built-in)",
             "lk-tuned": "LK (tuned on val)", "dis": "DIS flow + FB check", "farneback": "Farneback flow + FB check",
             "rlof": "RLOF flow + FB check", "identity": "identity features + head"}
LEARNED = {"random": "random init + head", "selfsup": "self-supervised (CRW) + head",
           "warp": "self-supervised (known warps) + head", "supervised": "supervised + head"}
SELFSUP_ARMS = ("selfsup", "warp")  # checkpoints/selfsup.pt is the one of the better mean validation AJ
HOLDOUT_PREFIX = "beating-heart/"
MAIN = re.compile(r"^[a-z]+/train(/\d+steps)?$")  # a main arm's row, at either budget
TAG = re.compile(r"^score-(random|selfsup|warp|supervised)-(.+?)(?:-(\d+)pp)?(?:-(\d+)steps)?-s(\d+)$")


def _matrix(runs: list[dict], names: list[str], key: str) -> np.ndarray:
    return np.array([[r["test"][n][key] for n in names] for r in runs], float)


def load_rows(steps: Path) -> tuple[dict, list[str]]:
    """{row id: {label, runs (one per seed), ...}} and the test video names (sorted)."""
    rows: dict = {}
    for name, label in BASELINES.items():
        f = steps / f"baseline-{name}.json"
        if f.is_file():
            r = json.loads(f.read_text())
            rows[name] = {"label": label, "runs": [r], "params": r.get("params")}
    groups: dict = {}
    for f in sorted(steps.glob("score-*.json")):
        m = TAG.match(f.stem)
        if not m:
            continue
        arm, train_set, pp, n_steps, seed = m.group(1), m.group(2), m.group(3), m.group(4), int(m.group(5))
        rid = f"{arm}/{train_set}" + (f"/{pp}pp" if pp else "") + (f"/{n_steps}steps" if n_steps else "")
        r = json.loads(f.read_text())
        tf = steps / f"train-{f.stem[len('score-'):]}.json"
        if tf.is_file():
            r["fit"] = json.loads(tf.read_text())
        groups.setdefault(rid, {})[seed] = r
    for rid, by_seed in groups.items():
        arm = rid.split("/")[0]
        label = LEARNED[arm] + ("" if rid.endswith("/train") else f" [{rid.split('/', 1)[1]}]")
        rows[rid] = {"label": label, "runs": [by_seed[s] for s in sorted(by_seed)], "seeds": sorted(by_seed)}
    names = sorted(next(iter(rows.values()))["runs"][0]["test"]) if rows else []
    return rows, names


def summarise(rows: dict, names: list[str]) -> dict:
    hold = [i for i, n in enumerate(names) if n.startswith(HOLDOUT_PREFIX)]
    indom = [i for i, n in enumerate(names) if not n.startswith(HOLDOUT_PREFIX)]
    out = {}
    for rid, row in rows.items():
        d = {"label": row["label"], "n_seeds": len(row["runs"])}
        for key in ("aj", "delta_avg", "oa", "tissue_aj"):
            m = _matrix(row["runs"], names, key)
            d[key] = stats.bootstrap([m], lambda x: x)
            if key == "aj":
                d["aj_in_domain"] = stats.bootstrap([m[:, indom]], lambda x: x) if indom else None
                d["aj_holdout"] = stats.bootstrap([m[:, hold]], lambda x: x) if hold else None
        if "val_aj" in row["runs"][0]:
            d["val_aj_per_seed"] = [r["val_aj"] for r in row["runs"]]
        d["params"] = row.get("params") or row["runs"][0].get("head")
        out[rid] = d
    return out


def contrast(rows: dict, names: list[str], a: str, b: str, key: str = "aj", subset=None):
    if a not in rows or b not in rows:
        return None
    cols = list(range(len(names))) if subset is None else subset
    if not cols:
        return None
    return stats.difference(_matrix(rows[a]["runs"], names, key)[:, cols], _matrix(rows[b]["runs"], names, key)[:, cols])


def contrasts(rows: dict, names: list[str], plan: dict) -> dict:
    hold = [i for i, n in enumerate(names) if n.startswith(HOLDOUT_PREFIX)]
    indom = [i for i, n in enumerate(names) if not n.startswith(HOLDOUT_PREFIX)]
    out: dict = {}

    def four(a, b):
        return {"all": contrast(rows, names, a, b), "tissue": contrast(rows, names, a, b, "tissue_aj"),
                "in_domain": contrast(rows, names, a, b, subset=indom), "holdout": contrast(rows, names, a, b, subset=hold)}

    out["C1 selfsup (CRW) - random"] = four("selfsup/train", "random/train")
    out["C1b selfsup (known warps) - random"] = four("warp/train", "random/train")
    out["C2 supervised - random"] = four("supervised/train", "random/train")
    for c, arm in (("C1", "selfsup"), ("C1b", "warp")):
        if all(k in rows for k in (f"{arm}/train", "supervised/train", "random/train")):
            m = [_matrix(rows[k]["runs"], names, "aj") for k in (f"{arm}/train", "supervised/train", "random/train")]
            out[f"share of C2 recovered by {c}"] = stats.share(*m)
    long = plan.get("long_steps")
    if long:  # the budget check: the same contrasts with training run until validation stops improving
        out[f"C1b at {long} steps: selfsup (known warps) - random"] = four(f"warp/train/{long}steps", "random/train")
        out[f"C2 at {long} steps: supervised - random"] = four(f"supervised/train/{long}steps", "random/train")
        keys = (f"warp/train/{long}steps", f"supervised/train/{long}steps", "random/train")
        if all(k in rows for k in keys):
            out[f"share of C2 recovered by C1b at {long} steps"] = stats.share(*[_matrix(rows[k]["runs"], names, "aj")
                                                                                   for k in keys])
        out[f"supervised: {long} steps - {plan.get('max_steps')} steps"] = four(f"supervised/train/{long}steps",
                                                                             "supervised/train")
        out[f"known warps: {long} steps - {plan.get('max_steps')} steps"] = four(f"warp/train/{long}steps", "warp/train")
        for ref, lab in (("identity", "identity features"), ("lk-tuned", "LK (tuned)"), ("farneback", "Farneback")):
            out[f"supervised at {long} steps - {lab}"] = four(f"supervised/train/{long}steps", ref)
            out[f"known warps at {long} steps - {lab}"] = four(f"warp/train/{long}steps", ref)
    out["selfsup (CRW) - identity features"] = four("selfsup/train", "identity")
    out["selfsup (known warps) - identity features"] = four("warp/train", "identity")
    out["supervised - identity features"] = four("supervised/train", "identity")
    out["supervised - points-lk (built-in)"] = four("supervised/train", "points-lk")
    out["supervised - LK (tuned)"] = four("supervised/train", "lk-tuned")
    pp = plan.get("ablation_per_preset")
    a = FEATURE_ARM
    slice_id = f"{a}/train" if pp == plan.get("train_per_preset") else f"{a}/train/{pp}pp"
    base = slice_id if slice_id in rows else None  # the pool's slice of the ablation sets' size
    n_pre, full = len(plan.get("train_presets") or ()), plan.get("train_per_preset")
    for k in plan.get("scaling_per_preset") or ():  # the scaling curve's steps, paired by video and seed
        if k != full and f"{a}/train/{k}pp" in rows:
            out[f"scaling: {k * n_pre} - {full * n_pre} training videos"] = four(f"{a}/train/{k}pp", f"{a}/train")
    out["C3 shift: default preset - test presets"] = four(f"{a}/shift", base) if base else None
    out["ablations (feature off - on)"] = {k.split("/")[1][3:].replace("-", " "): four(k, base)
                                           for k in rows if k.startswith(f"{a}/no-") and not k.endswith("steps") and base}
    if long:
        out[f"domain randomisation off - on at {long} steps"] = four(f"{a}/no-domain-randomisation/{long}steps",
                                                                     f"{slice_id}/{long}steps")
    return out


def _fmt(ci) -> str:
    if ci is None:
        return "-"
    e, lo, hi = ci
    return "nan" if math.isnan(e) else f"{e:.3f} [{lo:.3f}, {hi:.3f}]"


def write_report(out: Path) -> dict:
    out = Path(out)
    steps = out / "steps"
    rows, names = load_rows(steps) if steps.is_dir() else ({}, [])
    result: dict = {"commits": (out / "commit.txt").read_text().splitlines() if (out / "commit.txt").is_file() else [],
                    "plan": json.loads((out / "plan.json").read_text()) if (out / "plan.json").is_file() else None,
                    "test_videos": names, "delta_aj": 0.02}
    if rows:
        result["rows"] = summarise(rows, names)
        result["contrasts"] = contrasts(rows, names, result["plan"] or {})
        n_pilot = (result["plan"] or {}).get("pilot_seeds", 2)
        val = {k: [r["val_aj"] for r in rows[k]["runs"]] for k in ("random/train", "supervised/train", "selfsup/train",
                                                                   "warp/train") if k in rows}
        sds = {k: float(np.std(v[:n_pilot], ddof=1)) for k, v in val.items() if len(v) > 1}
        result["between_seed_sd_val_aj"] = sds  # in the pilot seeds: what the study chose its seed counts from
        result["seeds_needed"] = {k: stats.seeds_needed(v, 0.02) for k, v in sds.items()}
        result["between_seed_sd_val_aj_all_seeds"] = {k: float(np.std(v, ddof=1)) for k, v in val.items() if len(v) > 1}
        result["scaling"] = {k: {"train_videos": rows[k]["runs"][0]["fit"]["train_videos"],
                                 "aj": result["rows"][k]["aj"]}
                             for k in rows if k.startswith(f"{FEATURE_ARM}/train") and not k.endswith("steps")
                             and "fit" in rows[k]["runs"][0]}
        result["curves"] = {f"{k} s{s}": r["fit"]["curves"] for k, row in rows.items()  # the trained main arms
                            if MAIN.match(k) and not k.startswith("random/")
                            for s, r in zip(row.get("seeds", []), row["runs"]) if "fit" in r}
    for name in ("real-proxies", "real-proxies-long"):  # the second adds the budget check's checkpoints
        if (steps / f"{name}.json").is_file():
            result.setdefault("real_clip_proxies", {}).update(json.loads((steps / f"{name}.json").read_text()))
    result["finished_steps"] = sorted(p.stem for p in steps.glob("*.json")) if steps.is_dir() else []
    result["checkpoints"] = export_checkpoints(out, rows)
    tmp = out / "results.json.tmp"
    tmp.write_text(json.dumps(result, indent=1, sort_keys=True, default=float))
    tmp.replace(out / "results.json")
    (out / "results.md").write_text(markdown(result))
    if rows:
        plots(result, out)
    return result


def export_checkpoints(out: Path, rows: dict) -> dict:
    """DIR/checkpoints/{random,selfsup,supervised}.pt, each the best validation seed of the arm's main row
    (either budget) of the best mean validation AJ; selfsup.pt's candidates are both self-supervised arms
    (SELFSUP_ARMS). Returns {name: "ROW sSEED"}. A run whose model file is absent (a folder remade from the
    published step JSONs alone) exports nothing."""
    import shutil

    chosen = {}
    for name, arms in (("random", ("random",)), ("selfsup", SELFSUP_ARMS), ("supervised", ("supervised",))):
        cands = [k for k in rows if MAIN.match(k) and k.split("/")[0] in arms and "fit" in rows[k]["runs"][0]]
        if not cands:
            continue
        rid = max(cands, key=lambda k: np.mean([r["val_aj"] for r in rows[k]["runs"]]))
        seed, best = max(zip(rows[rid]["seeds"], rows[rid]["runs"]), key=lambda sr: sr[1]["val_aj"])
        model = out / "models" / best["fit"]["checkpoint"]
        if model.is_file():
            (out / "checkpoints").mkdir(exist_ok=True)
            shutil.copyfile(model, out / "checkpoints" / f"{name}.pt")
        chosen[name] = f"{rid} s{seed}"
    return chosen


def markdown(r: dict) -> str:
    lines = []
    if "rows" in r:
        n_hold = sum(n.startswith(HOLDOUT_PREFIX) for n in r["test_videos"])
        lines += [f"Test set: {len(r['test_videos'])} videos ({n_hold} of them the hold-out preset). "
                  "Mean over videos (and seeds) with 95 % bootstrap CI; TAP-Vid metrics at 256x256, first-frame queries.",
                  "", "| tracker | seeds | AJ | <δ avg | OA | AJ tissue tracks | AJ hold-out |", "|---|---|---|---|---|---|---|"]
        order = list(BASELINES) + ["random/train", "selfsup/train", "warp/train", "supervised/train"]
        for rid in order + [k for k in r["rows"] if k not in order]:
            if rid in r["rows"]:
                d = r["rows"][rid]
                lines.append(f"| {d['label']} | {d['n_seeds']} | {_fmt(d['aj'])} | {_fmt(d['delta_avg'])} | "
                             f"{_fmt(d['oa'])} | {_fmt(d['tissue_aj'])} | {_fmt(d['aj_holdout'])} |")
        lines += ["", "| contrast (AJ difference) | all tracks | tissue tracks | in-domain presets | hold-out preset |",
                  "|---|---|---|---|---|"]
        for name, c in r["contrasts"].items():
            if name.startswith("ablations"):
                for feat, cc in c.items():
                    lines.append(f"| {feat} off - on | {_fmt(cc['all'])} | {_fmt(cc['tissue'])} | "
                                 f"{_fmt(cc['in_domain'])} | {_fmt(cc['holdout'])} |")
            elif isinstance(c, dict):
                if c["all"] is not None:
                    lines.append(f"| {name} | {_fmt(c['all'])} | {_fmt(c['tissue'])} | {_fmt(c['in_domain'])} | "
                                 f"{_fmt(c['holdout'])} |")
            elif c is not None:
                lines.append(f"| {name} | {_fmt(c)} | | | |")
        if r.get("between_seed_sd_val_aj"):
            lines += ["", "Between-seed SD of validation AJ in the pilot seeds, and the seeds it asks for (Δ = 0.02 AJ): "
                      + ", ".join(f"{k.split('/')[0]} {v:.4f} -> {r['seeds_needed'][k]}"
                                  for k, v in r["between_seed_sd_val_aj"].items())]
        if r.get("checkpoints"):
            lines += ["", "checkpoints/ (each arm's main row of the best mean validation AJ, its best validation "
                          "seed): " + ", ".join(f"{k}.pt = {v}" for k, v in r["checkpoints"].items())]
    if "real_clip_proxies" in r:
        lines += ["", "Real clip proxies (never tuned on; a tracker that does not move has |Δy| = 0):", "",
                  "| tracker | warp <δ avg | left→right median |Δy| px | left→right share |Δy| < 1 px |", "|---|---|---|---|"]
        for k, v in r["real_clip_proxies"].items():
            if isinstance(v, dict):
                lines.append(f"| {'selfsup (CRW)' if k == 'selfsup' else k} | {v['warp_delta_avg']:.3f} | {v['lr_dy_median_px']:.2f} | {v['lr_dy_within_1px']:.3f} |")
    return "\n".join(lines) + "\n"


def plots(r: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = r["rows"]
    if r.get("scaling"):
        fig, ax = plt.subplots(figsize=(5, 3.4))
        pts = sorted((v["train_videos"], v["aj"]) for v in r["scaling"].values())
        x = [p[0] for p in pts]
        y = np.array([p[1] for p in pts])
        ax.errorbar(x, y[:, 0], yerr=[y[:, 0] - y[:, 1], y[:, 2] - y[:, 0]], marker="o", capsize=3,
                    label=LEARNED[FEATURE_ARM])
        for rid, style in (("random/train", "k--"), ("supervised/train", "g-."), ("lk-tuned", "b:")):
            if rid in rows:
                ax.axhline(rows[rid]["aj"][0], linestyle=style[1:], color=style[0], label=rows[rid]["label"])
        ax.set_xscale("log")
        ax.set_xticks(x, [str(v) for v in x])
        ax.minorticks_off()
        ax.set_xlabel(f"training videos ({(r.get('plan') or {}).get('max_steps')} steps)")
        ax.set_title("bars: unpaired 95 % CIs (paired differences: the table)", fontsize=8)
        ax.set_ylabel("test AJ")
        ax.legend(fontsize=7, loc="center right")
        fig.tight_layout()
        fig.savefig(out / "pretraining_scaling.png", dpi=120)
        plt.close(fig)
    abl = (r.get("contrasts") or {}).get("ablations (feature off - on)") or {}
    if abl:
        fig, ax = plt.subplots(figsize=(6, 3.4))
        feats = list(abl)
        for j, (key, lab) in enumerate((("all", "test set"), ("holdout", "hold-out preset"))):
            vals = [abl[f][key] for f in feats]
            xs = np.arange(len(feats)) + (j - 0.5) * 0.35
            e = np.array([v if v is not None else (np.nan,) * 3 for v in vals])
            ax.bar(xs, e[:, 0], 0.35, yerr=[e[:, 0] - e[:, 1], e[:, 2] - e[:, 0]], capsize=3, label=lab)
        ax.axhline(0, color="k", linewidth=0.8)
        ax.set_xticks(np.arange(len(feats)), [f"no {f}" for f in feats], rotation=20, fontsize=8)
        ax.set_ylabel("ΔAJ (feature off − on)")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "pretraining_ablations.png", dpi=120)
        plt.close(fig)
    curves = r.get("curves") or {}
    if curves:
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
        row_of = {name: name.rpartition(" s")[0] for name in curves}
        rids = sorted(set(row_of.values()))
        style = {rid: dict(color=c, linestyle="--" if rid.endswith("steps") else "-")
                 for rid, c in zip(rids, plt.cm.tab10.colors)}
        for name, c in curves.items():
            if not c.get("step"):
                continue
            axes[0].plot(c["step"][1:], c["train_loss"][1:], alpha=0.7, linewidth=1, **style[row_of[name]])
            axes[1].plot(c["step"], c["val_aj"], marker=".", markersize=3, alpha=0.7, linewidth=1,
                         **style[row_of[name]])
        for rid in rids:  # one legend entry per row, however many seeds it has
            n = list(row_of.values()).count(rid)
            axes[1].plot([], [], **style[rid], label=f"{rid} ({n} seed{'s' if n > 1 else ''})")
        axes[0].set_xlabel("step")
        axes[0].set_ylabel("train loss")
        axes[1].set_xlabel("step")
        axes[1].set_ylabel("validation AJ")
        axes[1].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "pretraining_curves.png", dpi=120)
        plt.close(fig)
