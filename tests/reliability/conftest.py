"""Fixtures of the reliability tests: real ``vpcframe`` processes on the tiny synthetic world."""

from __future__ import annotations

import sys
from pathlib import Path

# Make tests/reliability/reliability_helpers.py importable under --import-mode=importlib.
sys.path.insert(0, str(Path(__file__).parent))
