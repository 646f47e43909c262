"""Calibrate the synthetic campus: is the train/test comparison informative?

For each preset: generate (or reuse) the world, load both sessions through the plugin, and
measure with pretrained EfficientNet-Lite0 descriptors (global-average-pooled last features,
ImageNet normalisation, via the ``efficientnet_lite0`` extractor plugin):

* ``invalid``: share of test images without a training image within 18 m and 20° (the
  ground-truth rule, :func:`vpcframe.groundtruth.match_to_training`); target < 30 %;
* ``nn@18m``: share of test images whose nearest training image by cosine similarity of the
  descriptors lies within 18 m (target > 50 %, ideally 60-85 %; ~100 % = too easy);
* ``nn@18m valid``: the same over the valid test images only;
* ``chance@18m``: the share a random training image would get (how much the descriptor adds);
* ``median err``: median distance (m) from a test image to its retrieved training image.

Usage::

    python bench/calibrate_synthetic.py --presets tiny default [--seed 0] [--cache DIR]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from vpcframe_synthetic.config import SyntheticConfig
from vpcframe_synthetic.plugin import SyntheticDataset

from vpcframe.features.cache import compute_descriptors
from vpcframe.groundtruth import match_to_training
from vpcframe.plugins.registry import get_registry


def _extractor(image_size: int):
    registry = get_registry()
    cls = registry.load("extractor", "efficientnet_lite0")
    return cls(cls.config_class(name="efficientnet_lite0", image_size=image_size))


def _nearest_by_cosine(query: np.ndarray, database: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """Index of the most similar database row for each query row (unit-norm rows), in
    query chunks so that 25k x 25k never needs the whole similarity matrix at once."""
    return np.concatenate([np.argmax(query[i:i + chunk] @ database.T, axis=1)
                           for i in range(0, len(query), chunk)])


def _share_within(query_xy: np.ndarray, database_xy: np.ndarray, radius_m: float) -> float:
    """Share of all (query, database) pairs closer than ``radius_m``: the score of a random
    database image. Counted with a KD-tree, not an n x m distance matrix."""
    pairs = cKDTree(query_xy).count_neighbors(cKDTree(database_xy), radius_m)
    return float(pairs) / (len(query_xy) * len(database_xy))


def calibrate(preset: str, seed: int, cache: Path, image_size: int) -> dict[str, float]:
    """The calibration numbers of one preset (see the module docs)."""
    t0 = time.perf_counter()
    pair = SyntheticDataset(SyntheticConfig(name="synthetic", preset=preset, world_seed=seed)) \
        .load(image_size, cache)
    t_load = time.perf_counter() - t0
    extractor = _extractor(image_size)
    train = compute_descriptors(extractor, pair.train, cache)
    test = compute_descriptors(extractor, pair.test, cache)
    train /= np.linalg.norm(train, axis=1, keepdims=True)
    test /= np.linalg.norm(test, axis=1, keepdims=True)
    nn = _nearest_by_cosine(test, train)
    err = np.linalg.norm(pair.test.poses.xy - pair.train.poses.xy[nn], axis=1)
    match = match_to_training(pair.train.poses, pair.test.poses, 20.0, 18.0)
    valid = match >= 0
    return {
        "n_train": len(pair.train), "n_test": len(pair.test),
        "invalid": float(1 - valid.mean()),
        "nn@18m": float((err <= 18.0).mean()),
        "nn@18m valid": float((err[valid] <= 18.0).mean()) if valid.any() else float("nan"),
        "chance@18m": _share_within(pair.test.poses.xy, pair.train.poses.xy, 18.0),
        "median err": float(np.median(err)),
        "load s": t_load,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--presets", nargs="+", default=["tiny", "default"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--image-size", type=int, default=128)
    ap.add_argument("--cache", type=Path, default=None,
                    help="cache folder (default: a temporary one, deleted afterwards)")
    args = ap.parse_args(argv)
    tmp = None
    if args.cache is None:
        tmp = tempfile.TemporaryDirectory(prefix="vpcframe-calib-")
        args.cache = Path(tmp.name)
    rows = [(p, calibrate(p, args.seed, args.cache, args.image_size)) for p in args.presets]
    keys = list(rows[0][1])
    print("| preset | " + " | ".join(keys) + " |")
    print("|---|" + "---|" * len(keys))
    for preset, r in rows:
        cells = [f"{r[k]:.0f}" if k.startswith("n_") else
                 f"{r[k]:.1f}" if k in ("median err", "load s") else f"{100 * r[k]:.1f}%"
                 for k in keys]
        print(f"| {preset} | " + " | ".join(cells) + " |")
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
