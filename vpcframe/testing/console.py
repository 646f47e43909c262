"""Finding an installed console script (``vpcframe``, ``vpcframe-report``, ...) for an end-to-end
test that runs it in a subprocess, the way a user would, and waiting on such a process."""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable


def console_script(name: str) -> str:
    """The path of the console script ``name``: the one installed next to this interpreter (the
    environment the test runs in) first, else the one on ``PATH``.

    Raises:
        FileNotFoundError: if neither exists (the distribution that declares it is not installed).
    """
    script = Path(sys.executable).parent / name
    found = str(script) if script.exists() else shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"console script {name!r} is not installed (not next to "
                                f"{sys.executable}, not on PATH)")
    return found


def wait_until(predicate: Callable[[], bool], timeout: float, what: str,
               proc: subprocess.Popen | None = None, interval: float = 0.2,
               details: Callable[[], str] = lambda: "") -> None:
    """Poll ``predicate`` every ``interval`` seconds until it is true (the one wait loop of the
    end-to-end tests). Raises ``AssertionError`` naming ``what`` (and ``details()``, e.g. the
    tail of a log) when ``proc`` ended first or ``timeout`` seconds passed; ``proc`` is killed
    on a timeout."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"ended (rc={proc.returncode}) before {what}:\n{details()}")
        if time.monotonic() > deadline:
            if proc is not None:
                proc.kill()
            raise AssertionError(f"{what}: not within {timeout:.0f} s:\n{details()}")
        time.sleep(interval)
