"""The decode-once image cache and the image decoding helpers."""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vpcframe.data import image_cache, image_io
from vpcframe.data.errors import BadImageError, MissingDataError
from vpcframe.data.image_io import ImageTransform


@pytest.fixture
def count_decodes(monkeypatch):
    calls: list[Path] = []
    lock = threading.Lock()
    real = image_io.read_image

    def counting(path):
        with lock:
            calls.append(Path(path))
        return real(path)

    monkeypatch.setattr(image_io, "read_image", counting)
    return calls


@pytest.fixture
def pngs(tmp_path):
    """Six 12x10 PNGs, image i filled with grey level 20*i + 10 and a red top-left pixel block."""
    folder = tmp_path / "src"
    folder.mkdir()
    paths = []
    for i in range(6):
        img = np.full((12, 10, 3), 20 * i + 10, dtype=np.uint8)
        img[:3, :3] = (255, 0, 0)
        p = folder / f"img{i}.png"
        Image.fromarray(img).save(p)
        paths.append(p)
    return paths


def _build(paths, tmp_path, size=8, **kwargs):
    return image_cache.load_or_build(paths, ImageTransform(size), tmp_path / "cache",
                                     progress=False, **kwargs)


def test_builds_then_serves_without_decoding(pngs, tmp_path, count_decodes):
    first = _build(pngs, tmp_path)
    assert first.images.shape == (6, 8, 8, 3) and first.n_decoded == 6
    assert len(count_decodes) == 6
    np.testing.assert_array_equal(first.kept, np.arange(6))
    # Grey level of each row follows the source order (bottom-right pixel is pure grey).
    np.testing.assert_array_equal(first.images[:, -1, -1, 0], 20 * np.arange(6) + 10)
    count_decodes.clear()
    second = _build(pngs, tmp_path)
    assert count_decodes == [] and second.n_decoded == 0
    assert second.key == first.key and second.path == first.path
    np.testing.assert_array_equal(second.images, first.images)
    assert not second.images.flags.writeable
    leftovers = [p.name for p in (tmp_path / "cache" / "images").iterdir() if ".tmp" in p.name]
    assert leftovers == []


def test_key_changes_with_files_order_and_transform(pngs, tmp_path):
    key = image_cache.cache_key(pngs, ImageTransform(8))
    assert image_cache.cache_key(pngs, ImageTransform(8)) == key
    assert image_cache.cache_key(pngs[::-1], ImageTransform(8)) != key
    assert image_cache.cache_key(pngs[:-1], ImageTransform(8)) != key
    assert image_cache.cache_key(pngs, ImageTransform(9)) != key
    assert image_cache.cache_key(pngs, ImageTransform(8, rotate_cw=90)) != key
    assert image_cache.cache_key(pngs, ImageTransform(8, resample="nearest")) != key
    # The key is the files' content identity: a new modification time alone keeps it
    # (copied data reuses the cache), a change of content of the same size does not.
    st = pngs[2].stat()
    os.utime(pngs[2], ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    assert image_cache.cache_key(pngs, ImageTransform(8)) == key
    data = bytearray(pngs[2].read_bytes())
    data[-1] ^= 0xFF
    pngs[2].write_bytes(bytes(data))
    assert image_cache.cache_key(pngs, ImageTransform(8)) != key


def test_edited_source_is_decoded_again(pngs, tmp_path, count_decodes):
    _build(pngs, tmp_path)
    Image.fromarray(np.full((12, 10, 3), 250, np.uint8)).save(pngs[1])
    st = pngs[1].stat()
    os.utime(pngs[1], ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    count_decodes.clear()
    again = _build(pngs, tmp_path)
    assert len(count_decodes) == 6
    assert again.images[1, -1, -1, 0] == 250


def test_bad_sources_skipped_or_raised(pngs, tmp_path, caplog):
    pngs[2].write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    with pytest.raises(BadImageError, match="img2.png"):
        _build(pngs, tmp_path, on_bad_image="error")
    assert not list((tmp_path / "cache" / "images").glob("*.npy"))  # nothing committed
    result = _build(pngs, tmp_path, on_bad_image="skip")
    np.testing.assert_array_equal(result.kept, [0, 1, 3, 4, 5])
    assert result.images.shape == (5, 8, 8, 3)
    np.testing.assert_array_equal(result.images[:, -1, -1, 0], [10, 30, 70, 90, 110])
    assert [Path(b).name for b in result.bad] == ["img2.png"]
    assert "img2.png" in caplog.text
    again = _build(pngs, tmp_path, on_bad_image="skip")  # served from the cache, same answer
    assert again.n_decoded == 0 and again.bad == result.bad
    np.testing.assert_array_equal(again.kept, result.kept)


def test_missing_source_is_named(pngs, tmp_path):
    pngs[4].unlink()
    with pytest.raises(MissingDataError, match="img4.png"):
        _build(pngs, tmp_path)


def test_unusable_cache_is_rebuilt(pngs, tmp_path, count_decodes):
    first = _build(pngs, tmp_path)
    meta = first.path.with_suffix(".json")
    data = json.loads(meta.read_text())
    data["kept"] = data["kept"][:3]  # sidecar no longer matches the array
    meta.write_text(json.dumps(data))
    count_decodes.clear()
    again = _build(pngs, tmp_path)
    assert len(count_decodes) == 6 and again.images.shape[0] == 6


def test_array_without_sidecar_is_not_trusted(pngs, tmp_path, count_decodes):
    first = _build(pngs, tmp_path)
    first.path.with_suffix(".json").unlink()  # as if a writer died before committing
    count_decodes.clear()
    _build(pngs, tmp_path)
    assert len(count_decodes) == 6


def test_truncated_cache_file_is_rebuilt_and_leftovers_removed(pngs, tmp_path, count_decodes):
    first = _build(pngs, tmp_path)
    good = np.array(first.images)
    size = first.path.stat().st_size
    with open(first.path, "r+b") as f:  # cut as by a crash while copying the cache
        f.truncate(size // 2)
    leftover = first.path.with_name(f".{first.path.stem}.999.deadbeef.tmp.npy")  # a killed builder's
    leftover.write_bytes(b"half")
    count_decodes.clear()
    again = _build(pngs, tmp_path)
    assert len(count_decodes) == 6 and again.n_decoded == 6
    np.testing.assert_array_equal(np.asarray(again.images), good)
    assert again.path.stat().st_size == size and not leftover.exists()
    # Served as a read-only memory map of the cache file (no second copy in memory).
    served = _build(pngs, tmp_path)
    assert isinstance(served.images, np.memmap) and Path(served.images.filename) == served.path
    manifest = json.loads(served.path.with_suffix(".json").read_text())
    assert manifest["kind"] == "images" and manifest["files"][served.path.name]["size"] == size


def test_concurrent_builders_decode_once(pngs, tmp_path, count_decodes):
    results, errors = [], []

    def job():
        try:
            results.append(_build(pngs, tmp_path, num_workers=1))
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=job) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert len(count_decodes) == 6  # one build; the others waited on the lock and reused it
    assert sorted(r.n_decoded for r in results) == [0, 0, 6]


def test_argument_validation(pngs, tmp_path):
    with pytest.raises(ValueError, match="on_bad_image"):
        _build(pngs, tmp_path, on_bad_image="maybe")
    with pytest.raises(ValueError, match="num_workers"):
        _build(pngs, tmp_path, num_workers=0)
    with pytest.raises(ValueError, match="image_size"):
        ImageTransform(0)
    with pytest.raises(ValueError, match="rotate_cw"):
        ImageTransform(8, rotate_cw=45)
    with pytest.raises(ValueError, match="resample"):
        ImageTransform(8, resample="cubic-ish")


def test_transform_rotates_clockwise_then_resizes():
    img = np.zeros((4, 6, 3), np.uint8)
    img[0, 0] = (255, 0, 0)  # top-left goes to top-right under a clockwise quarter turn
    out = ImageTransform(image_size=6, rotate_cw=90, resample="nearest").apply(img)
    assert out.shape == (6, 6, 3)
    turned = np.rot90(img, k=-1)
    assert turned.shape == (6, 4, 3) and tuple(turned[0, -1]) == (255, 0, 0)
    assert tuple(out[0, -1]) == (255, 0, 0) and tuple(out[-1, 0]) == (0, 0, 0)
    same = ImageTransform(image_size=4, rotate_cw=180).apply(np.zeros((4, 4, 3), np.uint8))
    assert same.shape == (4, 4, 3)


@pytest.mark.parametrize(
    "array, expected",
    [
        (np.full((3, 2), 7, np.uint8), (3, 2, 3)),
        (np.full((3, 2, 1), 7, np.uint8), (3, 2, 3)),
        (np.full((3, 2, 4), 7, np.uint8), (3, 2, 3)),
        (np.full((3, 2, 3), 65535, np.uint16), (3, 2, 3)),
    ],
)
def test_to_rgb_uint8_shapes(array, expected):
    out = image_io.to_rgb_uint8(array)
    assert out.shape == expected and out.dtype == np.uint8
    assert out.max() == (255 if array.dtype == np.uint16 else 7)


def test_to_rgb_uint8_refuses_odd_input():
    with pytest.raises(ValueError, match="channels"):
        image_io.to_rgb_uint8(np.zeros((2, 2, 2), np.uint8))
    with pytest.raises(ValueError, match="pixel type"):
        image_io.to_rgb_uint8(np.zeros((2, 2, 3), np.float32))


def test_read_image_formats(tmp_path):
    img = np.zeros((8, 6, 3), np.uint8)
    img[:4] = (200, 100, 50)
    for name in ("a.png", "a.jpg", "a.bmp", "a.tiff"):
        Image.fromarray(img).save(tmp_path / name)
        out = image_io.read_image(tmp_path / name)
        assert out.shape == (8, 6, 3)
        assert np.abs(out[1, 1].astype(int) - (200, 100, 50)).max() < 12
    Image.fromarray(img[:, :, 0]).save(tmp_path / "grey.png")
    assert image_io.read_image(tmp_path / "grey.png").shape == (8, 6, 3)
    with pytest.raises(BadImageError, match="nothing.png"):
        image_io.read_image(tmp_path / "nothing.png")
