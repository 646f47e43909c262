"""The run object: the whole config of one job, validated once, before anything runs.

:func:`load_run` turns Hydra's composed config into a frozen :class:`RunConfig`: every plugin
constructed from its section (its config dataclass checks its parameters), every other section
as its dataclass of ``vpcframe/config/schema.py`` (checked in ``__post_init__``), the checks
that need two of them (``discovery.rounds`` against the strategy), and the extractor's weights
found. A bad value fails here with a ``ValueError`` naming its key; what runs afterwards (the
pipeline, the :class:`~vpcframe.tracking.job.Job`) reads the run object only, never the raw
config.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from omegaconf import DictConfig, OmegaConf

from vpcframe.config.schema import DiscoveryConfig, RootConfig
from vpcframe.plugins.contracts import Dataset, Extractor, Metric, Strategy
from vpcframe.plugins.registry import PluginRegistry, get_registry
from vpcframe.strategies.class_target import ClassTargetConfig, with_class_target


@dataclass(frozen=True)
class RunConfig:
    """One job's validated config.

    Attributes:
        config: every non-plugin section (``config.trainer``, ``config.tracking``, ...) and
            ``seed`` / ``resume``, as the frozen dataclasses of the schema.
        dataset, strategy, extractor: the selected plugins, constructed.
        metrics: the metric plugins by their key under ``metrics``.
        resolved: the plain resolved config (the run's params, ``config.yaml``, its hash).
    """

    config: RootConfig
    dataset: Dataset
    strategy: Strategy
    extractor: Extractor
    metrics: Mapping[str, Metric]
    resolved: Mapping[str, Any]

    @property
    def seed(self) -> int:
        """``seed``: Lightning (and its workers), the partition, the plots' samples."""
        return self.config.seed

    @property
    def cache_dir(self) -> Path:
        """``paths.cache``, absolute: the worlds, decoded images and features."""
        return Path(self.config.paths.cache).expanduser().resolve()

    @property
    def outputs(self) -> Path:
        """``paths.outputs``, absolute."""
        return Path(self.config.paths.outputs).expanduser().resolve()


def section(cfg: DictConfig, key: str, cls: type) -> Any:
    """``cfg.<key>`` as a ``cls`` instance: ``to_object`` calls the constructor with the merged
    values, so the dataclass's ``__post_init__`` checks the final config (ValueError naming the
    key). The node is resolved first: its interpolations may point outside it (``paths.cache``
    is ``${paths.outputs}/cache``)."""
    node = cfg.get(key)
    values = OmegaConf.to_container(node, resolve=True) if node is not None else {}
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(cls), values))


def load_run(cfg: DictConfig, registry: PluginRegistry | None = None,
             schema: type[RootConfig] = RootConfig) -> RunConfig:
    """Validate ``cfg`` (a composed config) into a :class:`RunConfig`.

    Raises ``ValueError`` naming the bad key, or a plugin error, before any work. The sections
    are the dataclass-valued fields of ``schema`` (the one stored as Hydra's schema): a new one
    needs no change here.
    """
    registry = registry or get_registry()
    if not cfg.get("metrics"):
        raise ValueError("metrics: select at least one metric plugin, e.g. metrics=[sr,loss]")
    sections = {f.name: section(cfg, f.name, f.default_factory)
                for f in dataclasses.fields(schema)
                if isinstance(f.default_factory, type) and dataclasses.is_dataclass(f.default_factory)}
    config = schema(seed=cfg.get("seed", 0), resume=cfg.get("resume", False), **sections)
    config.freeze()
    run = RunConfig(
        config=config,
        dataset=registry.create("dataset", cfg.dataset),
        # class_target.n_classes set: the strategy's K (or M, img_max) is searched (#26).
        strategy=with_class_target(registry.create("strategy", cfg.strategy),
                                   section(cfg, "class_target", ClassTargetConfig)),
        extractor=registry.create("extractor", cfg.extractor),
        metrics={key: registry.create("metric", node) for key, node in cfg.metrics.items()},
        resolved=OmegaConf.to_container(cfg, resolve=True),
    )
    check_rounds(config.discovery, run.strategy)
    run.extractor.check_weights()  # missing weights fail here, not mid-run (torch not imported)
    return run


def check_rounds(cfg: DiscoveryConfig, strategy: Strategy) -> None:
    """Raise ValueError naming ``discovery.rounds`` when ``rounds > 1`` is asked of a strategy
    that partitions without features (a second round would repeat the first)."""
    rounds = cfg.rounds
    if rounds > 1 and not strategy.needs_features:
        name = strategy.config.name or type(strategy).__name__
        raise ValueError(
            f"discovery.rounds={rounds} re-partitions with the fine-tuned network's features, "
            f"but strategy {name!r} uses no features (needs_features is false); use "
            f"discovery.rounds=1 or a strategy that uses features (e.g. strategy=location_appearance)"
        )
