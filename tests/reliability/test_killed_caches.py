"""A job killed (SIGKILL: no handler runs) in the middle of writing each cache never leaves an
entry that a later run trusts: the synthetic world, the image cache, the feature cache."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from reliability_helpers import TINY, start
from vpcframe_synthetic.generate import COMPLETE_MARKER, is_complete

from vpcframe.data import image_cache
from vpcframe.data.image_io import ImageTransform

pytestmark = pytest.mark.slow


def _wait_for_file(folder: Path, pattern: str, proc: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if any(folder.rglob(pattern)):
            return
        assert proc.poll() is None, f"worker ended early: {proc.stderr.read() if proc.stderr else ''}"
        time.sleep(0.05)
    raise AssertionError(f"no {pattern} under {folder} within {timeout} s")


def _worker(code: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)], stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})


def test_world_generation_killed_leaves_nothing_trusted(tmp_path):
    from vpcframe_synthetic.plugin import SyntheticConfig, SyntheticDataset

    cache = tmp_path / "cache"
    job = start(TINY, tmp_path / "outputs", cache)
    job.wait_for(r"generating synthetic world")
    time.sleep(1.0)
    job.proc.kill()
    job.finish(60)
    worlds = cache / "synthetic"
    assert not [p for p in worlds.iterdir() if p.is_dir() and is_complete(p)]
    # The next run generates the world again, completely.
    pair = SyntheticDataset(SyntheticConfig(preset="tiny")).load(16, cache, progress=False)
    (final,) = [p for p in worlds.iterdir() if p.is_dir() and not p.name.startswith(".")]
    assert is_complete(final) and len(pair.train) > 0
    assert not [p for p in worlds.iterdir() if p.name.startswith(".")]  # no temporaries

    # A file of a complete world removed afterwards: the world is no longer trusted.
    victim = next(p for p in sorted(final.rglob("*.tiff")))
    victim.unlink()
    assert (final / COMPLETE_MARKER).exists() and not is_complete(final)
    pair = SyntheticDataset(SyntheticConfig(preset="tiny")).load(16, cache, progress=False)
    assert victim.exists() and is_complete(final)


def test_image_cache_build_killed_is_rebuilt(tmp_path):
    from PIL import Image

    src = tmp_path / "src"
    src.mkdir()
    paths = []
    for i in range(300):
        paths.append(src / f"{i:03d}.png")
        Image.fromarray(np.full((16, 16, 3), i % 256, np.uint8)).save(paths[-1])
    cache = tmp_path / "cache"
    proc = _worker(f"""
        import time
        from pathlib import Path
        from vpcframe.data import image_cache, image_io
        real = image_io.load_transformed
        def slow(path, transform):
            time.sleep(0.05)
            return real(path, transform)
        image_io.load_transformed = slow
        paths = sorted(Path({str(src)!r}).glob("*.png"))
        image_cache.load_or_build(paths, image_io.ImageTransform(8), Path({str(cache)!r}),
                                  label="k", num_workers=1, progress=False)
    """)
    _wait_for_file(cache, "*.tmp.npy", proc)
    time.sleep(1.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    assert not list((cache / "images").glob("k-*.json"))  # nothing committed
    built = image_cache.load_or_build(paths, ImageTransform(8), cache, label="k", progress=False)
    assert built.n_decoded == 300
    np.testing.assert_array_equal(np.asarray(built.images)[:, 0, 0, 0], np.arange(300) % 256)


def test_feature_cache_write_killed_is_recomputed(tmp_path):
    from vpcframe.extractors.colorhist import ColorHistConfig, ColorHistExtractor
    from vpcframe.features.cache import compute_descriptors
    from vpcframe.features.extract import extract_descriptors
    from vpcframe.types import Poses, Session

    cache = tmp_path / "cache"
    proc = _worker(f"""
        import time
        import numpy as np
        from pathlib import Path
        from vpcframe.extractors.colorhist import ColorHistConfig, ColorHistExtractor
        from vpcframe import storage
        from vpcframe.features import cache as fc
        from vpcframe.types import Poses, Session

        real, calls = storage.atomic_write, []
        def dying(path, write):
            calls.append(path)
            if len(calls) == 1:  # the data file lands; the manifest is cut half-way
                return real(path, write)
            with open(path.with_name("." + path.name + ".partial.tmp"), "wb") as f:
                f.write(b'{{"key": "half')
                f.flush()
                time.sleep(600)
        storage.atomic_write = dying
        rng = np.random.default_rng(0)
        n = 400
        images = rng.integers(0, 256, size=(n, 16, 16, 3), dtype=np.uint8)
        poses = Poses(np.arange(n, dtype=np.int64), np.zeros((n, 2)), np.zeros(n))
        fc.compute_descriptors(ColorHistExtractor(ColorHistConfig(image_size=16)),
                               Session("s", poses, images, "k1"), Path({str(cache)!r}),
                               batch_size=8, progress=False)
    """)
    _wait_for_file(cache, "*.partial.tmp", proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    assert not list((cache / "features").glob("*.json"))  # nothing committed
    rng = np.random.default_rng(0)
    images = rng.integers(0, 256, size=(400, 16, 16, 3), dtype=np.uint8)
    session = Session("s", Poses(np.arange(400, dtype=np.int64), np.zeros((400, 2)), np.zeros(400)),
                      images, "k1")
    extractor = ColorHistExtractor(ColorHistConfig(image_size=16))
    assert list((cache / "features").glob("*.npy"))  # the data file without its manifest
    with pytest.warns(UserWarning, match="has no manifest"):
        got = compute_descriptors(extractor, session, cache, batch_size=8, progress=False)
    np.testing.assert_allclose(got, extract_descriptors(extractor, images, batch_size=8, progress=False))
