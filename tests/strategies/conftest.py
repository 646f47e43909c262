from __future__ import annotations

import sys
from pathlib import Path

# Make tests/strategies/strategy_helpers.py importable under --import-mode=importlib.
sys.path.insert(0, str(Path(__file__).parent))
