"""Batches of uint8 images for inference: a DataLoader over contiguous slices.

Each item of :class:`ImageBatches` is one whole batch (one slice copy of the image array, no
per-image collation), so loading costs one ``memcpy`` per batch. Read-only memory maps are
re-opened in each worker process instead of being pickled with their data.
"""

from __future__ import annotations

import math
import mmap
from collections.abc import Iterator
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from vpcframe.validation import check_int


def check_batching(batch_size: Any, num_workers: Any) -> None:
    """Raise ValueError naming ``batch_size`` / ``num_workers`` when out of range."""
    check_int("batch_size", batch_size, 1)
    check_int("num_workers", num_workers, 0)


class ImageBatches(Dataset):
    """Dataset whose item ``i`` is images ``[i·B, (i+1)·B)`` as a ``(b, H, W, 3)`` uint8 tensor
    (``b = B`` except for the last, shorter batch).

    ``images`` is an ``(N, H, W, 3)`` uint8 array; a :class:`numpy.memmap` is pickled as its
    file name, offset and shape (for DataLoader workers started by spawn/forkserver).
    """

    def __init__(self, images: np.ndarray, batch_size: int) -> None:
        check_batching(batch_size, 0)
        if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
            raise ValueError(f"images must be (N, H, W, 3) uint8, got {images.shape} {images.dtype}")
        self.images = images
        self.batch_size = batch_size

    def __len__(self) -> int:
        return math.ceil(len(self.images) / self.batch_size)

    def __getitem__(self, index: int) -> torch.Tensor:
        if not 0 <= index < len(self):
            raise IndexError(index)
        start = index * self.batch_size
        chunk = np.array(self.images[start:start + self.batch_size], dtype=np.uint8, copy=True)
        return torch.from_numpy(chunk)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        spec = _memmap_spec(self.images)
        if spec is not None:
            state["images"] = spec
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        images = state["images"]
        if isinstance(images, tuple) and images and images[0] == "memmap":
            _, filename, offset, shape, dtype = images
            state["images"] = np.memmap(filename, dtype=np.dtype(dtype), mode="r",
                                        offset=offset, shape=tuple(shape))
        self.__dict__.update(state)


def _memmap_spec(images: np.ndarray) -> tuple | None:
    """``("memmap", file, byte offset, shape, dtype)`` locating a C-contiguous memmap (or a
    slice of one) in its file, or ``None`` when ``images`` is not such a view."""
    mm = getattr(images, "_mmap", None)
    filename = getattr(images, "filename", None)
    if not isinstance(images, np.memmap) or mm is None or filename is None:
        return None
    if not images.flags.c_contiguous:
        return None
    # numpy maps the file from ``offset - offset % ALLOCATIONGRANULARITY``.
    map_start = images.offset - images.offset % mmap.ALLOCATIONGRANULARITY
    base_address = np.frombuffer(mm, dtype=np.uint8).ctypes.data
    file_offset = map_start + (images.ctypes.data - base_address)
    return ("memmap", filename, int(file_offset), tuple(images.shape), images.dtype.str)


def batch_loader(
    images: np.ndarray, batch_size: int = 64, num_workers: int = 0, pin_memory: bool = False
) -> DataLoader:
    """A DataLoader yielding ``(b, H, W, 3)`` uint8 tensors of consecutive images, in order.

    With ``num_workers > 0`` batches are read ahead by that many worker processes (two batches
    each); the order is still the image order.
    """
    check_batching(batch_size, num_workers)
    return DataLoader(
        ImageBatches(images, batch_size),
        batch_size=None,  # items are already batches
        shuffle=False,
        num_workers=num_workers,
        pin_memory=pin_memory,
        persistent_workers=False,
    )


def iterate_batches(
    images: np.ndarray, batch_size: int = 64, num_workers: int = 0
) -> Iterator[torch.Tensor]:
    """Yield ``images`` (``(N, H, W, 3)`` uint8, e.g. a session's memmap) as consecutive
    ``(b, H, W, 3)`` uint8 torch tensors of at most ``batch_size`` images, in order.

    For inference loops: ``for batch in iterate_batches(session.images, 64): model(
    extractor.preprocess(batch))``.
    """
    yield from batch_loader(images, batch_size, num_workers)
