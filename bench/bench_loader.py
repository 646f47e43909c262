"""Cost of feeding the training loop: the batched loader vs the per-item path it replaced.

One pass over ``--n`` memory-mapped ``(S, S, 3)`` uint8 images in shuffled batches of
``--batch``, through :class:`vpcframe.training.data.LabelledImages` with (a) ``__getitems__``
(one fancy-index slice per batch, the current path) and (b) per-item ``__getitem__`` + the
default collate (the old path). No model: this is the data path alone.

Usage::

    python bench/bench_loader.py --n 2000 --rounds 5
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader, default_collate

from vpcframe.training.data import LabelledImages, pass_batch


class PerItem(LabelledImages):
    __getitems__ = None  # the DataLoader falls back to one __getitem__ per item


def one_pass(dataset, batch: int, collate) -> float:
    loader = DataLoader(dataset, batch_size=batch, shuffle=True,
                        generator=torch.Generator().manual_seed(0), collate_fn=collate)
    t0 = time.perf_counter()
    for _ in loader:
        pass
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "images.npy"
        rng = np.random.default_rng(0)
        np.save(path, rng.integers(0, 256, (args.n, args.size, args.size, 3), dtype=np.uint8))
        images = np.load(path, mmap_mode="r")
        labels = rng.integers(0, 100, args.n)
        batched, per_item = [], []
        for _ in range(args.rounds):
            batched.append(one_pass(LabelledImages(images, labels), args.batch, pass_batch))
            per_item.append(one_pass(PerItem(images, labels), args.batch, default_collate))
    b, p = min(batched), min(per_item)
    print(f"{args.n} images {args.size}², batch {args.batch}, best of {args.rounds}: "
          f"batched {b * 1e3:.0f} ms ({args.n / b:.0f} img/s), per-item {p * 1e3:.0f} ms "
          f"({args.n / p:.0f} img/s), per-item / batched = {p / b:.1f}x")


if __name__ == "__main__":
    main()
