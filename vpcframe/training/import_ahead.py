"""Importing the training libraries in a background thread while a job's first stage runs.

torch, Lightning and what Lightning pulls in (torchmetrics, torchvision, ``torch._dynamo``) take
about 4.8 s to import on the 2-core machines (``bench/startup.md``), more than everything else a
job does before its first stage, and loading the sessions needs none of them (it reads and
decodes images, mostly outside the interpreter lock). :func:`start` imports the modules it is
given in a background thread (:mod:`vpcframe.pipeline` names them as its run starts);
:func:`wait` comes before the first use of torch (after ``load sessions``), so that the main
thread never imports any of them while the thread does: two threads importing modules of one
package at once can deadlock on their module locks, which Python breaks by handing one of them
a partially initialised module.

While the thread imports, the collector is paused, then the objects alive are frozen, as the
job's first imports are (``vpcframe/cli/interpreter.py``). A failed import in the thread is not
an error here: the main thread imports the module again and gets the real exception, with its
traceback, where the module is used.
"""

from __future__ import annotations

import gc
import logging
import sys
import threading
import time
from collections.abc import Sequence

log = logging.getLogger(__name__)

_thread: threading.Thread | None = None


def start(modules: Sequence[str]) -> bool:
    """Start importing ``modules`` (dotted names, in order) in a background thread; returns
    whether a thread was started (``False``: all are imported already, or one is under way).
    The thread is not a daemon: a process that exits waits for it (a few seconds at most)
    rather than ending inside an import."""
    global _thread
    missing = [name for name in modules if name not in sys.modules]
    if not missing or (_thread is not None and _thread.is_alive()):
        return False
    _thread = threading.Thread(target=_import_all, args=(missing,), name="vpcframe-import-ahead")
    _thread.start()
    return True


def wait() -> float:
    """Block until the thread of :func:`start` is done (at once if none runs); returns the
    seconds waited."""
    t0 = time.perf_counter()
    if _thread is not None:
        _thread.join()
    return time.perf_counter() - t0


def _import_all(names: Sequence[str]) -> None:
    enabled = gc.isenabled()
    gc.disable()
    t0 = time.perf_counter()
    try:
        for name in names:
            try:
                # __import__, not importlib.import_module: the same import, through the
                # builtin that raises the ``import`` audit event (tests/core/test_import_ahead.py).
                __import__(name)
            except Exception as exc:  # the main thread's own import reports it
                log.debug("import ahead of %s failed: %s", name, exc)
                return
    finally:
        if enabled:
            gc.enable()
        gc.freeze()
    log.debug("imported ahead in %.1f s: %s", time.perf_counter() - t0, ", ".join(names))


__all__ = ["start", "wait"]
