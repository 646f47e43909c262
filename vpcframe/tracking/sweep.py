"""Hydra callback: one MLflow parent run per multirun sweep, its jobs' runs as children."""

from __future__ import annotations

import atexit
import logging
import os
from typing import TYPE_CHECKING, Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from vpcframe.tracking import names

if TYPE_CHECKING:  # mlflow is imported when a sweep starts, not when Hydra builds the callback
    from mlflow.tracking import MlflowClient

log = logging.getLogger(__name__)


class MlflowSweepCallback(Callback):
    """Creates the parent run at ``on_multirun_start`` and ends it at ``on_multirun_end``.

    Jobs find the parent through the ``VPCFRAME_MLFLOW_PARENT_RUN_ID`` environment variable,
    which launchers' worker processes inherit. The parent ends FAILED if any child failed (or if
    the sweep aborts before ``on_multirun_end``), FINISHED otherwise.
    """

    def __init__(self) -> None:
        self._client: MlflowClient | None = None
        self._run_id: str | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        from vpcframe.tracking.mlflow_run import SWEEP_PARENT_ENV, start_job_run

        overrides = " ".join(config.hydra.overrides.task)
        run = start_job_run(
            tracking_uri=str(config.tracking.uri),
            experiment=str(config.tracking.experiment),
            run_name=f"sweep {overrides}" if overrides else "sweep",
            tags={names.SWEEP_PARENT_TAG: "true", names.OVERRIDES_TAG: overrides},
            artifact_location=config.tracking.get("artifact_location"),
        )
        run.log_params({"sweep.overrides": overrides or "(none)"})
        self._client, self._run_id = run.client, run.run_id
        os.environ[SWEEP_PARENT_ENV] = run.run_id
        atexit.register(self._end, aborted=True)
        log.info("MLflow parent run %s for this sweep", run.run_id)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._end(aborted=False)

    def _end(self, aborted: bool) -> None:
        if self._client is None or self._run_id is None:
            return
        from vpcframe.tracking.mlflow_run import SWEEP_PARENT_ENV

        client, run_id = self._client, self._run_id
        self._client = self._run_id = None
        os.environ.pop(SWEEP_PARENT_ENV, None)
        run = client.get_run(run_id)
        children = client.search_runs(
            [run.info.experiment_id], filter_string=f"tags.`{names.PARENT_RUN_TAG}` = '{run_id}'"
        )
        failed = aborted or any(child.info.status != "FINISHED" for child in children)
        client.set_terminated(run_id, "FAILED" if failed else "FINISHED")
