"""``dataset=synthetic`` end to end through the NCLT loader, its cache, and its config."""

from __future__ import annotations

from importlib import metadata

import numpy as np
import pytest
from vpcframe_synthetic import generate as G
from vpcframe_synthetic.config import SyntheticConfig
from vpcframe_synthetic.plugin import SyntheticDataset

from vpcframe.api import SessionPair, heading_difference_deg
from vpcframe.testing import check_dataset


@pytest.fixture(scope="module")
def tiny_pair(shared_cache) -> SessionPair:
    return SyntheticDataset(SyntheticConfig(name="synthetic", preset="tiny")).load(64, shared_cache)


def test_registered_by_its_own_distribution_under_its_entry_point():
    (entry,) = [ep for ep in metadata.entry_points(group="vpcframe.datasets") if ep.name == "synthetic"]
    assert entry.dist.name == "vpcframe-synthetic"
    assert entry.load() is SyntheticDataset


def test_keeps_the_dataset_contract(shared_cache):
    check_dataset(SyntheticDataset, shared_cache, name="synthetic", image_size=32, preset="tiny",
                  train_images=40, test_images=30)


def test_tiny_loads_two_sessions_of_the_requested_size(tiny_pair):
    train, test = tiny_pair.train, tiny_pair.test
    assert (train.name, test.name) == ("2012-03-31", "2012-08-04")
    assert train.images.shape == (300, 64, 64, 3) and test.images.shape == (250, 64, 64, 3)
    assert train.images.dtype == np.uint8
    for s in (train, test):
        assert np.all(np.diff(s.poses.utime) > 0)
        assert s.info["dataset"] == "synthetic" and s.info["preset"] == "tiny"
        assert s.info["n_outside_gt"] == 0 and s.info["n_bad_images"] == 0
    assert train.fingerprint != test.fingerprint
    # Upright images: sky (bright) at the top, ground (darker) at the bottom.
    img = train.images[:50].astype(float).mean(axis=(0, 3))
    assert img[:8].mean() > img[-8:].mean() + 20


def test_second_load_reuses_the_generated_world(tiny_pair, shared_cache, monkeypatch):
    def must_not_run(*args, **kwargs):
        raise AssertionError("the world was generated again")

    monkeypatch.setattr(G, "write_world", must_not_run)
    ds = SyntheticDataset(SyntheticConfig(name="synthetic", preset="tiny"))
    again = ds.load(64, shared_cache)
    assert again.train.fingerprint == tiny_pair.train.fingerprint
    np.testing.assert_array_equal(again.test.images[:5], tiny_pair.test.images[:5])
    assert ds.world_folder(shared_cache).is_dir()
    # Another size re-reads the stored images, still without generating.
    bigger = ds.load(96, shared_cache)
    assert bigger.train.images.shape[1:] == (96, 96, 3)


#: Builds the tiny dataset and loads it from the cache of argv[1] in a fresh interpreter, then
#: prints which of the generator's modules that imported.
CACHED_LOAD = """
import sys
from vpcframe_synthetic.config import SyntheticConfig
from vpcframe_synthetic.plugin import SyntheticDataset
pair = SyntheticDataset(SyntheticConfig(name="synthetic", preset="tiny")).load(64, sys.argv[1])
assert len(pair.train.images) == 300
generator = ("world", "render", "sessions", "preview", "coverage", "routes", "buildings")
print(sorted(m for m in generator if "vpcframe_synthetic." + m in sys.modules))
"""


def test_a_cached_world_loads_without_importing_the_generator(tiny_pair, shared_cache):
    """Every job after the first finds its world by its parameters: the renderer and the world
    builder (scipy, matplotlib; 0.15-0.5 s to import) stay out of its start-up."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", CACHED_LOAD, str(shared_cache)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[]", proc.stdout


def test_poses_match_what_was_rendered(tiny_pair):
    """The loader's interpolated poses agree with the generator's exact ones."""
    from synthetic_helpers import plans

    train, test = plans("tiny", 0)
    for plan, session in ((train, tiny_pair.train), (test, tiny_pair.test)):
        np.testing.assert_array_equal(session.poses.utime, plan.image_utime)
        assert np.abs(session.poses.xy - plan.image_xy).max() < 0.02
        assert heading_difference_deg(session.poses.yaw, plan.image_yaw).max() < 0.5
