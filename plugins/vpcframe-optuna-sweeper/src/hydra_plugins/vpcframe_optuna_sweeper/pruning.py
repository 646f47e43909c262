"""The job's side of pruning: a Lightning callback that reports each validation epoch's value
to the job's Optuna trial and stops the fit when the study's pruner says so.

The job runs in another process (joblib, submitit, SLURM) or, with the basic launcher, in the
sweeper's. The sweeper writes ``<sweep dir>/.optuna/trial-<number>.json`` (storage URL, study,
trial id, monitored metric, pruner) and sets, for that job only (``hydra.job.env_set``),
``VPCFRAME_OPTUNA_TRIAL`` to its path and ``VPCFRAME_TRAINER_CALLBACKS`` to
:func:`make_reporter`, whose callback vpcframe's trainer adds
(:mod:`vpcframe.training.env_callbacks`). Lightning is imported only there: Hydra imports
this module whenever it scans its plugins (``vpcframe --help`` too).

A pruned trial stops training at the end of that epoch (``trainer.should_stop``); the job goes
on as usual (the best checkpoint so far is evaluated), so its MLflow run ends FINISHED, with the
tags ``vpcframe.pruned=true`` and ``vpcframe.pruned_epoch=<epoch>`` and test metrics of the
partly trained model; the sweeper then tells the trial PRUNED (never COMPLETE) in Optuna.
"""


import json
import logging
import os
from pathlib import Path
from typing import Any

from hydra_plugins.vpcframe_optuna_sweeper.study import PRUNED_EPOCH_ATTR, engine_kwargs, make_pruner

log = logging.getLogger(__name__)

#: Path of the trial's JSON file (set per job by the sweeper).
TRIAL_ENV = "VPCFRAME_OPTUNA_TRIAL"
#: MLflow tags of a pruned trial's run.
PRUNED_TAG, PRUNED_EPOCH_TAG = "vpcframe.pruned", "vpcframe.pruned_epoch"


def write_trial_file(path: Path, storage: str, study_name: str, trial: Any, monitor: str,
                     pruner: dict) -> Path:
    """Write what :class:`TrialReporter` needs for ``trial`` (an ``optuna.Trial``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"storage": storage, "study_name": study_name, "number": trial.number,
                                "trial_id": trial._trial_id, "monitor": monitor, "pruner": pruner}))
    return path


def make_reporter() -> Any:
    """A :class:`TrialReporter` callback for the trial named by ``$VPCFRAME_OPTUNA_TRIAL``."""
    import pytorch_lightning as pl

    return type("TrialReporter", (TrialReporter, pl.Callback), {})()


class TrialReporter:
    """Reports ``monitor`` (``-val/loss``: the negated validation loss) at each validation end
    (step = epoch) on global rank 0; prunes as described in the module docstring. Mixed with
    ``pytorch_lightning.Callback`` by :func:`make_reporter`."""

    def __init__(self) -> None:
        self.spec = json.loads(Path(os.environ[TRIAL_ENV]).read_text())
        monitor = str(self.spec["monitor"]).strip()
        self.sign = -1.0 if monitor.startswith("-") else 1.0
        self.metric = monitor.lstrip("-")
        self._trial: Any = None
        self._warned = False

    def _open(self) -> Any:
        import optuna

        url = self.spec["storage"]
        study = optuna.load_study(
            study_name=self.spec["study_name"],
            storage=optuna.storages.RDBStorage(url, engine_kwargs=engine_kwargs(url)),
            sampler=optuna.samplers.RandomSampler(),  # a reporter never samples
            pruner=make_pruner(self.spec["pruner"]["name"], self.spec["pruner"]["args"]))
        return optuna.trial.Trial(study, int(self.spec["trial_id"]))

    def on_validation_end(self, trainer: Any, pl_module: Any) -> None:
        if trainer.sanity_checking or trainer.global_rank != 0:
            return
        value = trainer.callback_metrics.get(self.metric)
        if value is None:
            if not self._warned:
                log.warning("pruning: %s was not logged this epoch (logged: %s); trial %s is not "
                            "reported", self.metric, ", ".join(sorted(trainer.callback_metrics)),
                            self.spec["number"])
                self._warned = True
            return
        if self._trial is None:
            self._trial = self._open()
        epoch = int(trainer.current_epoch)
        self._trial.report(self.sign * float(value), step=epoch)
        if not self._trial.should_prune():
            return
        self._trial.set_user_attr(PRUNED_EPOCH_ATTR, epoch)
        trainer.should_stop = True
        log.warning("Optuna trial %s pruned at epoch %d (%s = %.6g): training stops here",
                    self.spec["number"], epoch, self.metric, float(value))
        for logger in trainer.loggers:  # vpcframe's MLflow logger writes into the job's run
            if hasattr(logger, "run_id") and hasattr(logger, "experiment"):
                logger.experiment.set_tag(logger.run_id, PRUNED_TAG, "true")
                logger.experiment.set_tag(logger.run_id, PRUNED_EPOCH_TAG, str(epoch))
