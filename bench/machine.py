"""What machine a benchmark ran on (recorded with every result: these VMs differ)."""

from __future__ import annotations

import functools
import os
import platform
import subprocess
import time


@functools.cache
def _lscpu() -> dict[str, str]:
    """lscpu's ``Field: value`` lines as a dict (empty when lscpu is missing or fails)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return {}
    return dict(line.split(":", 1) for line in out.splitlines() if ":" in line)


def vector_isa() -> str:
    """The widest x86 vector extension lscpu lists (``AVX-512``, ``AVX2``, else ``-``): machines
    lscpu names alike ("AMD EPYC") come with and without AVX-512, which changes both the speed
    and torch's kernels (hence the last digits of a result)."""
    flags = _lscpu().get("Flags", "").split()
    return "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "-"


def cpu_model() -> str:
    """``lscpu``'s model name (``platform.processor()`` when lscpu is missing)."""
    return _lscpu().get("Model name", "").strip() or platform.processor() or "unknown"


def speed_probe() -> float:
    """Seconds of a fixed compute load (40 float32 1024² matmuls on all cores). Two VMs that
    lscpu names alike can differ ~2× in speed, and one VM drifts over minutes: the probe tells
    them apart (logged beside each run by ``bench_end_to_end.py``, and in :func:`machine_line`)."""
    import torch

    a = torch.randn(1024, 1024, generator=torch.Generator().manual_seed(0))
    a @ a  # warm
    t0 = time.perf_counter()
    for _ in range(40):
        a @ a
    return time.perf_counter() - t0


@functools.cache
def _probe_best_of_3() -> float:
    return min(speed_probe() for _ in range(3))


def machine_line() -> str:
    """``CPU `<model>` (N cores, ISA; speed probe S s)``: the phrase every report starts its setup
    line with; the probe (best of 3, measured once per process, when the report is written)
    compares machines that share a model name."""
    return (f"CPU `{cpu_model()}` ({os.cpu_count()} cores, {vector_isa()}; speed probe "
            f"{_probe_best_of_3():.2f} s, lower is faster: `bench/machine.py`)")
