"""Generated inputs for plugin tests: trajectories (with stops, reversals, single images),
sessions and evaluation contexts. Deterministic for a seed; nothing is read from disk.

Units follow ``vpcframe/types.py``: ``utime`` int64 microseconds, ``xy`` float64 metres,
``yaw`` float64 radians.
"""

from __future__ import annotations

import numpy as np

from vpcframe.plugins.contracts import EvalContext
from vpcframe.types import Poses, Session

#: Names of the trajectories :func:`make_poses` draws (``kind=``).
TRAJECTORIES = ("loop", "stops", "reversal", "straight", "single", "pair", "standing")


def make_poses(n: int = 120, kind: str = "loop", seed: int = 0, step_m: float = 1.5) -> Poses:
    """``n`` poses of a robot driving a trajectory of the given ``kind``:

    * ``loop``: a closed rectangle driven once, heading along the motion;
    * ``stops``: the loop with three long stops (the position held while time runs on, then
      driving on from there: no step is longer than ``step_m``);
    * ``reversal``: out along a street and back (the heading flips by 180°);
    * ``straight``: one straight line;
    * ``single`` / ``pair``: one / two images (``n`` ignored);
    * ``standing``: every image at the same position (zero travelled distance).

    Positions get a little seeded noise (5 cm); time steps are 0.2 s.
    """
    rng = np.random.default_rng(seed)
    if kind == "single":
        n = 1
    elif kind == "pair":
        n = 2
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    steps = np.full(n, step_m)
    steps[0] = 0.0
    if kind == "stops" and n >= 8:  # the robot stands still (time runs on), then drives on
        for start in (n // 5, n // 2, 4 * n // 5):
            steps[start + 1: start + 1 + max(2, n // 10)] = 0.0
    s = np.cumsum(steps)
    if kind in ("loop", "stops", "single", "pair"):
        side = max(step_m, s[-1] / 4 if n > 1 else step_m)
        u = np.mod(s, 4 * side) / side
        edge = np.minimum(u.astype(int), 3)
        t = u - edge
        corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=np.float64) * side
        xy = corners[edge] + (corners[edge + 1] - corners[edge]) * t[:, None]
        yaw = np.array([0.0, np.pi / 2, np.pi, -np.pi / 2])[edge]
    elif kind == "reversal":
        half = (n + 1) // 2
        out = np.arange(half) * step_m
        back = out[::-1][: n - half]
        xy = np.stack([np.concatenate([out, back]), np.zeros(n)], axis=1)
        yaw = np.concatenate([np.zeros(half), np.full(n - half, np.pi)])
    elif kind == "straight":
        xy = np.stack([s, np.zeros(n)], axis=1)
        yaw = np.zeros(n)
    elif kind == "standing":
        xy = np.zeros((n, 2))
        yaw = np.zeros(n)
    else:
        raise ValueError(f"kind must be one of {', '.join(TRAJECTORIES)}, got {kind!r}")
    if kind != "standing":
        xy = xy + rng.normal(0.0, 0.05, xy.shape)
    utime = 1_000_000 + np.arange(n, dtype=np.int64) * 200_000
    return Poses(utime, xy.astype(np.float64), np.asarray(yaw, dtype=np.float64))


def make_session(n: int = 60, image_size: int = 16, kind: str = "loop", seed: int = 0,
                 name: str = "session") -> Session:
    """A :class:`Session` of ``n`` random ``(image_size, image_size, 3)`` uint8 images on the
    trajectory :func:`make_poses` ``(n, kind, seed)``."""
    poses = make_poses(n, kind, seed)
    rng = np.random.default_rng(seed + 1)
    images = rng.integers(0, 256, (len(poses), image_size, image_size, 3), dtype=np.uint8)
    return Session(name, poses, images, fingerprint=f"testing-{name}-{kind}-{len(poses)}-{seed}")


def make_eval_context(n_train: int = 80, n_test: int = 50, n_classes: int = 6, seed: int = 0,
                      invalid_share: float = 0.2) -> EvalContext:
    """An :class:`EvalContext` as the pipeline builds it: ``n_classes`` classes of contiguous
    training images along a loop, logits that favour the true class, and about
    ``invalid_share`` of the test images invalid (``gt_labels == -1``). Every class has at
    least one training image."""
    if n_classes < 1 or n_train < n_classes:
        raise ValueError(f"need 1 <= n_classes <= n_train, got {n_classes} and {n_train}")
    rng = np.random.default_rng(seed)
    train = make_poses(n_train, "loop", seed)
    train_labels = (np.arange(n_train) * n_classes // n_train).astype(np.int64)
    class_sizes = np.bincount(train_labels, minlength=n_classes).astype(np.int64)
    pick = rng.integers(0, n_train, n_test)
    test_xy = train.xy[pick] + rng.normal(0, 1.0, (n_test, 2))
    gt = train_labels[pick].copy()
    gt[rng.random(n_test) < invalid_share] = -1
    logits = rng.normal(0, 1, (n_test, n_classes)).astype(np.float32)
    valid = gt >= 0
    logits[np.flatnonzero(valid), gt[valid]] += 1.5
    return EvalContext(logits=logits, gt_labels=gt.astype(np.int64), class_sizes=class_sizes,
                       train_xy=train.xy, train_labels=train_labels, test_xy=test_xy)
