"""How long a job waits for a tracking server that stopped answering: ``tracking.server_timeout_s``.

MLflow's client retries a failed request with urllib3 (by default 7 retries, exponential
backoff from 2 s, each request allowed 120 s): a killed server held a job for minutes.
:func:`apply_server_timeout` sets MLflow's variables for this process (and the processes it
starts) so that one request, retries included, gives up within about ``timeout_s`` seconds:

- ``MLFLOW_HTTP_REQUEST_MAX_RETRIES=3`` (4 attempts), ``MLFLOW_HTTP_REQUEST_BACKOFF_JITTER=0``,
- ``MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR=f``, ``f = timeout_s // 12`` (at least 1: MLflow takes
  an integer): sleeps of ``2f + 4f``, about ``timeout_s / 2``,
- ``MLFLOW_HTTP_REQUEST_TIMEOUT=timeout_s / 8`` rounded (at least 2 s): 4 attempts at most that
  long each, when the server accepts connections but never answers (a killed one refuses at
  once).

``None`` leaves MLflow's own values (or yours, set in the environment). urllib3's "Retrying"
warnings are silenced (the job prints one line when it gives up: :mod:`vpcframe.tracking.offline`).
"""

from __future__ import annotations

import logging
import os

from vpcframe.validation import check_real

_RETRIES = 3


def server_wait_env(timeout_s: float) -> dict[str, str]:
    """MLflow's HTTP variables bounding one request to about ``timeout_s`` seconds."""
    return {
        "MLFLOW_HTTP_REQUEST_MAX_RETRIES": str(_RETRIES),
        "MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR": str(max(1, int(timeout_s // 12))),
        "MLFLOW_HTTP_REQUEST_BACKOFF_JITTER": "0",
        "MLFLOW_HTTP_REQUEST_TIMEOUT": str(max(2, round(timeout_s / 8))),
    }


def apply_server_timeout(timeout_s: float | None) -> None:
    """Bound MLflow's waits on a tracking server to ``timeout_s`` (see the module docstring).

    Raises:
        ValueError: ``timeout_s`` is not a number >= 1 (the message names the key).
    """
    if timeout_s is None:
        return
    timeout_s = check_real("tracking.server_timeout_s", timeout_s, 1.0)
    os.environ.update(server_wait_env(timeout_s))
    logging.getLogger("urllib3.connectionpool").setLevel(logging.ERROR)


__all__ = ["apply_server_timeout", "server_wait_env"]
