"""Iterative place discovery (docs/discovery.md).

Round 1 is the usual experiment: partition with the extractor's descriptors, fine-tune,
evaluate. Each round r >= 2 partitions again with the pooled features of round r-1's
fine-tuned backbone, fine-tunes a new classifier on the new classes and evaluates it
(DeepCluster's alternation, with place classes instead of image clusters).

- :mod:`vpcframe.discovery.options`: checking ``discovery.*`` against the strategy.
- :mod:`vpcframe.discovery.descriptors`: descriptors of a checkpoint's backbone (cached).
- :mod:`vpcframe.discovery.loop`: :func:`run_rounds`, the loop over the stages.
- :mod:`vpcframe.discovery.tracking`: what each round logs to MLflow and the job folder.
"""

from vpcframe.discovery.loop import RoundInputs, RoundResult, run_rounds
from vpcframe.discovery.options import validate_discovery_config

__all__ = ["RoundInputs", "RoundResult", "run_rounds", "validate_discovery_config"]
