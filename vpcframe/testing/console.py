"""Finding an installed console script (``vpcframe``, ``vpcframe-report``, ...) for an end-to-end
test that runs it in a subprocess, the way a user would."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path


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
