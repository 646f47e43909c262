"""Builders shared by the evaluation tests (importable thanks to conftest's sys.path)."""

from __future__ import annotations

import numpy as np

from vpcframe.plugins.contracts import EvalContext


def make_context(logits, gt_labels, train_labels, train_xy=None, test_xy=None) -> EvalContext:
    """An EvalContext whose class sizes are counted from ``train_labels``."""
    logits = np.asarray(logits, dtype=np.float32)
    train_labels = np.asarray(train_labels, dtype=np.int64)
    m, c = logits.shape
    if train_xy is None:
        train_xy = np.zeros((len(train_labels), 2))
    if test_xy is None:
        test_xy = np.zeros((m, 2))
    return EvalContext(
        logits=logits,
        gt_labels=np.asarray(gt_labels, dtype=np.int64),
        class_sizes=np.bincount(train_labels, minlength=c).astype(np.int64),
        train_xy=np.asarray(train_xy, dtype=np.float64),
        train_labels=train_labels,
        test_xy=np.asarray(test_xy, dtype=np.float64),
    )


def random_context(seed: int = 0, n_train: int = 300, n_test: int = 120, n_classes: int = 12):
    """A consistent random context: classes are contiguous stretches of a noisy line, test
    images near training images, logits favouring the true class, about 10% invalid."""
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, 1000, n_train))
    train_xy = np.stack([t, 5 * np.sin(t / 50)], axis=1) + rng.normal(0, 1, (n_train, 2))
    train_labels = np.minimum((t / 1000 * n_classes).astype(np.int64), n_classes - 1)
    nearest = rng.integers(0, n_train, n_test)
    test_xy = train_xy[nearest] + rng.normal(0, 3, (n_test, 2))
    gt = train_labels[nearest].copy()
    gt[rng.random(n_test) < 0.1] = -1
    logits = rng.normal(0, 1, (n_test, n_classes))
    logits[np.arange(n_test), train_labels[nearest]] += 1.5
    return make_context(logits, gt, train_labels, train_xy, test_xy)


def sessions_for(ctx: EvalContext, size: int = 24, seed: int = 0):
    """Train and test :class:`Session` objects matching ``ctx``: images whose colour encodes the
    position (so neighbours look alike), poses from the context's positions."""
    from vpcframe.types import Poses, Session

    rng = np.random.default_rng(seed)

    def session(name: str, xy: np.ndarray) -> Session:
        n = len(xy)
        span = np.ptp(xy, axis=0) + 1e-9
        colour = (xy - xy.min(axis=0)) / span  # (n, 2) in [0, 1]
        images = np.empty((n, size, size, 3), dtype=np.uint8)
        images[..., 0] = (255 * colour[:, 0])[:, None, None]
        images[..., 1] = (255 * colour[:, 1])[:, None, None]
        images[..., 2] = rng.integers(0, 256, (n, size, size))
        poses = Poses(np.arange(n, dtype=np.int64) * 200_000, np.asarray(xy, float), np.zeros(n))
        return Session(name, poses, images, fingerprint=f"{name}-{n}")

    return session("train-day", ctx.train_xy), session("test-day", ctx.test_xy)
