"""A Hydra job's life on the tracking store: :class:`Job` (the sequence is in
docs/ARCHITECTURE.md, "The run object, the Job and the recorder").

The single job (``vpcframe/cli/app.py: run_job``) and a sweep's parent run
(``vpcframe/tracking/sweep.py``) start their MLflow runs through the same :meth:`Job.start_run`;
the run ends when its ``with`` block ends (:class:`~vpcframe.tracking.mlflow_run.JobRun`).
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping

from omegaconf import DictConfig, OmegaConf

from vpcframe.config.digest import config_hash
from vpcframe.config.objective import Objective, parse_objective
from vpcframe.config.run import RunConfig, load_run, section
from vpcframe.config.schema import TrackingConfig
from vpcframe.tracking import names, offline
from vpcframe.tracking.params import job_run_name
from vpcframe.tracking.redact import Redactor, install_redaction, secrets_of_command_line
from vpcframe.tracking.slurm import requeued, slurm_tags
from vpcframe.tracking.sweep_labels import job_params, job_tags, parent_tags
from vpcframe.training.rank_launch import check_rank_launch

if TYPE_CHECKING:  # mlflow, torch: imported when a run starts, not when a sweep is built
    from vpcframe.tracking.mlflow_run import JobRun
    from vpcframe.tracking.recorder import RunRecorder
    from vpcframe.training.job_checkpoints import JobCheckpoints

log = logging.getLogger(__name__)


class Job:
    """One Hydra job (or a sweep's parent): its folder, its redaction, its tracking section.

    Args:
        job_dir: the job's output folder (a sweep's folder for its parent run).
        redactor: what hides secrets in everything written or printed.
        overrides: the job's command-line overrides, redacted.
        tracking: the validated ``tracking`` section (a job's is set by :meth:`validate`).
        hydra_cfg: Hydra's runtime config (the default run name), ``None`` for a sweep.
    """

    def __init__(self, job_dir: Path, redactor: Redactor, overrides: str,
                 tracking: TrackingConfig | None = None, hydra_cfg: Any = None) -> None:
        self.dir = Path(job_dir)
        self._tracking = tracking
        self.redactor = redactor
        self.overrides = overrides
        self.hydra_cfg = hydra_cfg
        self.run: RunConfig | None = None
        self.objective: Objective | None = None
        self.digest: str | None = None

    @classmethod
    def from_hydra(cls, cfg: DictConfig, hydra_cfg: Any) -> Job:
        """The job Hydra is running; installs its redaction before anything is checked or
        written (the URI is read as given: its section is validated by :meth:`validate`)."""
        job_dir = Path(hydra_cfg.runtime.output_dir)
        redactor = _install_redactor(str(cfg.tracking.uri))
        if hydra_cfg.output_subdir is not None:
            redactor.rewrite_tree(job_dir / str(hydra_cfg.output_subdir))
        redactor.rewrite_file(job_dir.parent / "multirun.yaml")  # a sweep's copy of the overrides
        return cls(job_dir, redactor, redactor(" ".join(hydra_cfg.overrides.task)),
                   hydra_cfg=hydra_cfg)

    @classmethod
    def for_sweep(cls, config: DictConfig) -> Job:
        """The parent of the sweep whose config (with its ``hydra`` node) is ``config``."""
        tracking = section(config, "tracking", TrackingConfig)
        redactor = _install_redactor(tracking.uri)
        return cls(Path(str(config.hydra.sweep.dir)), redactor,
                   redactor(" ".join(config.hydra.overrides.task)), tracking)

    @property
    def tracking(self) -> TrackingConfig:
        """The validated ``tracking`` section."""
        if self._tracking is None:
            raise RuntimeError("Job.validate comes first")
        return self._tracking

    def validate(self, cfg: DictConfig) -> RunConfig:
        """The run object of ``cfg`` (every parameter checked, before any work)."""
        self.run = load_run(cfg)
        check_rank_launch(self.run.config.trainer)  # one process owns the run and the folder
        self._tracking = self.run.config.tracking
        offline.apply_server_timeout(self.tracking.server_timeout_s)  # reliab-b #27.3: bounded waits
        self.objective = parse_objective(self.tracking.objective, cfg.metrics)  # direction: #24
        self.digest = config_hash(self.run.resolved)
        return self.run

    def completed_metrics(self) -> dict[str, float] | None:
        """With ``tracking.skip_completed``: the metrics of a FINISHED run of the same config
        (:mod:`vpcframe.tracking.completed`), else ``None``."""
        if not self.tracking.skip_completed:
            return None
        from vpcframe.tracking.completed import completed_metrics

        return completed_metrics(self.tracking.uri, self.tracking.experiment, self._digest())

    def start_run(self, run_name: str, tags: Mapping[str, str],
                  parent_run_id: str | None = None) -> JobRun:
        """Create the MLflow run (RUNNING) in the ``tracking`` section's store and experiment,
        tagged with the redacted overrides and ``tags``."""
        from vpcframe.tracking.mlflow_run import start_job_run

        return start_job_run(
            tracking_uri=self.tracking.uri, experiment=self.tracking.experiment,
            # redacted: a name may pull a secret in (${oc.env:MLFLOW_TRACKING_PASSWORD})
            run_name=self.redactor(run_name),
            tags={names.OVERRIDES_TAG: self.overrides or "(none)", **tags},
            parent_run_id=parent_run_id, artifact_location=self.tracking.artifact_location)

    def start(self) -> JobRun:
        """Write ``config.yaml`` (redacted) and create the job's run, a child of the sweep's
        parent run in a multirun; a tracking server's run gets a client that journals the
        records when the server is lost (:mod:`vpcframe.tracking.offline`)."""
        from vpcframe.tracking.mlflow_run import parent_run_id_from_env

        resolved = self._resolved()
        (self.dir / names.CONFIG_ARTIFACT).write_text(self.redactor(OmegaConf.to_yaml(resolved)))
        name = self.tracking.run_name or job_run_name(resolved, self.hydra_cfg)
        run = self.start_run(name, {names.OUTPUT_DIR_TAG: str(self.dir),
                                    names.CONFIG_HASH_TAG: self._digest(),
                                    **slurm_tags()},  # #23: slurm.job_id ... under SLURM
                             parent_run_id_from_env())
        offline.guard(run, self.dir)  # reliab-b #27.3: a lost server → journal, one line
        return run

    def begin(self, run: JobRun,
              stop_softly: Callable[..., None] | None = None) -> tuple[RunRecorder, JobCheckpoints]:
        """Inside the run's ``with`` block: register the resume checkpoints (``stop_softly``:
        the process's signal hook for ``fit``), tag the run with the run it resumes, log the
        params and ``config.yaml``. Returns the recorder and the checkpoints of the pipeline."""
        from vpcframe.tracking.recorder import RunRecorder
        from vpcframe.training.job_checkpoints import configure_job

        spec, resolved = self._spec(), self._resolved()
        cfg = spec.config
        resume = cfg.resume or requeued()  # #23: a requeued SLURM job resumes its fit
        checkpoints = configure_job(resolved, spec.outputs, cfg.trainer.ckpt_path, resume,
                                    run.run_id, stop_softly)
        previous = checkpoints.previous_run() if checkpoints.resume_path() else None
        if previous:
            run.set_tags({names.RESUMED_FROM_TAG: previous})
            log.info("resuming the fit of MLflow run %s", previous)
        run.log_params(self.redactor.mapping(job_params(resolved)))  # #21: what a reader needs
        run.set_tags(self.redactor.mapping(job_tags(resolved, parent_tags(run))))
        run.log_artifact(self.dir / names.CONFIG_ARTIFACT)
        return RunRecorder.of(spec, self.dir, run), checkpoints

    def _spec(self) -> RunConfig:
        if self.run is None or self.digest is None:
            raise RuntimeError("Job.validate comes first")
        return self.run

    def _resolved(self) -> dict[str, Any]:
        return dict(self._spec().resolved)

    def _digest(self) -> str:
        self._spec()
        return str(self.digest)


def _install_redactor(tracking_uri: str) -> Redactor:
    """The redactor of the command line's, the environment's and the tracking URI's secrets,
    installed on the process's logs and streams."""
    redactor = secrets_of_command_line(sys.argv[1:], os.environ, tracking_uri)
    install_redaction(redactor)
    return redactor
