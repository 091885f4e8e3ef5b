"""The PyTorch Dataset over a generated dataset with dense maps (CI installs the CPU build of torch)."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")


def test_stereo_clips_are_tensors_with_dense_maps(generated):
    from synthsurg.surgt.loader import ClipIndex, clip_arrays
    from synthsurg.surgt.torch_data import StereoClips

    data = StereoClips(generated, length=4, stride=10)
    assert len(data) == 3 * 3  # three 24-frame videos, clips at 0, 10, 20
    item = data[4]
    assert item["left"].shape == (4, 3, 128, 160) and item["left"].dtype == torch.uint8
    assert item["flow_forward"].shape == (4, 128, 160, 2) and item["boxes_left"].shape == (4, 2, 4)
    expected = clip_arrays(ClipIndex.build(generated, 4, 10)[4])
    assert np.array_equal(item["left"].permute(0, 2, 3, 1).numpy(), expected["left"])
    assert np.array_equal(item["depth_left"].numpy(), expected["depth_left"], equal_nan=True)
    batch = next(iter(torch.utils.data.DataLoader(data, batch_size=2)))
    assert batch["right"].shape == (2, 4, 3, 128, 160)
