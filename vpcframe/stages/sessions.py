"""Stage 1: load the training and test sessions."""

from __future__ import annotations

import logging
from pathlib import Path

from vpcframe.plugins.calls import plugin_call
from vpcframe.plugins.contracts import Dataset
from vpcframe.types import SessionPair

log = logging.getLogger(__name__)


def load_sessions(dataset: Dataset, image_size: int, cache_dir: Path) -> SessionPair:
    """Load both sessions at ``image_size`` pixels; fail clearly if either is empty.

    An exception inside the plugin's ``load`` is a :class:`~vpcframe.plugins.calls.PluginCallError`
    naming the dataset plugin and its distribution; a ``ValueError`` naming a ``dataset.<key>``
    (bad user input, e.g. a missing folder) is wrapped too, its message kept whole.
    """
    with plugin_call(dataset, "load(image_size, cache_dir)"):
        pair = dataset.load(image_size=image_size, cache_dir=Path(cache_dir))
    for role, session in (("train", pair.train), ("test", pair.test)):
        if len(session) == 0:
            raise ValueError(f"dataset {dataset.config.name!r}: the {role} session "
                             f"{session.name!r} has no images")
        log.info("%s session %s: %d images %s", role, session.name, len(session),
                 tuple(session.images.shape[1:]))
    return pair
