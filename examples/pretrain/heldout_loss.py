"""The training objective on held-out video: forward-backward consistency loss of checkpoints on a fixed
pool of crops drawn from a dataset's images (no ground truth read), all triplets kept.

    python -m examples.pretrain.heldout_loss DATASET CHECKPOINT|random [...]   # prints loss x 1e3
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

from examples.pretrain.data import build_pool, dataset_videos
from examples.pretrain.model import load_net
from examples.pretrain.train import consistency_loss
from synthsurg.errors import InputError

POOL_SEED = 7


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) < 2:
        print("usage: python -m examples.pretrain.heldout_loss DATASET CHECKPOINT [CHECKPOINT ...]", file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    try:
        held = torch.from_numpy(build_pool(dataset_videos(Path(args[0])), POOL_SEED)).float() / 255.0
        for c in args[1:]:
            with torch.no_grad():
                loss = float(consistency_loss(load_net(c), held, drop_fraction=0.0))
            print(f"{Path(c).stem}\t{loss * 1e3:.3f}")
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
