from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

# Make tests/evaluation/evaluation_helpers.py importable as ``evaluation_helpers`` under --import-mode=importlib.
sys.path.insert(0, str(Path(__file__).parent))
