"""``VpcOptunaSweeper``: ask a trial, launch it as one Hydra job, tell its result; repeat.

- **In flight**: with a launcher that runs jobs in other processes (joblib, submitit, SLURM),
  up to ``n_jobs`` trials run at once, each launched as a one-job batch from its own thread, and
  a new trial is asked as soon as one ends (not per batch). The basic launcher runs each job in
  this process, so its trials run one after another whatever ``n_jobs`` is.
- **Budget, resume, sharing**: :mod:`.study` (``n_trials`` counted in the study's storage, so a
  rerun resumes and several sweeper processes share one study).
- **Signals**: SIGTERM / SIGINT mark the trials in flight FAIL without ``vpcframe.job_failed``
  (so they do not count and a rerun asks new ones) and the signal goes on to vpcframe's app.
- Job ``k`` of the sweep folder is trial ``k`` of the study (``<sweep dir>/<trial number>``).
"""


import logging
import os
import queue
import threading
from pathlib import Path
from typing import Any, List

from hydra.core.plugins import Plugins
from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext, TaskFunction
from hydra_plugins.vpcframe_optuna_sweeper import study as studies
from hydra_plugins.vpcframe_optuna_sweeper.pruning import TRIAL_ENV, write_trial_file
from hydra_plugins.vpcframe_optuna_sweeper.space import as_override, parse_space
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)

#: The core's hook (vpcframe.training.env_callbacks) and the callback it adds to the trainer.
CALLBACKS_ENV = "VPCFRAME_TRAINER_CALLBACKS"
REPORTER = "hydra_plugins.vpcframe_optuna_sweeper.pruning:make_reporter"


class VpcOptunaSweeper(Sweeper):
    """See the module docstring and :class:`~.config.VpcOptunaSweeperConf` for the keys."""

    @staticmethod
    def preflight(config: DictConfig) -> None:
        """Check ``hydra.sweeper`` and the search space before the sweep's parent run exists
        (vpcframe's ``SweepPreflightCallback``); raises a one-line error."""
        studies.check_options(config.hydra.sweeper)
        parse_space(config.hydra.sweeper.params, list(config.hydra.overrides.task))

    def __init__(self, **options: Any) -> None:
        self.options = OmegaConf.create(options)
        studies.check_options(self.options)
        self.in_flight: dict[int, Any] = {}  # trial number -> optuna.Trial
        self._lock = threading.Lock()

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction,
              config: DictConfig) -> None:
        self.config = config
        self.hydra_context = hydra_context
        self.launcher = Plugins.instance().instantiate_launcher(
            config=config, hydra_context=hydra_context, task_function=task_function)
        self.sweep_dir = Path(str(config.hydra.sweep.dir)).absolute()

    def sweep(self, arguments: List[str]) -> Any:
        _quiet_optuna()
        space = parse_space(self.options.params, arguments)
        url = studies.storage_url(self.options, self.sweep_dir)
        study = studies.open_study(self.options, url)
        self.study, self.url, self.space = study, url, space
        log.info("Optuna study %r (%s): %d of %d trials counted so far; search space %s",
                 study.study_name, studies._safe_url(url), studies.counted_trials(study),
                 self.options.n_trials, {k: str(d) for k, d in space.distributions.items()})
        in_process = type(self.launcher).__name__ == "BasicLauncher"
        n_jobs = 1 if in_process else int(self.options.n_jobs)
        if in_process and int(self.options.n_jobs) > 1:
            log.warning("hydra.sweeper.n_jobs=%s: the basic launcher runs jobs in this process, one "
                        "at a time (use hydra/launcher=joblib for trials in parallel)", self.options.n_jobs)
        if not in_process:  # a signal here raises JobInterrupted in this (main) thread
            from vpcframe.cli import signals

            signals.install()
        heartbeat = threading.Thread(target=self._beat, daemon=True)
        heartbeat.start()
        try:
            self._loop(n_jobs, in_process)
        except BaseException as exc:
            self._abandon(exc)
            raise
        finally:
            self._stop = True
        return self._finish()

    # -- the loop ---------------------------------------------------------------------------
    def _budget_left(self) -> bool:
        import optuna

        optuna.storages.fail_stale_trials(self.study)
        return studies.counted_trials(self.study) < int(self.options.n_trials)

    def _ask(self) -> tuple[Any, list[str]] | None:
        """A new trial and its job's overrides; ``None`` when another process took the last
        trial of the budget at the same moment (this one is told FAIL, ``vpcframe.surplus``)."""
        from optuna.trial import TrialState

        trial = self.study.ask(dict(self.space.distributions))
        if studies.counted_trials(self.study, below=trial.number) >= int(self.options.n_trials):
            trial.set_user_attr(studies.SURPLUS_ATTR, True)
            self.study.tell(trial, state=TrialState.FAIL)
            return None
        pruner = OmegaConf.to_container(self.options.pruner, resolve=True)
        spec = write_trial_file(self.sweep_dir / ".optuna" / f"trial-{trial.number}.json", self.url,
                                self.study.study_name, trial, str(self.options.monitor), pruner)
        overrides = [*self.space.fixed, *(as_override(k, v) for k, v in trial.params.items()),
                     as_override(f"++hydra.job.env_set.{TRIAL_ENV}", str(spec)),
                     as_override(f"++hydra.job.env_set.{CALLBACKS_ENV}", REPORTER)]
        with self._lock:
            self.in_flight[trial.number] = trial
        log.info("trial %d: %s", trial.number, " ".join(overrides[len(self.space.fixed):-2]))
        return trial, overrides

    def _loop(self, n_jobs: int, in_process: bool) -> None:
        self._stop = False
        if in_process:
            while self._budget_left() and (asked := self._ask()) is not None:
                trial, overrides = asked
                self._tell(trial, self.launcher.launch([overrides], initial_job_idx=trial.number))
            return
        done: queue.Queue = queue.Queue()
        running = 0
        while True:
            while running < n_jobs and self._budget_left() and (asked := self._ask()) is not None:
                trial, overrides = asked
                threading.Thread(target=self._launch_one, args=(trial, overrides, done),
                                 daemon=True).start()
                running += 1
            if running == 0:
                return
            trial, result = _wait(done)
            running -= 1
            if isinstance(result, BaseException):
                raise result
            self._tell(trial, result)

    def _launch_one(self, trial: Any, overrides: list[str], done: queue.Queue) -> None:
        try:
            done.put((trial, self.launcher.launch([overrides], initial_job_idx=trial.number)))
        except BaseException as exc:  # handed to the main thread, which tells or re-raises
            done.put((trial, exc))

    def _tell(self, trial: Any, returns: Any) -> None:
        from optuna.trial import TrialState

        with self._lock:
            self.in_flight.pop(trial.number, None)
        (ret,) = returns
        try:
            value = ret.return_value
        except Exception as exc:  # the job failed: counted, never asked again
            log.warning("trial %d failed: %s", trial.number, " ".join(str(exc).split())[:300])
            trial.set_user_attr(studies.JOB_FAILED_ATTR, True)
            self.study.tell(trial, state=TrialState.FAIL)
            return
        attrs = self.study._storage.get_trial(trial._trial_id).user_attrs  # set by the job
        if studies.PRUNED_EPOCH_ATTR in attrs:
            self.study.tell(trial, state=TrialState.PRUNED)
            log.info("trial %d: PRUNED at epoch %s", trial.number, attrs[studies.PRUNED_EPOCH_ATTR])
        elif value is None:
            trial.set_user_attr(studies.JOB_FAILED_ATTR, True)
            self.study.tell(trial, state=TrialState.FAIL)
            log.warning("trial %d: the job returned no objective (FAIL)", trial.number)
        else:
            self.study.tell(trial, float(value))
            log.info("trial %d: %.6g", trial.number, float(value))

    def _abandon(self, exc: BaseException) -> None:
        """A signal or an error stopped the sweep: the trials in flight end FAIL, uncounted."""
        from optuna.trial import TrialState

        with self._lock:
            trials, self.in_flight = list(self.in_flight.values()), {}
        for trial in trials:
            try:
                trial.set_user_attr("vpcframe.interrupted", type(exc).__name__)
                self.study.tell(trial, state=TrialState.FAIL)
            except Exception as err:  # the store may be what failed
                log.warning("trial %d left as it was: %s", trial.number, err)
        if trials:
            log.warning("%s: trials %s of study %r marked FAIL (not counted; rerun the command to "
                        "resume the study)", type(exc).__name__, [t.number for t in trials],
                        self.study.study_name)

    def _beat(self) -> None:
        """Record a heartbeat for the trials in flight (a dead process's go stale)."""
        import time

        storage = self.study._storage
        while not getattr(self, "_stop", False):
            with self._lock:
                ids = [t._trial_id for t in self.in_flight.values()]
            for trial_id in ids:
                try:
                    storage.record_heartbeat(trial_id)
                except Exception:  # finished meanwhile, or the store is briefly locked
                    pass
            time.sleep(max(1, int(self.options.heartbeat_interval)))

    # -- the end ----------------------------------------------------------------------------
    def _finish(self) -> Any:
        from optuna.trial import TrialState

        self.sweep_dir.mkdir(parents=True, exist_ok=True)
        results = studies.write_results(self.study, self.sweep_dir)
        plots = studies.draw_plots(self.study, self.sweep_dir / "optuna") if self.options.plots else []
        _log_to_parent(self.config, self.study, [p for p in [results, *plots] if p is not None])
        complete = self.study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
        return [float(t.value) for t in complete]


def _quiet_optuna() -> None:
    """Heartbeats and fail_stale_trials are stable in use but flagged experimental, and Optuna
    warns that heartbeats are meant for ``Study.optimize`` (this loop records them itself)."""
    import warnings

    import optuna

    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    warnings.filterwarnings("ignore", message="Heartbeat of storage is supposed to be used")
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # this sweeper logs each trial itself


def _wait(done: queue.Queue) -> tuple[Any, Any]:
    """The next (trial, returns) from a launching thread; wakes every second so that a signal
    reaches this (main) thread's handler."""
    while True:
        try:
            return done.get(timeout=1.0)
        except queue.Empty:
            continue


def _log_to_parent(config: DictConfig, study: Any, files: list[Path]) -> None:
    """The study's files under ``optuna/`` of the sweep's parent run, its name and best value."""
    run_id = os.environ.get("VPCFRAME_MLFLOW_PARENT_RUN_ID")
    if not run_id or not files:
        return
    from mlflow.tracking import MlflowClient

    client = MlflowClient(str(config.tracking.uri))
    client.set_tag(run_id, "optuna.study_name", study.study_name)
    try:
        client.log_metric(run_id, "optuna/best_value", float(study.best_value))
    except ValueError:  # no completed trial
        pass
    for path in files:
        client.log_artifact(run_id, str(path), "optuna")
    log.info("study files logged to parent run %s under optuna/: %s", run_id,
             ", ".join(p.name for p in files))
