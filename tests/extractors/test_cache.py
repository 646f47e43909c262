"""The content-addressed feature cache."""

from __future__ import annotations

import json
import multiprocessing
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from vpcframe.extractors.colorhist import ColorHistConfig
from vpcframe.features.cache import FeatureCacheWarning, cache_key, compute_descriptors, entry_paths
from vpcframe.features.extract import extract_descriptors

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from _vpc_cache_worker import CountingColorHist, worker  # noqa: E402

sys.path.remove(str(HERE))


@pytest.fixture
def counter(tmp_path):
    path = tmp_path / "computations.txt"
    path.touch()
    return path


def _count(path: Path) -> int:
    return len(path.read_text().splitlines())


def _extractor(counter: Path, **cfg) -> CountingColorHist:
    return CountingColorHist(ColorHistConfig(image_size=16, **cfg), str(counter))


def test_second_call_reads_the_cache_without_a_forward_pass(tmp_path, counter, session_factory):
    session = session_factory(n=10, size=16)
    extractor = _extractor(counter)
    first = compute_descriptors(extractor, session, tmp_path, batch_size=4, progress=False)
    assert first.shape == (10, 128) and first.dtype == np.float32
    assert _count(counter) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a valid entry gives no warning
        second = compute_descriptors(_extractor(counter), session, tmp_path, batch_size=7, progress=False)
    assert _count(counter) == 1
    assert np.array_equal(first, second)
    # Batch size does not change values: the cache equals a direct extraction.
    assert np.allclose(first, extract_descriptors(extractor, session.images, batch_size=3, progress=False))


def test_manifest_describes_the_entry(tmp_path, counter, session_factory):
    session = session_factory(n=6, size=16, name="day1")
    extractor = _extractor(counter)
    features = compute_descriptors(extractor, session, tmp_path, progress=False)
    key, inputs = cache_key(extractor, session)
    npy, manifest, _ = entry_paths(tmp_path, key)
    assert npy.parent == tmp_path / "features" and npy.is_file()
    meta = json.loads(manifest.read_text())
    assert meta["key"] == key and meta["inputs"] == json.loads(json.dumps(inputs))
    assert meta["kind"] == "features" and meta["version"] == 2
    assert meta["shape"] == [6, 128] and meta["dtype"] == "float32" and meta["nbytes"] == features.nbytes
    assert meta["files"][npy.name]["size"] == npy.stat().st_size
    assert len(meta["files"][npy.name]["sha256"]) == 64 and meta["session_name"] == "day1"
    assert meta["vpcframe_version"] and meta["created"]
    assert inputs["session"]["fingerprint"] == session.fingerprint


def test_key_follows_session_content_and_extractor(tmp_path, counter, session_factory):
    a = session_factory(n=6, size=16, seed=0, fingerprint="A")
    b = session_factory(n=6, size=16, seed=1, fingerprint="B")
    key_a = cache_key(_extractor(counter), a)[0]
    assert cache_key(_extractor(counter), b)[0] != key_a
    assert cache_key(_extractor(counter, grid=2), a)[0] != key_a
    assert cache_key(_extractor(counter), session_factory(n=6, size=16, seed=0, fingerprint="A"))[0] == key_a
    fa = compute_descriptors(_extractor(counter), a, tmp_path, progress=False)
    fb = compute_descriptors(_extractor(counter), b, tmp_path, progress=False)
    assert _count(counter) == 2 and not np.array_equal(fa, fb)


def _corrupt_truncate(npy: Path) -> None:
    data = npy.read_bytes()
    npy.write_bytes(data[: len(data) // 2])


def _corrupt_flip(npy: Path) -> None:
    data = bytearray(npy.read_bytes())
    data[-5] ^= 0xFF  # same size, other content
    npy.write_bytes(bytes(data))


def _corrupt_manifest(npy: Path) -> None:
    npy.with_suffix(".json").unlink()


@pytest.mark.parametrize("corrupt", [_corrupt_truncate, _corrupt_flip, _corrupt_manifest])
def test_broken_entry_is_recomputed_with_a_warning(tmp_path, counter, session_factory, corrupt):
    session = session_factory(n=8, size=16)
    original = compute_descriptors(_extractor(counter), session, tmp_path, progress=False)
    npy, _, _ = entry_paths(tmp_path, cache_key(_extractor(counter), session)[0])
    corrupt(npy)
    with pytest.warns(FeatureCacheWarning, match="recomputing"):
        again = compute_descriptors(_extractor(counter), session, tmp_path, progress=False)
    assert _count(counter) == 2
    assert np.array_equal(again, original)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        compute_descriptors(_extractor(counter), session, tmp_path, progress=False)
    assert _count(counter) == 2  # repaired


def test_two_processes_compute_once(tmp_path, counter, monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))  # spawned children import the worker module by name
    ctx = multiprocessing.get_context("spawn")
    barrier = ctx.Barrier(2)
    outs = [tmp_path / f"out{i}.npy" for i in range(2)]
    procs = [ctx.Process(target=worker, args=(str(tmp_path / "cache"), str(counter), str(o), barrier))
             for o in outs]
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=180)
    assert [p.exitcode for p in procs] == [0, 0]
    assert _count(counter) == 1
    a, b = (np.load(o) for o in outs)
    assert a.shape == (8, 128) and np.array_equal(a, b)


def test_progress_bar_and_empty_session(tmp_path, counter, session_factory, capsys):
    compute_descriptors(_extractor(counter), session_factory(n=5, size=16), tmp_path, progress=True)
    assert "img" in capsys.readouterr().err
    empty = session_factory(n=0, size=16)
    assert compute_descriptors(_extractor(counter), empty, tmp_path, progress=False).shape == (0, 128)


def test_bad_batch_size_fails_before_any_work(tmp_path, counter, session_factory):
    with pytest.raises(ValueError, match="batch_size"):
        compute_descriptors(_extractor(counter), session_factory(n=4, size=16), tmp_path, batch_size=0)
    assert _count(counter) == 0 and not (tmp_path / "features").exists()
