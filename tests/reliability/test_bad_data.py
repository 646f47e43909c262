"""Bad data caught at the door: truncated TIFFs, both sessions checked before any image is
decoded, and an image cache that verifies its entries and survives moving the dataset."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from tests.data.conftest import write_nclt_tree
from vpcframe.data import image_cache, image_io, nclt_layout
from vpcframe.data.errors import BadImageError, DataFormatError
from vpcframe.data.folder import FolderConfig, FolderDataset
from vpcframe.data.image_io import ImageTransform
from vpcframe.data.nclt import NCLTConfig, NCLTDataset, load_nclt_session

TRAIN, TEST = "2012-03-31", "2012-08-04"


@pytest.fixture
def decodes(monkeypatch):
    """Every image decode of this test, by path."""
    seen: list[Path] = []
    real = image_io.load_transformed

    def counting(path, transform):
        seen.append(Path(path))
        return real(path, transform)

    monkeypatch.setattr(image_io, "load_transformed", counting)
    return seen


@pytest.mark.parametrize("keep", [0.5, 0.9])
def test_truncated_tiff_is_skipped_and_counted_or_an_error(tmp_path, keep):
    tree = write_nclt_tree(tmp_path / "nclt", n_images=5, n_before=0, n_after=0,
                           image_hw=(120, 96))
    victim = tree.image_paths[2]
    data = victim.read_bytes()
    victim.write_bytes(data[: int(len(data) * keep)])
    s = load_nclt_session(tree.root, tree.date, 5, 16, tmp_path / "cache", on_bad_image="skip")
    assert s.info["n_bad_images"] == 1 and s.info["bad_images"] == [victim.name]
    assert len(s) == 4
    with pytest.raises(BadImageError, match=rf"{victim.name}.*truncated TIFF"):
        load_nclt_session(tree.root, tree.date, 5, 16, tmp_path / "cache2", on_bad_image="error")


def test_complete_tiff_still_decodes(tmp_path):
    tree = write_nclt_tree(tmp_path / "nclt", n_images=2, n_before=0, n_after=0)
    image_io.check_tiff_complete(tree.image_paths[0])
    assert image_io.read_image(tree.image_paths[0]).shape[2] == 3


def _two_sessions(root: Path):
    write_nclt_tree(root, date=TRAIN, n_images=6, n_before=0, n_after=0)
    return write_nclt_tree(root, date=TEST, n_images=6, n_before=0, n_after=0)


def test_bad_test_ground_truth_fails_before_any_image_is_decoded(tmp_path, decodes):
    root = tmp_path / "nclt"
    _two_sessions(root)
    gt = nclt_layout.groundtruth_path(root, TEST)
    rows = [line.split(",")[:6] for line in gt.read_text().splitlines()]
    gt.write_text("\n".join(",".join(r) for r in rows) + "\n")  # 6 columns instead of 7
    dataset = NCLTDataset(NCLTConfig(root=str(root), train_date=TRAIN, test_date=TEST))
    with pytest.raises(DataFormatError, match=gt.name):
        dataset.load(16, tmp_path / "cache")
    assert decodes == []


def test_sessions_that_do_not_overlap_fail_before_decoding(tmp_path, decodes):
    root = tmp_path / "nclt"
    tree = _two_sessions(root)
    rows = tree.gt_rows.copy()
    rows[:, 1] += 5000.0  # the test session 5 km away (another frame, another place)
    nclt_layout.write_groundtruth(root, TEST, rows)
    dataset = NCLTDataset(NCLTConfig(root=str(root), train_date=TRAIN, test_date=TEST))
    with pytest.raises(DataFormatError, match=rf"{TEST} does not overlap .*{TRAIN}"):
        dataset.load(16, tmp_path / "cache")
    assert decodes == []


def _folder_session(folder: Path, n: int, x0: float) -> None:
    from PIL import Image

    folder.mkdir(parents=True)
    lines = ["image,timestamp,x,y,yaw"]
    for i in range(n):
        Image.fromarray(np.full((12, 12, 3), 10 * i, np.uint8)).save(folder / f"{i}.png")
        lines.append(f"{i}.png,{i},{x0 + 2.0 * i},0,0")
    (folder / "poses.csv").write_text("\n".join(lines) + "\n")


def test_folder_sessions_that_do_not_overlap_fail_before_decoding(tmp_path, decodes):
    _folder_session(tmp_path / "data" / "train", 5, 0.0)
    _folder_session(tmp_path / "data" / "test", 5, 9000.0)
    dataset = FolderDataset(FolderConfig(root=str(tmp_path / "data")))
    with pytest.raises(DataFormatError, match="test does not overlap"):
        dataset.load(8, tmp_path / "cache")
    assert decodes == []
    _folder_session(tmp_path / "data2" / "train", 5, 0.0)
    _folder_session(tmp_path / "data2" / "test", 5, 1.0)
    pair = FolderDataset(FolderConfig(root=str(tmp_path / "data2"))).load(8, tmp_path / "cache")
    assert len(pair.train) == len(pair.test) == 5


def _pngs(folder: Path, n: int = 6) -> list[Path]:
    from PIL import Image

    folder.mkdir(parents=True)
    paths = []
    for i in range(n):
        paths.append(folder / f"img{i}.png")
        Image.fromarray(np.full((10, 12, 3), 20 * i + 10, np.uint8)).save(paths[-1])
    return paths


def test_zeroed_image_cache_entry_of_the_right_size_is_rebuilt(tmp_path, decodes):
    pngs = _pngs(tmp_path / "src")
    first = image_cache.load_or_build(pngs, ImageTransform(8), tmp_path / "cache", label="t")
    good = np.array(first.images)
    pixels = np.load(first.path, mmap_mode="r+")  # same file, same size, pixels zeroed
    pixels[:] = 0
    pixels.flush()
    del pixels
    decodes.clear()
    again = image_cache.load_or_build(pngs, ImageTransform(8), tmp_path / "cache", label="t")
    assert len(decodes) == 6 and again.n_decoded == 6
    np.testing.assert_array_equal(np.asarray(again.images), good)


def test_moving_the_dataset_folder_reuses_the_image_cache(tmp_path, decodes):
    pngs = _pngs(tmp_path / "before" / "imgs")
    first = image_cache.load_or_build(pngs, ImageTransform(8), tmp_path / "cache", label="t")
    moved = tmp_path / "elsewhere" / "copy"
    shutil.copytree(tmp_path / "before", moved)  # new paths and modification times
    shutil.rmtree(tmp_path / "before")
    decodes.clear()
    again = image_cache.load_or_build(sorted((moved / "imgs").glob("*.png")), ImageTransform(8),
                                      tmp_path / "cache", label="t")
    assert decodes == [] and again.n_decoded == 0 and again.key == first.key
