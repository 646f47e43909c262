"""The tests of vpcframe-synthetic. ``synthetic_helpers`` (the worlds and plans the tests share)
sits next to this file; it is put on ``sys.path`` here so that the tests import it under
pytest's ``importlib`` mode too (the mode of the repository's root config)."""

from __future__ import annotations

import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def shared_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache folder (worlds, decoded images) shared by the tests of one session, so the tiny
    world is generated once."""
    return tmp_path_factory.mktemp("synthetic-cache")
