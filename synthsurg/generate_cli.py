"""Arguments of `python generate.py` / `python -m synthsurg generate`."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_generate_arguments(p: argparse.ArgumentParser) -> None:
    from synthsurg import __version__

    p.add_argument("--version", action="version", version=f"synthsurg {__version__}")
    p.add_argument("--n", type=int, default=50, help="number of videos (default 50)")
    p.add_argument("--out", type=Path, default=Path("synthsurg_dataset"), help="output folder")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--preset", default="mixed", help="scene preset name (scenes/NAME.yaml) or a YAML path (default: mixed)")
    p.add_argument("--frames", type=int, help="frames per video (default: the preset's)")
    p.add_argument("--fps", type=float, help="frame rate in Hz (default: the preset's)")
    p.add_argument("--resolution", help="WxH of one view (default: the preset's)")
    p.add_argument("--spp", type=int, help="samples per pixel (default: the preset's)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="set any spec key of every preset, e.g. --set tools.passes_per_min=0 --set video.stack=vertical "
                        "(the value is YAML: 2.5, true, [1, 3]); checked as a preset's keys are; docs/spec.md lists them")
    p.add_argument("--list-presets", action="store_true", help="list the presets (name, native size, what it shows) and exit")
    p.add_argument("--videos-per-case", type=int, default=4, help="videos grouped per case (default 4, as SurgT)")
    p.add_argument("--keypoints", type=int, default=1, help="tracked keypoints per video (default 1)")
    p.add_argument("--tracks", type=int, default=0, help="also write N dense tissue point tracks per video (tracks.npz)")
    p.add_argument("--dense", action="store_true",
                   help="also write per-pixel depth, disparity, optical flow and tool masks per video (dense.npz)")
    p.add_argument("--variant", default="auto", help="Mitsuba variant: auto, llvm_ad_rgb, cuda_ad_rgb, scalar_rgb")
    p.add_argument("--overwrite", action="store_true", help="replace an existing dataset in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    r = p.add_argument_group("executor", "where the videos are rendered: one after another here (local, the default), "
                             "or one Ray task per video (ray: pip install 'synthsurg[ray]'); --out must then be a "
                             "folder every Ray node mounts at the same path")
    r.add_argument("--executor", choices=("local", "ray"), default="local", help="default: local")
    r.add_argument("--ray-address", metavar="ADDR",
                   help="join this Ray cluster (auto, HOST:PORT or ray://HOST:10001); default: start an embedded Ray "
                        "on this machine")
    r.add_argument("--cpus-per-video", type=int, metavar="N",
                   help="CPUs per video task (drjit renders with that many threads; default: all cores of a node, "
                        "or a node's cores per GPU with --gpus-per-video)")
    r.add_argument("--gpus-per-video", type=float, metavar="F",
                   help="GPUs per video task (default: 1 for cuda_ad_rgb, and auto picks cuda_ad_rgb where the "
                        "cluster has GPUs; 0 for the CPU variants)")
    r.add_argument("--max-calls", type=int, metavar="K",
                   help="videos a Ray worker process renders before it is replaced by a fresh one (Mitsuba leaks a "
                        "little memory per scene; 0: never; default 8)")
    r.add_argument("--max-retries", type=int, metavar="R",
                   help="retries of a video whose worker process died (killed, out of memory, node lost); a video "
                        "that raised an error is not retried (default 3)")


def list_presets() -> str:
    from synthsurg.spec import preset_names, preset_summary

    rows = [(name, *preset_summary(name)) for name in preset_names()]
    wide = [max(len(r[i]) for r in rows) for i in (0, 1)]
    return "\n".join(f"{name:<{wide[0]}}  {size:<{wide[1]}}  {about}" for name, size, about in rows)


def cmd_generate(args: argparse.Namespace) -> int:
    if args.list_presets:
        print(list_presets())
        return 0
    if args.executor == "local" or args.ray_address is None:  # this machine renders: its libLLVM must do
        from synthsurg.render.mitsuba_env import check_libllvm

        check_libllvm(args.variant)
    from synthsurg.pipeline import generate_from_args

    return generate_from_args(args)


def add_generate_parser(sub) -> None:
    p = sub.add_parser("generate", help="render a synthetic SurgT-format dataset")
    add_generate_arguments(p)
    p.set_defaults(func=cmd_generate)
