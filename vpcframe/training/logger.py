"""An MLFlowLogger that writes into a run created (and ended) by vpcframe itself."""

from __future__ import annotations

import os

from pytorch_lightning.loggers import MLFlowLogger
from pytorch_lightning.utilities import rank_zero_only


class SharedRunMLFlowLogger(MLFlowLogger):
    """Logs Lightning's ``train/``/``val/`` curves into an existing run.

    The run is created in the launching process before training, so that spawned DDP ranks log
    into the same run (a logger left to create its own run leaves two RUNNING runs without
    metrics under ``ddp_spawn``), and terminated by vpcframe after evaluation; Lightning's own
    ``finalize`` must therefore not mark it FINISHED half-way.
    """

    def __init__(self, tracking_uri: str, run_id: str) -> None:
        super().__init__(tracking_uri=tracking_uri, run_id=run_id, log_model=False)

    @property
    def experiment(self):  # noqa: D102
        # Lightning's property calls mlflow.set_tracking_uri, which also sets
        # $MLFLOW_TRACKING_URI for the whole process: a second run composed in this process
        # (a notebook, a test) would take this run's store as its tracking.uri. Undo that.
        before = os.environ.get("MLFLOW_TRACKING_URI")
        try:
            return super().experiment
        finally:
            if before is None:
                os.environ.pop("MLFLOW_TRACKING_URI", None)
            else:
                os.environ["MLFLOW_TRACKING_URI"] = before

    @rank_zero_only
    def log_metrics(self, metrics, step=None) -> None:  # noqa: D102
        # #21: Lightning adds "epoch" to every logged dict; its last value is max_epochs - 1 in
        # every run (constant by construction); MLflow's step already orders the curves.
        super().log_metrics({k: v for k, v in metrics.items() if k != "epoch"}, step)

    @rank_zero_only
    def finalize(self, status: str = "success") -> None:  # noqa: D102 - see class docstring
        return None
