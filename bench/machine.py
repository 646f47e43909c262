"""What machine a benchmark ran on (recorded with every result: these VMs differ)."""

from __future__ import annotations

import os
import platform
import subprocess


def cpu_model() -> str:
    """``lscpu``'s model name (``platform.processor()`` when lscpu is missing)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return platform.processor() or "unknown"
    for line in out.splitlines():
        if line.startswith("Model name:"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def machine_line() -> str:
    """``CPU `<model>` (N cores)``: the phrase every report starts its setup line with."""
    return f"CPU `{cpu_model()}` ({os.cpu_count()} cores)"
