"""The study behind a sweep: storage, sampler, pruner, the trial budget, results and plots.

Trial states and the budget (``hydra.sweeper.n_trials``, counted across runs and processes):
COMPLETE, PRUNED, RUNNING / WAITING, and FAIL with the user attribute ``vpcframe.job_failed``
(the job itself failed, so asking again would fail again) count; a FAIL without it (a signal
cut the trial, or its process died and the heartbeat went stale) does not, so rerunning the
command resumes the study where it stopped and no COMPLETE trial is run twice.
"""


import logging
import time
from pathlib import Path
from typing import Any

from hydra_plugins.vpcframe_optuna_sweeper.config import PRUNERS, SAMPLERS
from hydra_plugins.vpcframe_optuna_sweeper.space import SearchSpaceError

log = logging.getLogger(__name__)

#: User attribute of a trial whose job failed (counted in the budget, never re-asked).
JOB_FAILED_ATTR = "vpcframe.job_failed"
#: User attribute of a trial asked together with another process's last one (never launched).
SURPLUS_ATTR = "vpcframe.surplus"
#: User attribute a job's pruning callback sets (the epoch it stopped at).
PRUNED_EPOCH_ATTR = "vpcframe.pruned_epoch"


def _error(text: str) -> SearchSpaceError:
    return SearchSpaceError(f"vpcframe: error: {text}")


def check_options(cfg: Any) -> None:
    """Reject bad ``hydra.sweeper.*`` values in one line, before the sweep starts."""
    if cfg.sampler.name not in SAMPLERS:
        raise _error(f"hydra.sweeper.sampler.name={cfg.sampler.name}: expected one of "
                     f"{', '.join(SAMPLERS)}")
    if cfg.pruner.name not in PRUNERS:
        raise _error(f"hydra.sweeper.pruner.name={cfg.pruner.name}: expected one of {', '.join(PRUNERS)}")
    if int(cfg.n_trials) < 1 or int(cfg.n_jobs) < 1:
        raise _error(f"hydra.sweeper.n_trials={cfg.n_trials}, n_jobs={cfg.n_jobs}: expected >= 1")
    if str(cfg.direction) not in ("maximize", "minimize"):
        raise _error(f"hydra.sweeper.direction={cfg.direction}: expected maximize or minimize")
    if cfg.storage and not cfg.study_name:
        raise _error(f"hydra.sweeper.storage={_safe_url(cfg.storage)} needs hydra.sweeper.study_name "
                     "(the name a rerun resumes)")
    if cfg.storage and "://" not in str(cfg.storage):
        raise _error(f"hydra.sweeper.storage={cfg.storage}: expected an RDB URL such as "
                     "sqlite:////abs/path/optuna.db or postgresql+psycopg2://user@host/db")


def _safe_url(url: str) -> str:
    """``url`` without a password (``user:***@host``)."""
    head, sep, tail = str(url).partition("://")
    if "@" in tail:
        cred, _, host = tail.rpartition("@")
        tail = f"{cred.split(':')[0]}:***@{host}"
    return head + sep + tail


def storage_url(cfg: Any, sweep_dir: Path) -> str:
    """``hydra.sweeper.storage``, or an SQLite file in the sweep folder (a private study that
    the jobs' processes can still report to)."""
    if cfg.storage:
        return str(cfg.storage)
    sweep_dir.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{sweep_dir.resolve() / 'optuna.db'}"


#: Tries at opening a storage whose schema another process is creating at the same moment.
SCHEMA_RACE_TRIES = 6


def engine_kwargs(url: str) -> dict:
    """SQLAlchemy engine options of a study storage: on SQLite, wait up to 60 s for a lock
    (the sweeper's process and its jobs' reporters write to one file)."""
    return {"connect_args": {"timeout": 60}} if url.startswith("sqlite") else {}


def make_storage(url: str, cfg: Any) -> Any:
    """An RDB storage with heartbeats (trials of a dead process go FAIL after ``grace_period``).

    Several sweeper processes may open one new storage at once (``hydra.sweeper.storage`` shared
    by two commands): Optuna creates the tables, then stamps the schema version, each step checked
    first and then done, so the slower process fails with "table ... already exists" or a
    duplicate version row. When the schema has appeared meanwhile, that failure is the race and
    opening it again succeeds (everything is then found); any other failure is raised at once.
    """
    import optuna
    import sqlalchemy.exc

    engine = engine_kwargs(url)
    for attempt in range(SCHEMA_RACE_TRIES):
        try:
            return optuna.storages.RDBStorage(url, engine_kwargs=engine,
                                              heartbeat_interval=int(cfg.heartbeat_interval),
                                              grace_period=int(cfg.grace_period))
        except sqlalchemy.exc.DBAPIError as exc:
            if attempt + 1 == SCHEMA_RACE_TRIES or not _schema_exists(url, engine):
                raise
            log.info("study storage %s: its schema was being created by another process (%s); "
                     "opening it again", _safe_url(url), type(exc.orig).__name__)
            time.sleep(0.05 * 2**attempt)
    raise AssertionError("unreachable")


def _schema_exists(url: str, engine_kwargs: dict) -> bool:
    """Whether ``url`` holds any of Optuna's tables or its schema stamp yet (False when it cannot
    even be read: then the failure was not a race)."""
    import sqlalchemy
    from optuna.storages._rdb import models

    try:
        engine = sqlalchemy.create_engine(url, **engine_kwargs)
        try:
            names = set(sqlalchemy.inspect(engine).get_table_names())
        finally:
            engine.dispose()
    except sqlalchemy.exc.SQLAlchemyError:
        return False
    return bool(names & {*models.BaseModel.metadata.tables, "alembic_version"})


def make_pruner(name: str, args: dict) -> Any:
    import optuna

    try:
        return getattr(optuna.pruners, PRUNERS[name])(**dict(args))
    except TypeError as exc:
        raise _error(f"hydra.sweeper.pruner.args for {name}: {exc}") from exc


def make_sampler(cfg: Any) -> Any:
    import optuna

    args = dict(cfg.args or {})
    if cfg.seed is not None:
        args["seed"] = int(cfg.seed)
    try:
        return getattr(optuna.samplers, SAMPLERS[cfg.name])(**args)
    except TypeError as exc:
        raise _error(f"hydra.sweeper.sampler.args for {cfg.name}: {exc}") from exc


def open_study(cfg: Any, url: str) -> Any:
    """Create the study, or load it when it exists (a rerun, or another sweeper process)."""
    import optuna

    storage = make_storage(url, cfg)
    study = optuna.create_study(
        storage=storage, study_name=cfg.study_name or "vpc_optuna", direction=str(cfg.direction),
        sampler=make_sampler(cfg.sampler), pruner=make_pruner(cfg.pruner.name, cfg.pruner.args),
        load_if_exists=True)
    optuna.storages.fail_stale_trials(study)
    return study


def counted_trials(study: Any, below: int | None = None) -> int:
    """The trials that count against ``n_trials`` (module docstring); with ``below``, only
    those numbered lower (the ones asked before trial ``below``)."""
    from optuna.trial import TrialState

    n = 0
    for trial in study.get_trials(deepcopy=False):
        if below is not None and trial.number >= below:
            continue
        if trial.state == TrialState.FAIL:
            n += bool(trial.user_attrs.get(JOB_FAILED_ATTR))
        else:
            n += 1
    return n


def write_results(study: Any, sweep_dir: Path) -> Path | None:
    """``<sweep dir>/optimization_results.yaml`` (best value and parameters, trial counts)."""
    import yaml
    from optuna.trial import TrialState

    states = [t.state for t in study.get_trials(deepcopy=False)]
    counts = {s.name: states.count(s) for s in TrialState if states.count(s)}
    if TrialState.COMPLETE not in states:
        log.warning("study %s: no completed trial yet (%s)", study.study_name, counts)
        return None
    best = study.best_trial
    path = sweep_dir / "optimization_results.yaml"
    path.write_text(yaml.safe_dump({"name": "vpc_optuna", "study_name": study.study_name,
                                    "best_value": float(best.value), "best_trial": best.number,
                                    "best_params": dict(best.params), "trials": counts}))
    log.info("study %s: best value %.6g at trial %d %s (%s)", study.study_name, best.value,
             best.number, best.params, counts)
    return path


def draw_plots(study: Any, out_dir: Path) -> list[Path]:
    """Optimization history and parameter importance (matplotlib) as PNG files in ``out_dir``;
    a plot Optuna cannot draw yet (too few completed trials) is skipped with a warning."""
    import matplotlib.pyplot as plt
    from optuna.visualization import matplotlib as ovm

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, draw in (("optimization_history", ovm.plot_optimization_history),
                       ("param_importances", ovm.plot_param_importances)):
        try:
            axes = draw(study)
            figure = getattr(axes, "figure", None) or axes.flat[0].figure
            figure.set_size_inches(8, 5)
            figure.tight_layout()
            path = out_dir / f"{name}.png"
            figure.savefig(path, dpi=100)
            plt.close(figure)
            paths.append(path)
        except Exception as exc:  # Optuna refuses e.g. importances with one completed trial
            log.warning("study plot %s skipped: %s", name, " ".join(str(exc).split()))
    return paths
