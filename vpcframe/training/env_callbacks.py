"""Lightning callbacks a sweeper asks one job for through its environment.

``VPCFRAME_TRAINER_CALLBACKS=module:Class[,module:Class...]``: each class is imported and built
without arguments and added to the job's trainer. A sweeper sets it for one job only
(``hydra.job.env_set``); hydra/sweeper=vpc_optuna uses it for its pruning reporter
(plugins/vpcframe-optuna-sweeper). Unset (the usual case): no callback.
"""

from __future__ import annotations

import importlib
import os

TRAINER_CALLBACKS_ENV = "VPCFRAME_TRAINER_CALLBACKS"


def callbacks_from_env() -> list:
    """The callbacks named by :data:`TRAINER_CALLBACKS_ENV`.

    Raises:
        ValueError: an entry is not ``module:Class`` or cannot be imported.
    """
    spec = os.environ.get(TRAINER_CALLBACKS_ENV, "")
    callbacks = []
    for entry in filter(None, (part.strip() for part in spec.split(","))):
        module, sep, name = entry.partition(":")
        try:
            if not sep:
                raise ImportError("not module:Class")
            callbacks.append(getattr(importlib.import_module(module), name)())
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"{TRAINER_CALLBACKS_ENV}={spec}: cannot load {entry!r} ({exc})") from exc
    return callbacks
