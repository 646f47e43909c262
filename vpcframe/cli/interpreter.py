"""The garbage-collector policy of a job process.

A job's imports create about 700 000 objects the collector tracks (torch, ``torch._dynamo``
through Lightning, torchmetrics, MLflow, SQLAlchemy, Hydra). CPython's full collections traverse
every one of them: about ten full collections while importing (1.3-1.5 s), and those of
interpreter shutdown, which took 1.7 s after the last statement of a job on the 2-core machine
(``bench/startup.md``). A plain script that imports torch only pays ~0.4 s for the same exit.

:func:`freeze_long_lived_objects` moves the objects alive once the job's modules are imported
into the collector's permanent generation (:func:`gc.freeze`), so later collections skip them,
and freezes again at exit, so shutdown does not traverse the run's objects either. What it
changes, and why that is safe here:

* Objects frozen at start-up are modules, classes and functions, which live until exit anyway;
  an object among them that later becomes part of a reference cycle is not collected before
  exit (memory only; nothing is written by a finaliser of such an object).
* At exit, cyclic garbage left over is not collected before the process ends: its memory goes
  back to the operating system with the process. ``atexit`` handlers and module teardown still
  run as usual (log handlers flush, files held by the job are closed explicitly before, the
  MLflow run is ended by :class:`~vpcframe.tracking.mlflow_run.JobRun`).

It acts once per process; a sweep run by the basic launcher in one process freezes before its
first job only, so later jobs' garbage is collected normally.
"""

from __future__ import annotations

import atexit
import contextlib
import gc
from collections.abc import Iterator

_frozen = False


@contextlib.contextmanager
def long_lived_imports() -> Iterator[None]:
    """Run the body (the job's heavy imports) with the collector paused, then
    :func:`freeze_long_lived_objects`. Importing creates almost no garbage, but enough
    allocations to trigger several full collections over the growing heap (~0.7 s); after the
    first time in a process the body runs as is."""
    if _frozen:
        yield
        return
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
    freeze_long_lived_objects()


def freeze_long_lived_objects() -> bool:
    """Freeze the objects alive now, and freeze again at exit (see the module docstring).

    Returns ``True`` the first time in a process, ``False`` (and does nothing) afterwards.
    """
    global _frozen
    if _frozen:
        return False
    _frozen = True
    gc.freeze()
    atexit.register(gc.freeze)
    return True
