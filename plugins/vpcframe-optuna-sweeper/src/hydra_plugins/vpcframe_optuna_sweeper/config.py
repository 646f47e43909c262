"""The config of ``hydra/sweeper=vpc_optuna`` (``hydra.sweeper.*``), stored in Hydra's ConfigStore."""


from dataclasses import dataclass, field
from typing import Any, Dict, Optional

from hydra.core.config_store import ConfigStore

#: Sampler names and the Optuna classes they build (``hydra.sweeper.sampler.name``).
SAMPLERS = {"tpe": "TPESampler", "random": "RandomSampler", "cmaes": "CmaEsSampler",
            "qmc": "QMCSampler", "gp": "GPSampler"}
#: Pruner names and the Optuna classes they build (``hydra.sweeper.pruner.name``).
PRUNERS = {"none": "NopPruner", "median": "MedianPruner", "percentile": "PercentilePruner",
           "successive_halving": "SuccessiveHalvingPruner", "hyperband": "HyperbandPruner",
           "threshold": "ThresholdPruner"}


@dataclass
class SamplerConf:
    """``name`` (a key of :data:`SAMPLERS`), ``seed`` (None: random), ``args``: further keyword
    arguments of the Optuna sampler (``n_startup_trials``...)."""

    name: str = "tpe"
    seed: Optional[int] = None
    args: Dict[str, Any] = field(default_factory=dict)


@dataclass
class PrunerConf:
    """``name`` (a key of :data:`PRUNERS`; ``none`` never prunes), ``args``: keyword arguments
    of the Optuna pruner (``n_startup_trials``, ``n_warmup_steps``, ``lower``...)."""

    name: str = "none"
    args: Dict[str, Any] = field(default_factory=dict)


@dataclass
class VpcOptunaSweeperConf:
    """``hydra.sweeper``: see docs/SCALE.md ("Optuna") for recipes.

    - ``storage``: an Optuna RDB URL (``sqlite:///abs/path.db``, ``postgresql+psycopg2://...``);
      ``None`` keeps the study in ``<sweep dir>/optuna.db`` (private to this sweep).
    - ``study_name``: required with ``storage``; the same name and storage resume the study.
    - ``n_trials``: the study's total trial budget, counted across runs and processes (trials
      that completed, were pruned, failed in the job, or are running elsewhere); trials cut by
      a signal or whose process died (no heartbeat for ``grace_period`` s) are not counted.
    - ``n_jobs``: trials in flight at once (a new one is asked when one ends); the basic
      launcher runs jobs in this process, so one at a time.
    - ``direction``: the job returns ``tracking.objective`` as a value to maximise.
    - ``monitor``: the per-epoch metric reported for pruning, ``-`` to negate (``-val/loss``).
    - ``params``: search space, ``key: "<override value>"`` (the command line wins).
    - ``plots``: log optimization history / parameter importance to the parent run.
    """

    _target_: str = "hydra_plugins.vpcframe_optuna_sweeper.sweeper.VpcOptunaSweeper"
    storage: Optional[str] = None
    study_name: Optional[str] = None
    n_trials: int = 20
    n_jobs: int = 1
    direction: str = "maximize"
    monitor: str = "-val/loss"
    sampler: SamplerConf = field(default_factory=SamplerConf)
    pruner: PrunerConf = field(default_factory=PrunerConf)
    params: Optional[Dict[str, str]] = None
    heartbeat_interval: int = 30
    grace_period: int = 120
    plots: bool = True


ConfigStore.instance().store(group="hydra/sweeper", name="vpc_optuna", node=VpcOptunaSweeperConf,
                             provider="vpcframe_optuna_sweeper")
