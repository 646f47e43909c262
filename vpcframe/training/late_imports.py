"""Importing the training libraries once a job's sessions are loaded, not before its first stage.

torch, Lightning and what Lightning pulls in (torchmetrics, torchvision, ``torch._dynamo``) take
about 4.5 s to import on the 2-core machines (``bench/startup.md``), more than everything else a
job does before its first stage, and validating the run and loading the sessions need none of
them. :mod:`vpcframe.pipeline` imports them here, after ``load sessions``: the first stage starts
that much sooner, and a job whose data cannot be loaded fails before paying for them.

They are imported in the calling thread. Importing them in a background thread while the
sessions load was measured and dropped: the two threads contend for the interpreter lock and
the job reached its second stage 0.7-3 s *later* (``BENCHMARKS.md``, issue 25).

While they import the collector is paused, then the objects alive are frozen (:func:`gc.freeze`),
as the job's first imports are (``vpcframe/cli/interpreter.py``, whose safety argument applies
to these modules too): otherwise the ~500 000 objects they create trigger several full
collections (~0.7 s). Once they are imported (a later job of a one-process sweep) nothing is
paused or frozen again.
"""

from __future__ import annotations

import gc
import logging
import sys
import time
from collections.abc import Sequence

log = logging.getLogger(__name__)


def import_training_libraries(modules: Sequence[str]) -> float:
    """Import ``modules`` (dotted names, in order) with the collector paused, then freeze the
    objects alive; returns the seconds spent (0 when all were imported already). An import
    error propagates as the import statement's would."""
    missing = [name for name in modules if name not in sys.modules]
    if not missing:
        return 0.0
    t0 = time.perf_counter()
    enabled = gc.isenabled()
    gc.disable()
    try:
        for name in missing:
            __import__(name)
    finally:
        if enabled:
            gc.enable()
    gc.freeze()
    seconds = time.perf_counter() - t0
    log.debug("imported in %.1f s: %s", seconds, ", ".join(missing))
    return seconds


__all__ = ["import_training_libraries"]
