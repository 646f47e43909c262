"""Benchmark of the evaluation hot paths: metrics, top-k ranking and class medoids.

Measures, on synthetic data of NCLT's size (20k training images, 728 classes, 24k test images):

1. all five metric plugins plus the per-class table on one context (what a run does), in test
   images per second, against a straightforward reference (full stable argsort per row for the
   ranks, one ``scipy.spatial.distance.cdist`` per class for the medoids); values must agree;
2. top-5 classes: k argmax passes against ``np.argsort(kind="stable")`` (must be identical);
3. medoids: 10 to 15k classes of 20k images against a per-class ``cdist`` loop, and one big class
   (30k images) in bounded memory, its peak traced with ``tracemalloc`` against the 30k × 30k
   float64 matrix a full distance matrix would need; the big-class result is checked exactly
   against brute force on a 6k subset.

    ~/.cache/vpcframe-venv/bin/python bench/bench_evaluation.py [--seed 0]
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np
from scipy.spatial.distance import cdist

from vpcframe.metrics.counts import ValidCounts, ValidCountsConfig
from vpcframe.metrics.localization import LocalizationConfig, LocalizationError
from vpcframe.metrics.loss import CrossEntropy, CrossEntropyConfig
from vpcframe.metrics.medoids import class_medoids
from vpcframe.metrics.per_class import per_class_table
from vpcframe.metrics.ranking import top_classes
from vpcframe.metrics.success_rate import (
    NormalizedSuccessRate,
    NormalizedSuccessRateConfig,
    SuccessRate,
    SuccessRateConfig,
)
from vpcframe.plugins.contracts import EvalContext


def nclt_like_context(rng: np.random.Generator, n_train=20_000, n_test=24_000, n_classes=728):
    """A drive along a 6 km loop cut into ``n_classes`` contiguous classes; logits favour the
    true class; ~15% of test images invalid."""
    s = np.sort(rng.uniform(0, 6000, n_train))
    loop = np.c_[300 * np.cos(s / 955), 300 * np.sin(s / 955)]
    train_xy = loop + rng.normal(0, 2, (n_train, 2))
    labels = np.minimum((s / 6000 * n_classes).astype(np.int64), n_classes - 1)
    near = rng.integers(0, n_train, n_test)
    gt = labels[near].copy()
    gt[rng.random(n_test) < 0.15] = -1
    logits = rng.normal(0, 1, (n_test, n_classes)).astype(np.float32)
    logits[np.arange(n_test), labels[near]] += 2.0
    return EvalContext(
        logits=logits, gt_labels=gt, class_sizes=np.bincount(labels, minlength=n_classes),
        train_xy=train_xy, train_labels=labels,
        test_xy=train_xy[near] + rng.normal(0, 3, (n_test, 2)),
    )


def all_metrics(ctx: EvalContext) -> dict[str, float]:
    out: dict[str, float] = {}
    metrics = (
        SuccessRate(SuccessRateConfig()), NormalizedSuccessRate(NormalizedSuccessRateConfig()),
        CrossEntropy(CrossEntropyConfig()), ValidCounts(ValidCountsConfig()),
        LocalizationError(LocalizationConfig()),
    )
    for metric in metrics:
        out.update(metric.compute(ctx))
    per_class_table(ctx)
    return out


def medoids_reference(xy: np.ndarray, labels: np.ndarray, n_classes: int) -> np.ndarray:
    index = np.full(n_classes, -1)
    for c in range(n_classes):
        members = np.flatnonzero(labels == c)
        if len(members):
            index[c] = members[np.argmin(cdist(xy[members], xy[members]).sum(axis=1))]
    return index


def reference_metrics(ctx: EvalContext) -> dict[str, float]:
    """SR@1/5, NSR@1 and the top-1 localization median, the straightforward way."""
    valid = ctx.gt_labels >= 0
    order = np.argsort(-ctx.logits[valid], axis=1, kind="stable")
    gt = ctx.gt_labels[valid]
    rank = np.argmax(order == gt[:, None], axis=1)
    medoids = medoids_reference(ctx.train_xy, ctx.train_labels, ctx.logits.shape[1])
    medoid_xy = ctx.train_xy[medoids]
    errors = np.linalg.norm(medoid_xy[order[:, 0]] - ctx.test_xy[valid], axis=1)
    return {
        "sr_top1": np.mean(rank < 1), "sr_top5": np.mean(rank < 5),
        "nsr_top1": np.mean((rank < 1) / ctx.class_sizes[gt]), "loc_median_m": np.median(errors),
    }


def timed(fn, *args):
    start = time.perf_counter()
    result = fn(*args)
    return result, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)

    print("| measurement | vpcframe (s) | reference (s) | speed-up | check |")
    print("|---|---|---|---|---|")
    ctx = nclt_like_context(rng)
    fast, t_fast = timed(all_metrics, ctx)
    fresh = EvalContext(ctx.logits, ctx.gt_labels, ctx.class_sizes, ctx.train_xy, ctx.train_labels,
                        ctx.test_xy)
    ref, t_ref = timed(reference_metrics, fresh)
    agree = all(np.isclose(fast[key], value) for key, value in ref.items())
    m = len(ctx.gt_labels)
    print(f"| 5 metrics + per-class table, 24k test × 728 classes, 20k train | {t_fast:.2f} "
          f"({m / t_fast:,.0f} test img/s) | {t_ref:.2f} (SR, NSR, loc. median only) | "
          f"x{t_ref / t_fast:.1f} | {'same values' if agree else 'MISMATCH'} |")
    if not agree:
        raise SystemExit(f"metrics disagree: {fast} vs {ref}")

    top, t_top = timed(top_classes, ctx.logits, 5)
    order, t_sort = timed(lambda x: np.argsort(-x, axis=1, kind="stable")[:, :5], ctx.logits)
    same = np.array_equal(top, order)
    print(f"| top-5 classes, 24k × 728 | {t_top:.3f} | {t_sort:.3f} (stable argsort) | "
          f"x{t_sort / t_top:.1f} | {'identical' if same else 'MISMATCH'} |")
    if not same:
        raise SystemExit("top-5 classes disagree with the stable argsort")

    for n_train, n_classes in ((20_000, 10), (20_000, 728), (20_000, 4000), (20_000, 15_000)):
        xy = rng.uniform(0, 1000, (n_train, 2))
        labels = rng.permutation(np.arange(n_train) % n_classes)
        got, t_med = timed(class_medoids, xy, labels, n_classes)
        want, t_loop = timed(medoids_reference, xy, labels, n_classes)
        ok = np.array_equal(got.index, want)
        print(f"| medoids, {n_train // 1000}k images in {n_classes} classes | {t_med:.3f} | "
              f"{t_loop:.3f} (cdist per class) | x{t_loop / t_med:.1f} | "
              f"{'identical' if ok else 'MISMATCH'} |")
        if not ok:
            raise SystemExit("medoids disagree with brute force")

    big = rng.normal(0, 100, (30_000, 2))
    tracemalloc.start()
    result, t_big = timed(class_medoids, big, np.zeros(len(big), dtype=np.int64), 1)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    sub = big[:6000]
    exact = class_medoids(sub, np.zeros(6000, dtype=np.int64), 1).index[0]
    brute = int(np.argmin(cdist(sub, sub).sum(axis=1)))
    full_gb = len(big) ** 2 * 8 / 1e9
    check = "identical" if exact == brute else "MISMATCH"
    print(f"| medoid of one 30k-image class | {t_big:.2f}, peak {peak / 2**20:.0f} MiB | "
          f"needs a {full_gb:.1f} GB matrix | – | 6k subset {check} |")
    if exact != brute:
        raise SystemExit("big-class medoid disagrees with brute force")
    del result


if __name__ == "__main__":
    main()
