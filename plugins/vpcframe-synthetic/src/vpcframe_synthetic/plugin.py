"""The ``dataset=synthetic`` plugin: a procedural campus, generated once into the cache in the
NCLT layout and read back through the real NCLT loader."""

from __future__ import annotations

import json
from pathlib import Path

from vpcframe.api import PLUGIN_API_VERSION, Dataset, SessionPair, check_int, load_nclt_session
from vpcframe_synthetic.config import SyntheticConfig

#: Sub-folder of the pipeline's cache directory that holds the generated worlds.
CACHE_SUBDIR = "synthetic"


class SyntheticDataset(Dataset):
    """``dataset=synthetic``: train and test sessions of a generated campus.

    :meth:`load` generates the world of the config (cached under
    ``<cache_dir>/synthetic/<preset>-<key>/``; a second call, or a parallel job, reuses it),
    then loads both sessions with :func:`vpcframe.api.load_nclt_session` (camera 5),
    which resizes the images to ``image_size`` and caches them too.
    """

    config_class = SyntheticConfig
    plugin_api_version = PLUGIN_API_VERSION

    def __init__(self, config: SyntheticConfig) -> None:
        super().__init__(config)
        # The generator (scipy, matplotlib) is imported when a dataset is built, not when the
        # plugin is listed or its config composed.
        from vpcframe_synthetic.generate import GenerationParams

        self.params = GenerationParams.from_config(config)

    def world_folder(self, cache_dir: Path) -> Path:
        """Where this config's world is (or will be) generated."""
        return Path(cache_dir) / CACHE_SUBDIR / self.params.folder_name()

    def load(self, image_size: int, cache_dir: Path, progress: bool = True) -> SessionPair:
        """Both sessions at ``image_size²`` (generating the world first if needed)."""
        check_int("image_size", image_size, 1)
        cache_dir = Path(cache_dir)
        from vpcframe_synthetic.generate import CAMERA, ensure_world

        root = ensure_world(self.params, cache_dir / CACHE_SUBDIR, progress=progress)
        c = self.config
        train, test = (load_nclt_session(root, date, CAMERA, image_size, cache_dir)
                       for date in (c.train_date, c.test_date))
        summary = json.loads((root / "world.json").read_text())
        for session in (train, test):
            session.info.update(dataset="synthetic", preset=c.preset, world_seed=c.world_seed,
                                world=str(root), world_key=summary["key"])
        return SessionPair(train=train, test=test)
