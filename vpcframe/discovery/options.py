"""The check of the ``discovery`` section that needs the strategy, done before any data is
loaded (its ranges are checked by ``DiscoveryConfig`` itself, ``vpcframe/config/schema.py``)."""

from __future__ import annotations

from vpcframe.config.schema import DiscoveryConfig
from vpcframe.plugins.contracts import Strategy


def validate_discovery_config(cfg: DiscoveryConfig, strategy: Strategy) -> None:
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
