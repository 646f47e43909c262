"""The C allocator policy of a job process (``trainer.allocator``).

A training step of a CNN frees and re-allocates activation and gradient buffers of several MiB
each. glibc's malloc serves every block above its mmap threshold with a fresh ``mmap`` and
unmaps it on ``free``, so each step maps, faults in (the kernel zeroes every 4 KiB page) and
unmaps the same memory again: about 150 000 minor page faults a step for EfficientNet-Lite0 at
128², batch 32. ``auto`` tells glibc to serve such blocks from its heap and never to trim it
(``mallopt(M_MMAP_MAX, 0)``, ``mallopt(M_TRIM_THRESHOLD, 2 GiB)``): freed buffers stay mapped
and the next step reuses them. Measured with ``bench/bench_allocator.py`` (bench/allocator.md):
a training step 0.83× the time with 2 torch threads, 0.80× with one, ~1 000 faults a step,
peak RSS +4 %. The cost is that memory freed inside a process is kept by it until it exits
(the peak of a job, not its current use, is what the process holds).

``system`` leaves malloc as it is, and so does ``auto`` when the environment already sets one
of glibc's ``MALLOC_*`` tunables (the user's choice wins) or the C library is not glibc.
"""

from __future__ import annotations

import ctypes
import logging
import os
import platform

from vpcframe.config.schema import ALLOCATOR_POLICIES as POLICIES

log = logging.getLogger(__name__)

#: glibc's ``mallopt`` parameter numbers (malloc.h).
M_TRIM_THRESHOLD, M_MMAP_MAX = -1, -4
#: Free memory at the top of the heap beyond this is given back to the system (the largest
#: value ``mallopt``'s ``int`` takes; more than a job frees at once).
TRIM_THRESHOLD = 2**31 - 1
#: Environment variables through which a user tunes glibc's malloc themselves.
USER_TUNABLES = ("MALLOC_MMAP_MAX_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_",
                 "MALLOC_TOP_PAD_", "GLIBC_TUNABLES")

_applied: str | None = None


def apply_allocator_policy(policy: str) -> str:
    """Apply ``policy`` (one of :data:`POLICIES`) to this process, once; return what is in
    force: ``"keep-mapped"`` (the ``auto`` settings were applied, now or before) or
    ``"system"`` (with the reason in a debug log line)."""
    global _applied
    if policy not in POLICIES:
        raise ValueError(f"trainer.allocator must be one of {', '.join(POLICIES)}, got {policy!r}")
    if _applied is not None:
        return _applied
    if policy == "system":
        return "system"
    user = [name for name in USER_TUNABLES if name in os.environ]
    if user:
        log.debug("trainer.allocator=auto: %s set in the environment; malloc left as it is",
                  ", ".join(user))
        return "system"
    mallopt = _glibc_mallopt()
    if mallopt is None:
        log.debug("trainer.allocator=auto: not glibc; malloc left as it is")
        return "system"
    if not (mallopt(M_MMAP_MAX, 0) and mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD)):
        log.debug("trainer.allocator=auto: mallopt refused; malloc left as it is")
        return "system"
    _applied = "keep-mapped"
    log.info("trainer.allocator=auto: glibc keeps freed buffers mapped (M_MMAP_MAX=0, "
             "M_TRIM_THRESHOLD=2 GiB)")
    return _applied


def _glibc_mallopt():
    """glibc's ``int mallopt(int, int)``, or ``None`` elsewhere (musl, macOS, Windows)."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return None
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return None
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return mallopt


__all__ = ["POLICIES", "apply_allocator_policy"]
