"""Lightning data plumbing over in-memory (or memory-mapped) uint8 image arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytorch_lightning as pl
import torch
from torch.utils.data import DataLoader, Dataset, default_collate

from vpcframe.config.schema import DataConfig
from vpcframe.validation import check_val_fraction


class LabelledImages(Dataset):
    """Items ``(image, label, index)``: image ``(H, W, 3)`` uint8 tensor, label int64 (−1 for
    an invalid test image), index the position in the source array.

    The DataLoader fetches a whole batch at once through :meth:`__getitems__`: one fancy-index
    slice of the (memory-mapped) uint8 array per batch, ``(B, H, W, 3)``, no per-item tensors
    and no collate copy. Use :func:`pass_batch` as the loader's ``collate_fn``. The array is
    never copied as a whole: the loaders of train, val and test share the one array they get.
    """

    def __init__(self, images: np.ndarray, labels: np.ndarray, indices: np.ndarray | None = None):
        if len(images) != len(labels):
            raise ValueError(f"{len(images)} images but {len(labels)} labels")
        self.images = images
        self.labels = np.asarray(labels, dtype=np.int64)
        self.indices = np.arange(len(images)) if indices is None else np.asarray(indices)

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, i: int):
        j = int(self.indices[i])
        image = torch.from_numpy(np.array(self.images[j], dtype=np.uint8, copy=True))
        return image, torch.tensor(self.labels[j]), torch.tensor(j)

    def __getitems__(self, items: list[int]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The batch of positions ``items`` (in that order): ``(B, H, W, 3)`` uint8, ``(B,)``
        int64 labels, ``(B,)`` int64 source indices — the same values as stacking
        :meth:`__getitem__` of each position."""
        rows = self.indices[np.asarray(items, dtype=np.int64)]
        # Fancy indexing makes one fresh contiguous array: the only copy of these images.
        images = torch.from_numpy(np.asarray(self.images[rows], dtype=np.uint8))
        return images, torch.from_numpy(self.labels[rows]), torch.from_numpy(rows.astype(np.int64))


def pass_batch(batch):
    """``collate_fn`` for :class:`LabelledImages`: the batch is already collated by
    :meth:`LabelledImages.__getitems__`; a list of per-item tuples (a custom sampler that
    bypasses ``__getitems__``) is stacked as the default collate would."""
    if isinstance(batch, tuple):
        return batch
    return default_collate(batch)


@dataclass(frozen=True)
class TrainValSplit:
    """Indices into the training session: ``train`` for fitting, ``val`` for curves."""

    train: np.ndarray
    val: np.ndarray


def split_train_val(labels: np.ndarray, val_fraction: float, seed: int) -> TrainValSplit:
    """Seeded random split holding out ``val_fraction`` of the images (at least one per split
    when ``val_fraction > 0`` and there are two or more images)."""
    check_val_fraction(val_fraction)
    n = len(labels)
    order = np.random.default_rng(seed).permutation(n)
    n_val = int(round(val_fraction * n))
    if val_fraction > 0 and n >= 2:
        n_val = min(max(n_val, 1), n - 1)
    return TrainValSplit(train=np.sort(order[n_val:]), val=np.sort(order[:n_val]))


class PlaceDataModule(pl.LightningDataModule):
    """Training images with their place labels, a held-out validation share, and the test
    session's images with ground-truth labels (−1 = invalid)."""

    def __init__(
        self,
        train_images: np.ndarray,
        train_labels: np.ndarray,
        test_images: np.ndarray,
        test_labels: np.ndarray,
        *,
        batch_size: int = 32,
        eval_batch_size: int = 32,
        num_workers: int = 0,
        val_fraction: float = 0.1,
        seed: int = 0,
    ) -> None:
        super().__init__()
        # The ``data.*`` rules of these arguments (ValueError naming the key); val_fraction's
        # is checked by split_train_val.
        DataConfig(batch_size=batch_size, eval_batch_size=eval_batch_size, num_workers=num_workers)
        self.split = split_train_val(train_labels, val_fraction, seed)
        self.train_set = LabelledImages(train_images, train_labels, self.split.train)
        self.val_set = LabelledImages(train_images, train_labels, self.split.val)
        self.test_set = LabelledImages(test_images, test_labels)
        self.batch_size, self.eval_batch_size = batch_size, eval_batch_size
        self.num_workers, self.seed = num_workers, seed

    def _loader(self, dataset: Dataset, batch_size: int, shuffle: bool) -> DataLoader:
        generator = torch.Generator().manual_seed(self.seed) if shuffle else None
        return DataLoader(
            dataset,
            batch_size=batch_size,
            shuffle=shuffle,
            num_workers=self.num_workers,
            persistent_workers=self.num_workers > 0,
            generator=generator,
            collate_fn=pass_batch,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader(self.train_set, self.batch_size, shuffle=True)

    def val_dataloader(self) -> DataLoader | list:
        if len(self.val_set) == 0:
            return []
        return self._loader(self.val_set, self.eval_batch_size, shuffle=False)

    def test_dataloader(self) -> DataLoader:
        return self._loader(self.test_set, self.eval_batch_size, shuffle=False)
