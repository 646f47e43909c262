"""Finding a job that already ran (``tracking.skip_completed``).

Every job's run is tagged ``vpcframe.config_hash`` (:data:`vpcframe.tracking.names.CONFIG_HASH_TAG`):
a hash of its resolved config without the keys that change no result
(:func:`vpcframe.config.digest.config_hash`; the keys are declared once, as field metadata of
the schema: :func:`vpcframe.config.schema.result_neutral_keys`, which the report's averaging
reads too). With
``tracking.skip_completed=true`` a job whose hash already has a FINISHED run in the experiment
is not run again: its metrics are read from that run and returned to the sweeper, so an
interrupted sweep resumes by running the same command.
"""

from __future__ import annotations

import logging

from mlflow.entities import Run
from mlflow.tracking import MlflowClient

from vpcframe.config.resolvers import sqlite_path
from vpcframe.tracking.names import CONFIG_HASH_TAG

log = logging.getLogger(__name__)


def find_completed_run(client: MlflowClient, experiment_id: str, digest: str) -> Run | None:
    """The most recent FINISHED run of ``experiment_id`` tagged with ``digest``, or ``None``."""
    runs = client.search_runs(
        [experiment_id],
        filter_string=f"tags.`{CONFIG_HASH_TAG}` = '{digest}' and attributes.status = 'FINISHED'",
        order_by=["attributes.start_time DESC"],
        max_results=1,
    )
    return runs[0] if runs else None


def completed_metrics(tracking_uri: str, experiment: str, digest: str) -> dict[str, float] | None:
    """The metrics of the latest FINISHED run of ``experiment`` whose config hash is ``digest``
    (the run found is logged), or ``None`` when there is none (or no such experiment yet)."""
    database = sqlite_path(tracking_uri)
    if database is not None and not database.exists():
        return None  # no store yet (and opening it here would create it outside the lock)
    client = MlflowClient(tracking_uri=tracking_uri)
    found = client.get_experiment_by_name(experiment)
    if found is None:
        return None
    run = find_completed_run(client, found.experiment_id, digest)
    if run is None:
        return None
    log.info("skipping this job: its config (hash %s) already has the FINISHED run %s (%s) in "
             "experiment %r; returning that run's metrics (tracking.skip_completed=true)",
             digest, run.info.run_id, run.info.run_name, experiment)
    from vpcframe.tracking.mlflow_run import parent_run_id_from_env
    from vpcframe.tracking.sweep_labels import note_reused_run

    note_reused_run(client, run, parent_run_id_from_env())  # #21: the sweep's report has it
    return dict(run.data.metrics)
