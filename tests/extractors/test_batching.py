"""Batches of uint8 images for inference."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import torch

from vpcframe.features.batching import ImageBatches, iterate_batches


def _images(n: int, size: int = 5) -> np.ndarray:
    return np.random.default_rng(n).integers(0, 256, (n, size, size, 3), dtype=np.uint8)


@pytest.mark.parametrize("num_workers", [0, 2])
def test_batches_cover_all_images_in_order(num_workers):
    images = _images(23)
    batches = list(iterate_batches(images, batch_size=5, num_workers=num_workers))
    assert [len(b) for b in batches] == [5, 5, 5, 5, 3]
    assert all(b.dtype == torch.uint8 and b.shape[1:] == (5, 5, 3) for b in batches)
    assert np.array_equal(torch.cat(batches).numpy(), images)


def test_memmap_slices_pickle_as_file_references(tmp_path):
    images = _images(40)
    path = tmp_path / "images.u8"
    images.tofile(path)
    mm = np.memmap(path, dtype=np.uint8, mode="r", shape=images.shape)
    view = mm[7:31]
    dataset = ImageBatches(view, batch_size=6)
    payload = pickle.dumps(dataset)
    assert len(payload) < 1000  # the pixels are not in the pickle
    clone = pickle.loads(payload)
    assert isinstance(clone.images, np.memmap)
    assert np.array_equal(torch.cat([clone[i] for i in range(len(clone))]).numpy(), images[7:31])


def test_bad_arguments():
    with pytest.raises(ValueError, match="batch_size"):
        list(iterate_batches(_images(3), batch_size=0))
    with pytest.raises(ValueError, match="num_workers"):
        list(iterate_batches(_images(3), batch_size=2, num_workers=-1))
    with pytest.raises(ValueError, match="uint8"):
        ImageBatches(np.zeros((2, 4, 4, 3), np.float32), 2)
