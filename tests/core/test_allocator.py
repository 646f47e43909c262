"""``trainer.allocator``: glibc keeps freed buffers mapped, so re-allocating a big buffer does
not fault its pages in again (vpcframe/training/allocator.py). Each case runs in a fresh
process: the policy is a property of the process."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys

import pytest

from vpcframe.training.allocator import apply_allocator_policy

PROBE = r"""
import ctypes, json, resource, sys
from vpcframe.training.allocator import apply_allocator_policy
policy = apply_allocator_policy(sys.argv[1]) if sys.argv[1] != "-" else "untouched"
libc = ctypes.CDLL(None)
libc.malloc.restype, libc.malloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t]
libc.free.argtypes = [ctypes.c_void_p]
SIZE = 64 << 20
def round_trip():  # a buffer written, freed, allocated again: a training step's pattern
    block = libc.malloc(SIZE)
    ctypes.memset(block, 1, SIZE)
    libc.free(block)
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
round_trip()  # warm-up
before = faults()
for _ in range(10):
    round_trip()
print(json.dumps({"policy": policy, "faults": faults() - before}))
"""

glibc_only = pytest.mark.skipif(platform.system() != "Linux" or platform.libc_ver()[0] != "glibc",
                                reason="the policy acts on glibc's malloc only")


def probe(policy: str, **env: str) -> dict:
    clean = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_")}
    done = subprocess.run([sys.executable, "-c", PROBE, policy], capture_output=True, text=True,
                          env={**clean, **env}, timeout=120, check=True)
    return json.loads(done.stdout)


@glibc_only
def test_auto_keeps_freed_buffers_mapped():
    untouched, kept = probe("-"), probe("auto")
    assert kept["policy"] == "keep-mapped"
    # 10 x 64 MiB = 163 840 pages faulted in again by default; a few with the policy
    assert untouched["faults"] > 100_000, untouched
    assert kept["faults"] < untouched["faults"] / 20, (kept, untouched)


@glibc_only
def test_system_and_a_users_own_malloc_settings_leave_malloc_alone():
    assert probe("system")["policy"] == "system"
    assert probe("system")["faults"] > 100_000
    users = probe("auto", MALLOC_ARENA_MAX="2", MALLOC_TOP_PAD_="0")
    assert users["policy"] == "system" and users["faults"] > 100_000


def test_an_unknown_policy_is_named():
    with pytest.raises(ValueError, match=r"trainer.allocator must be one of auto, system, got 'fast'"):
        apply_allocator_policy("fast")


def test_the_config_key_is_checked_before_any_work():
    from vpcframe.config.schema import TrainerConfig

    with pytest.raises(ValueError, match=r"trainer\.allocator"):
        TrainerConfig(allocator="fast")
    assert TrainerConfig().allocator == "auto"
