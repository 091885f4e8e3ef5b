"""A PyTorch Dataset of stereo clips with their ground truth (optional: pip install "synthsurg[torch]").

Item i is clip i of a ClipIndex as a dict of tensors (see loader.clip_arrays): images as uint8
(T, 3, H, W) RGB, rectified; boxes, visibility, and, where the video has dense.npz, the dense maps.
"""

from __future__ import annotations

from pathlib import Path

try:
    import torch
except ImportError as e:  # a clear message instead of a bare ModuleNotFoundError deep in training code
    raise ImportError('synthsurg.surgt.torch_data needs PyTorch: pip install "synthsurg[torch]" '
                      "(or pip install torch)") from e

from synthsurg.surgt.loader import ClipIndex, clip_arrays


class StereoClips(torch.utils.data.Dataset):
    """Clips of `length` frames, one every `stride` frames, over a dataset folder or config.yaml."""

    def __init__(self, dataset: Path, length: int, stride: int = 1, subset: str | None = None,
                 with_dense: bool = True):
        self.index = ClipIndex.build(Path(dataset), length, stride, subset)
        self.with_dense = with_dense

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        arrays = clip_arrays(self.index[i], self.with_dense)
        out = {k: torch.from_numpy(v) for k, v in arrays.items()}
        for view in ("left", "right"):
            out[view] = out[view].permute(0, 3, 1, 2).contiguous()
        return out
