"""Contract checks of strategy, metric and dataset plugins, public as ``vpcframe.testing``
(extractors: :mod:`vpcframe.testing.extractor_check`; the entry point: ``entry_point.py``).

Each ``check_<kind>(cls, **params)`` builds the plugin the way the pipeline does (config composed
in Hydra, converted by the registry's converter), runs it on generated inputs and raises
``AssertionError`` naming the plugin, the parameters and the input at fault. A ``ValueError``
raised while the plugin validates its parameters is part of the contract (it must name the
parameter, ``strategy.K`` etc.); anything else is a failure.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection
from pathlib import Path
from typing import Any

import numpy as np

from vpcframe.plugins.contracts import Dataset, EvalContext, Metric, MetricDisplay, Strategy, check_labels
from vpcframe.testing.fixtures import TRAJECTORIES, make_eval_context, make_poses
from vpcframe.testing.hydra_compose import check_config


def _label(cls: type, params: dict[str, Any]) -> str:
    args = ", ".join(f"{k}={v!r}" for k, v in params.items())
    return f"{cls.__qualname__}({args})"


def _build(cls: type, name: str, params: dict[str, Any]) -> Any:
    return cls(check_config(cls, name, params))


def parameter_variants(cls: type, params: dict[str, Any]) -> list[dict[str, Any]]:
    """``params``, then for each numeric field of the config (other than ``name``) the same
    with that field doubled and, for an integer, set to 1: the plugin's own parameters are
    exercised, not only K."""
    variants = [dict(params)]
    defaults = cls.config_class()
    for f in dataclasses.fields(cls.config_class):
        value = params.get(f.name, getattr(defaults, f.name))
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        for new in ({value * 2, 1} if isinstance(value, int) else {value * 2}):
            if new != value:
                variants.append({**params, f.name: new})
    return variants


def _try_build(cls: type, name: str, params: dict[str, Any], prefix: str) -> Any | None:
    """The plugin, or ``None`` when it rejects the parameters with a ``ValueError`` naming one."""
    try:
        return _build(cls, name, params)
    except ValueError as exc:
        assert f"{prefix}." in str(exc), (f"{_label(cls, params)} rejected its parameters with a "
                                          f"message that names no {prefix}.<key>: {exc}")
        return None


def check_strategy(cls: type, name: str = "strategy_under_test", *, seeds: tuple[int, ...] = (0, 1),
                   n_images: int = 90, may_refuse: Collection[str] = (), **params: Any) -> int:
    """Check a :class:`Strategy` class over :func:`parameter_variants` of ``params`` and every
    trajectory of :data:`~vpcframe.testing.fixtures.TRAJECTORIES` (stops, reversals, a single
    image, ...). For each: ``check_inputs`` either passes or raises ``ValueError`` naming a
    ``strategy.<key>`` (the declared way to refuse an input, before any work); ``partition``
    returns ``(N,)`` integer labels contiguous from 0 (the pipeline's :func:`check_labels`),
    equal for equal seeds. A ``ValueError`` from ``partition`` fails the check, unless the
    trajectory is named in ``may_refuse`` and the message names a ``strategy.<key>``: nothing
    is skipped silently. Strategies with ``needs_features`` get seeded ``(N, 8)`` float32
    features. Returns the number of (parameters, trajectory, seed) cases that partitioned.
    """
    unknown = sorted(set(may_refuse) - set(TRAJECTORIES))
    assert not unknown, f"may_refuse: {unknown} are not trajectories ({', '.join(TRAJECTORIES)})"
    assert isinstance(cls, type) and issubclass(cls, Strategy), f"{cls!r} is not a Strategy subclass"
    done = 0
    for variant in parameter_variants(cls, params):
        strategy = _try_build(cls, name, variant, "strategy")
        if strategy is None:
            continue
        for kind in TRAJECTORIES:
            poses = make_poses(n_images, kind, seed=3)
            where = f"{_label(cls, variant)} on the {kind!r} trajectory (N={len(poses)})"
            try:
                strategy.check_inputs(len(poses))
            except ValueError as exc:
                assert "strategy." in str(exc), \
                    f"{where}: check_inputs message names no strategy.<key>: {exc}"
                continue
            features = None
            if cls.needs_features:
                features = np.random.default_rng(5).normal(size=(len(poses), 8)).astype(np.float32)
            for seed in seeds:
                try:
                    first = strategy.partition(poses, features, seed)
                    again = strategy.partition(poses, features, seed)
                except ValueError as exc:
                    if kind in may_refuse and "strategy." in str(exc):
                        continue  # declared by the caller: this input is refused on purpose
                    raise AssertionError(
                        f"{where}, seed {seed}: partition raised {exc!r}; refuse such inputs in "
                        f"check_inputs, or declare it with may_refuse=({kind!r},) if partition "
                        "must refuse it (with a message naming a strategy.<key>)") from exc
                except Exception as exc:
                    raise AssertionError(f"{where}, seed {seed}: partition raised {exc!r}") from exc
                try:
                    labels = check_labels(first, len(poses), name)
                except RuntimeError as exc:
                    raise AssertionError(f"{where}, seed {seed}: {exc}") from None
                assert np.array_equal(labels, np.asarray(again)), \
                    f"{where}: two calls with seed {seed} gave different labels"
                done += 1
    assert done, f"{_label(cls, params)}: no parameter variant partitioned any trajectory"
    return done


def check_metric(cls: type, name: str = "metric_under_test", **params: Any) -> dict[str, float]:
    """Check a :class:`Metric` class: ``compute`` returns ``{str: float}`` (NaN allowed only
    when no test image is valid), the same values twice, values that ignore the logits of
    invalid test images, and :meth:`Metric.display` gives a :class:`MetricDisplay` or ``None``
    for each key. Returns the values on :func:`make_eval_context`."""
    assert isinstance(cls, type) and issubclass(cls, Metric), f"{cls!r} is not a Metric subclass"
    metric = _build(cls, name, params)
    label = _label(cls, params)
    ctx = make_eval_context(seed=2)
    values = metric.compute(ctx)
    assert isinstance(values, dict) and values, f"{label}: compute returned {values!r}, not a non-empty dict"
    for key, value in values.items():
        assert isinstance(key, str) and key and "/" not in key, f"{label}: bad key {key!r}"
        assert isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool), \
            f"{label}: {key} = {value!r} is not a number"
        assert math.isfinite(float(value)), f"{label}: {key} = {value} on a context with valid images"
        display = cls.display(key)
        assert display is None or isinstance(display, MetricDisplay), \
            f"{label}: display({key!r}) returned {display!r}, not a MetricDisplay or None"
    assert metric.compute(ctx) == values, f"{label}: two calls on one context gave different values"
    invalid = ~ctx.valid
    if invalid.any():
        logits = ctx.logits.copy()
        logits[invalid] = np.random.default_rng(9).normal(0, 10, logits[invalid].shape)
        changed = metric.compute(EvalContext(logits, ctx.gt_labels, ctx.class_sizes, ctx.train_xy,
                                             ctx.train_labels, ctx.test_xy))
        for key, value in values.items():
            assert math.isclose(changed[key], value, rel_tol=1e-9, abs_tol=1e-12), \
                f"{label}: {key} changed with the logits of invalid test images ({value} -> {changed[key]})"
    return {key: float(value) for key, value in values.items()}


def check_dataset(cls: type, cache_dir: Path, name: str = "dataset_under_test", image_size: int = 32,
                  **params: Any) -> None:
    """Check a :class:`Dataset` class: ``load(image_size, cache_dir)`` gives a train and a test
    session of ``(N, image_size, image_size, 3)`` uint8 images with N poses sorted by time, and
    a second load gives the same images and poses."""
    assert isinstance(cls, type) and issubclass(cls, Dataset), f"{cls!r} is not a Dataset subclass"
    dataset = _build(cls, name, params)
    label = _label(cls, params)
    first = dataset.load(image_size=image_size, cache_dir=Path(cache_dir))
    for role in ("train", "test"):
        session = getattr(first, role)
        images = np.asarray(session.images)
        assert len(session) > 0, f"{label}: the {role} session is empty"
        assert images.dtype == np.uint8 and images.shape == (len(session.poses), image_size, image_size, 3), \
            f"{label}: {role} images are {images.dtype} {images.shape}, expected uint8 " \
            f"({len(session.poses)}, {image_size}, {image_size}, 3)"
        assert np.all(np.diff(session.poses.utime) >= 0), f"{label}: {role} poses are not sorted by time"
    second = _build(cls, name, params).load(image_size=image_size, cache_dir=Path(cache_dir))
    for role in ("train", "test"):
        a, b = getattr(first, role), getattr(second, role)
        assert np.array_equal(np.asarray(a.images), np.asarray(b.images)) and \
            np.array_equal(a.poses.xy, b.poses.xy), f"{label}: a second load gave another {role} session"
