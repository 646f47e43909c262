"""The generated tree: NCLT layout, stored rotation, byte-identical regeneration, the cache's
atomicity and locking."""

from __future__ import annotations

import dataclasses
import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import tifffile
from vpcframe_synthetic import generate as G
from vpcframe_synthetic.config import SyntheticConfig
from vpcframe_synthetic.render import Renderer
from vpcframe_synthetic.sessions import plan_sessions
from vpcframe_synthetic.weather import WEATHERS
from vpcframe_synthetic.world import generate_world


def _camera_dir(root: Path, date: str) -> Path:
    """Where NCLT keeps a session's images of the camera the world writes."""
    return root / "images" / date / "lb3" / f"Cam{G.CAMERA}"


def _blocky_error(a: np.ndarray, b: np.ndarray) -> float:
    """Mean absolute difference of the 4×4-block means (insensitive to pixel noise)."""
    h, w = (a.shape[0] // 4) * 4, (a.shape[1] // 4) * 4

    def blocks(x: np.ndarray) -> np.ndarray:
        return x[:h, :w].astype(float).reshape(h // 4, 4, w // 4, 4, 3).mean(axis=(1, 3))

    return float(np.abs(blocks(a) - blocks(b)).mean())


def _small(**kw) -> G.GenerationParams:
    """A tiny world with few images and non-square frames (fast; exposes rotations)."""
    cfg = dict(name="synthetic", preset="tiny", train_images=40, test_images=30,
               render_width=48, render_height=40)
    cfg.update(kw)
    return G.GenerationParams.from_config(SyntheticConfig(**cfg))


@pytest.fixture(scope="module")
def small_world(tmp_path_factory) -> tuple[G.GenerationParams, Path]:
    params = _small()
    root = G.ensure_world(params, tmp_path_factory.mktemp("worlds"), progress=False)
    return params, root


def test_tree_is_in_the_nclt_layout(small_world):
    params, root = small_world
    assert root.name == f"tiny-{params.key()}" and G.is_complete(root)
    assert (root / G.MAP_PICTURE).stat().st_size > 10_000
    summary = json.loads((root / "world.json").read_text())
    assert summary["key"] == params.key()
    for spec in params.sessions:
        gt_file = root / "ground_truth" / f"groundtruth_{spec.date}.csv"
        rows = np.genfromtxt(gt_file, delimiter=",")
        assert rows.ndim == 2 and rows.shape[1] == 7
        assert np.isnan(rows[:3, 1:]).all() and np.isfinite(rows[-10:]).all()
        assert not gt_file.read_text().startswith(("utime", "#"))  # no header
        files = sorted(_camera_dir(root, spec.date).iterdir())
        assert len(files) == spec.n_images
        utime = np.array([int(f.stem) for f in files])
        assert all(f.suffix == ".tiff" for f in files)
        valid = np.isfinite(rows[:, 1])
        assert rows[valid, 0].min() <= utime.min() and utime.max() <= rows[valid, 0].max()
        gt_rate = 1e6 / np.median(np.diff(rows[:, 0]))
        img_rate = 1e6 / np.median(np.diff(np.sort(utime)))
        assert gt_rate > 10 * img_rate
        with tifffile.TiffFile(files[0]) as tf:
            page = tf.pages[0]
            assert page.compression == tifffile.COMPRESSION.JPEG
            assert page.shape == (48, 40, 3)  # stored rotated: 40×48 upright → 48 rows


def test_stored_images_rotate_back_to_the_renderers_output(small_world):
    params, root = small_world
    world = generate_world(params.preset, params.world_seed)
    plans = plan_sessions(world, list(params.sessions), params.preset.camera_hz, params.gt_hz,
                          params.world_seed)
    for index, plan in enumerate(plans):
        r = Renderer(world, WEATHERS[plan.spec.weather], params.camera)
        for k in (0, len(plan.image_utime) // 2):
            x, y = plan.image_xy[k]
            want = r.render(x, y, plan.image_yaw[k], seed=[params.world_seed, index, k])
            path = _camera_dir(root, plan.spec.date) / \
                f"{plan.image_utime[k]}.tiff"
            stored = tifffile.imread(path)
            upright = np.rot90(stored, k=-1)  # the loader's 90° clockwise turn
            assert upright.shape == want.shape
            err = _blocky_error(upright, want)
            assert err < 4.0  # JPEG loss (of the sensor noise, mostly) only
            # ... and turning the other way would not match.
            assert _blocky_error(np.rot90(stored, k=1), want) > 3 * err


def test_generation_is_byte_identical_for_the_same_parameters(tmp_path):
    params = _small(train_images=12, test_images=10)
    G.write_world(params, tmp_path / "a", progress=False)
    G.write_world(params, tmp_path / "b", progress=False)
    files_a = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(tmp_path / "b") for p in (tmp_path / "b").rglob("*") if p.is_file())
    assert files_a == files_b and len(files_a) > 20
    for rel in files_a:
        assert (tmp_path / "a" / rel).read_bytes() == (tmp_path / "b" / rel).read_bytes(), rel


def test_parameters_change_the_key():
    base = _small()
    assert _small().key() == base.key()
    for change in (dict(world_seed=1), dict(train_images=41), dict(render_width=64),
                   dict(test_weather="snow_bare"), dict(jpeg_quality=80)):
        assert _small(**change).key() != base.key(), change


def test_the_preset_description_does_not_change_the_key():
    base = _small()
    reworded = dataclasses.replace(
        base, preset=dataclasses.replace(base.preset, description="reworded"))
    assert reworded.key() == base.key()
    assert reworded.to_dict()["preset"]["description"] == "reworded"  # still recorded
    resized = dataclasses.replace(base, preset=dataclasses.replace(base.preset, blocks_x=3))
    assert resized.key() != base.key()


def test_a_half_written_world_is_never_reused(tmp_path):
    params = _small(train_images=10, test_images=10)
    stale = tmp_path / params.folder_name()
    stale.mkdir()
    (stale / "leftover.txt").write_text("interrupted")
    killed = tmp_path / f".{params.folder_name()}.999.deadbeef.tmp"  # a killed generator's
    killed.mkdir()
    root = G.ensure_world(params, tmp_path, progress=False)
    assert root == stale and G.is_complete(root)
    assert not (root / "leftover.txt").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporaries


def test_a_failed_generation_leaves_nothing_behind(tmp_path, monkeypatch):
    params = _small(train_images=10, test_images=10)

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(G, "_render_session", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        G.ensure_world(params, tmp_path, progress=False)
    assert not (tmp_path / params.folder_name()).exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporaries


def test_parallel_callers_generate_once(tmp_path, monkeypatch):
    params = _small(train_images=10, test_images=10)
    calls = []
    real = G.write_world

    def counting(*args, **kwargs):
        calls.append(1)
        time.sleep(0.3)  # make sure the other caller arrives while this one works
        return real(*args, **kwargs)

    monkeypatch.setattr(G, "write_world", counting)
    roots: list[Path] = []
    threads = [threading.Thread(target=lambda: roots.append(
        G.ensure_world(params, tmp_path, progress=False))) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(calls) == 1
    assert len(roots) == 2 and roots[0] == roots[1] and G.is_complete(roots[0])


def test_a_cut_file_makes_the_world_generated_again_identically(tmp_path):
    params = _small(train_images=10, test_images=10)
    root = G.ensure_world(params, tmp_path, progress=False)
    manifest = json.loads((root / G.COMPLETE_MARKER).read_text())
    assert manifest["kind"] == G.MANIFEST_KIND and manifest["key"].startswith(params.key())
    assert manifest["version"] == G.GENERATOR_VERSION and manifest["sessions"] == [
        s.date for s in params.sessions]
    assert manifest["inputs"] == json.loads(json.dumps(params.key_inputs()))
    victim = sorted(root.rglob("*.tiff"))[3]
    good = victim.read_bytes()
    assert manifest["files"][victim.relative_to(root).as_posix()] == {"size": len(good)}
    with open(victim, "r+b") as f:  # a real truncated file (a crash while copying the cache)
        f.truncate(len(good) // 2)
    assert not G.is_complete(root)
    again = G.ensure_world(params, tmp_path, progress=False)
    assert again == root and G.is_complete(root)
    assert victim.read_bytes() == good  # regenerated bit-for-bit
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
