"""Stage 2: appearance features of the training session, only for strategies that need them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vpcframe.plugins.contracts import Extractor, Strategy
from vpcframe.types import Session


def appearance_features(
    strategy: Strategy,
    extractor: Extractor,
    session: Session,
    cache_dir: Path,
    batch_size: int = 64,
    num_workers: int = 0,
) -> np.ndarray | None:
    """``(N, D)`` float32 descriptors of ``session`` (from the feature cache) if ``strategy``
    needs them, else ``None`` (and no network is run)."""
    if not strategy.needs_features:
        return None
    from vpcframe.features.cache import compute_descriptors

    return compute_descriptors(
        extractor, session, Path(cache_dir), batch_size=batch_size, num_workers=num_workers
    )
