"""The NCLT loader on small NCLT-layout trees written by the tests (see conftest.py)."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np
import pytest

from vpcframe.data import image_io
from vpcframe.data.errors import BadImageError, DataFormatError, MissingDataError
from vpcframe.data.nclt import NCLTConfig, NCLTDataset, load_nclt_session
from vpcframe.geometry import heading_difference_deg
from vpcframe.plugins.registry import get_registry, to_plugin_config

SIZE = 24


@pytest.fixture
def count_decodes(monkeypatch):
    """Counts calls of ``image_io.read_image`` (the one function that decodes files)."""
    calls: list[Path] = []
    real = image_io.read_image

    def counting(path):
        calls.append(Path(path))
        return real(path)

    monkeypatch.setattr(image_io, "read_image", counting)
    return calls


def _load(tree, tmp_path, **kwargs):
    size = kwargs.pop("image_size", SIZE)
    return load_nclt_session(tree.root, tree.date, tree.camera, size, tmp_path / "cache",
                             **kwargs)


def test_session_upright_images_and_interpolated_poses(nclt_tree, tmp_path, quadrant_helpers):
    tree = nclt_tree(n_images=12, n_before=2, n_after=1, image_hw=(40, 32))
    s = _load(tree, tmp_path)

    assert s.name == tree.date
    assert s.images.shape == (9, SIZE, SIZE, 3) and s.images.dtype == np.uint8
    assert s.info["n_images_found"] == 12
    assert s.info["n_outside_gt"] == 3
    assert s.info["gt_rows_dropped_nan"] == 3
    np.testing.assert_array_equal(s.poses.utime, tree.image_utime[tree.inside])
    for k, img in enumerate(s.images):
        quadrant_helpers.assert_upright(img)
        assert quadrant_helpers.decoded_index(img) == 2 + k  # row k is the (2+k)-th image
    np.testing.assert_allclose(s.poses.xy[:, 0], tree.true_x(s.poses.utime), atol=1e-9)
    np.testing.assert_allclose(s.poses.xy[:, 1], 0.0, atol=1e-12)


def test_yaw_is_interpolated_across_the_seam(nclt_tree, tmp_path):
    # yaw goes from pi-0.3 up through +pi (stored wrapped to -pi..): a naive interpolation of
    # the wrapped values between pi-eps and -pi+eps would give ~0 there.
    tree = nclt_tree(n_images=12, yaw0=np.pi - 0.3, yaw_rate=0.25)
    s = _load(tree, tmp_path)
    true = tree.true_yaw(s.poses.utime)
    assert true.min() < np.pi < true.max()  # the session really crosses the seam
    assert np.all(heading_difference_deg(s.poses.yaw, true) < 1e-6)
    assert np.all((s.poses.yaw >= -np.pi) & (s.poses.yaw < np.pi))


def test_nclt_dataset_loads_the_pair_and_is_registered(nclt_tree, tmp_path):
    train = nclt_tree(date="2012-03-31", n_images=8)
    nclt_tree(date="2012-08-04", n_images=6, n_before=0, n_after=0)
    cls = get_registry().load("dataset", "nclt")
    assert cls is NCLTDataset
    config = to_plugin_config(cls, {"name": "nclt", "root": str(train.root), "camera": 5})
    pair = cls(config).load(SIZE, tmp_path / "cache")
    assert (pair.train.name, pair.test.name) == ("2012-03-31", "2012-08-04")
    assert len(pair.train) == 5 and len(pair.test) == 6
    assert pair.train.fingerprint != pair.test.fingerprint


def test_root_is_required_and_must_exist(tmp_path):
    with pytest.raises(ValueError, match="dataset.root is required"):
        NCLTDataset(NCLTConfig())
    missing = tmp_path / "nowhere"
    with pytest.raises(MissingDataError, match=str(missing)):
        NCLTDataset(NCLTConfig(root=str(missing)))
    with pytest.raises(MissingDataError, match="root folder not found"):
        load_nclt_session(missing, "2012-03-31", 5, SIZE, tmp_path / "cache")


def test_missing_date_names_the_folder_and_lists_dates(nclt_tree, tmp_path):
    tree = nclt_tree(date="2012-03-31", n_images=4, n_before=0, n_after=0)
    with pytest.raises(MissingDataError, match=r"2012-08-04.*dates present.*2012-03-31"):
        NCLTDataset(NCLTConfig(root=str(tree.root)))  # the default test date is absent
    with pytest.raises(MissingDataError, match="2012-01-01"):
        load_nclt_session(tree.root, "2012-01-01", 5, SIZE, tmp_path / "cache")


def test_missing_groundtruth_file(nclt_tree, tmp_path):
    tree = nclt_tree(n_images=4)
    gt = tree.root / "ground_truth" / f"groundtruth_{tree.date}.csv"
    gt.unlink()
    with pytest.raises(MissingDataError, match=f"ground truth.*{gt.name}"):
        _load(tree, tmp_path)


def test_missing_camera_folder(nclt_tree, tmp_path):
    tree = nclt_tree(n_images=4, camera=5)
    with pytest.raises(MissingDataError, match=r"Cam3.*cameras present: Cam5"):
        load_nclt_session(tree.root, tree.date, 3, SIZE, tmp_path / "cache")


def test_wrong_column_count_names_file_and_counts(nclt_tree, tmp_path, count_decodes):
    tree = nclt_tree(n_images=4)
    gt = tree.root / "ground_truth" / f"groundtruth_{tree.date}.csv"
    np.savetxt(gt, tree.gt_rows[:, :6], delimiter=",")
    with pytest.raises(DataFormatError, match=rf"{gt.name} has 6 columns, expected 7"):
        _load(tree, tmp_path)
    assert count_decodes == []  # failed before decoding anything


def test_groundtruth_with_only_nan_rows(nclt_tree, tmp_path):
    tree = nclt_tree(n_images=4)
    gt = tree.root / "ground_truth" / f"groundtruth_{tree.date}.csv"
    gt.write_text("1,NaN,NaN,NaN,NaN,NaN,NaN\n2,NaN,NaN,NaN,NaN,NaN,NaN\n")
    with pytest.raises(DataFormatError, match="no row with finite"):
        _load(tree, tmp_path)


def test_no_images_names_the_folder(nclt_tree, tmp_path):
    tree = nclt_tree(n_images=3)
    for p in tree.image_paths:
        p.unlink()
    (tree.image_paths[0].parent / "notes.txt").write_text("not an image")
    with pytest.raises(MissingDataError, match=r"no NCLT images.*Cam5"):
        _load(tree, tmp_path)


def test_no_image_inside_groundtruth_range(nclt_tree, tmp_path):
    tree = nclt_tree(n_images=6)
    for p in np.asarray(tree.image_paths)[tree.inside]:
        Path(p).unlink()
    with pytest.raises(DataFormatError, match="ground-truth time range"):
        _load(tree, tmp_path)


def _damage(tree):
    """Corrupt image 3 (garbage bytes) and truncate image 5 (first half kept)."""
    corrupt, truncated = tree.image_paths[3], tree.image_paths[5]
    corrupt.write_bytes(b"this is not a tiff" * 20)
    data = truncated.read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    return corrupt, truncated


def test_bad_images_skipped_counted_and_logged(nclt_tree, tmp_path, caplog, quadrant_helpers):
    tree = nclt_tree(n_images=8, n_before=1, n_after=0)
    corrupt, truncated = _damage(tree)
    with caplog.at_level(logging.WARNING):
        s = _load(tree, tmp_path, on_bad_image="skip")
    assert s.info["n_bad_images"] == 2
    assert sorted(s.info["bad_images"]) == sorted([corrupt.name, truncated.name])
    assert corrupt.name in caplog.text and truncated.name in caplog.text
    expected = [i for i in range(1, 8) if i not in (3, 5)]
    assert [quadrant_helpers.decoded_index(img) for img in s.images] == expected
    np.testing.assert_array_equal(s.poses.utime, tree.image_utime[expected])


def test_bad_image_error_policy_names_the_file(nclt_tree, tmp_path):
    tree = nclt_tree(n_images=8, n_before=1, n_after=0)
    corrupt, _ = _damage(tree)
    with pytest.raises(BadImageError, match=corrupt.name):
        _load(tree, tmp_path, on_bad_image="error")
    # A cache built under "skip" remembers the bad file; "error" still refuses it.
    _load(tree, tmp_path, on_bad_image="skip")
    with pytest.raises(BadImageError, match=corrupt.name):
        _load(tree, tmp_path, on_bad_image="error")


def test_truncated_image_alone_is_detected(nclt_tree, tmp_path):
    tree = nclt_tree(n_images=4, n_before=0, n_after=0)
    data = tree.image_paths[2].read_bytes()
    tree.image_paths[2].write_bytes(data[: len(data) - len(data) // 3])
    with pytest.raises(BadImageError, match=tree.image_paths[2].name):
        _load(tree, tmp_path, on_bad_image="error")


def test_all_images_bad_is_an_error(nclt_tree, tmp_path):
    tree = nclt_tree(n_images=3, n_before=0, n_after=0)
    for p in tree.image_paths:
        p.write_bytes(b"junk")
    with pytest.raises(DataFormatError, match="could be decoded"):
        _load(tree, tmp_path)


def test_second_load_decodes_nothing(nclt_tree, tmp_path, count_decodes):
    tree = nclt_tree(n_images=7)
    first = _load(tree, tmp_path)
    assert len(count_decodes) == len(first) == 4 and first.info["n_decoded"] == 4
    count_decodes.clear()
    second = _load(tree, tmp_path)
    assert count_decodes == [] and second.info["n_decoded"] == 0
    np.testing.assert_array_equal(second.images, first.images)
    assert second.fingerprint == first.fingerprint
    assert isinstance(second.images, np.memmap) and not second.images.flags.writeable


def test_changing_image_size_rebuilds(nclt_tree, tmp_path, count_decodes, quadrant_helpers):
    tree = nclt_tree(n_images=6)
    a = _load(tree, tmp_path, image_size=16)
    count_decodes.clear()
    b = _load(tree, tmp_path, image_size=20)
    assert len(count_decodes) == len(b) and b.images.shape[1:] == (20, 20, 3)
    assert a.fingerprint != b.fingerprint
    quadrant_helpers.assert_upright(b.images[0])


def test_changed_image_or_poses_change_the_fingerprint(nclt_tree, tmp_path, count_decodes,
                                                       quadrant_helpers):
    tree = nclt_tree(n_images=6)
    base = _load(tree, tmp_path)
    # New content for one image (newer mtime): rebuilt, and the fingerprint moves.
    from vpcframe.data.nclt_layout import write_camera_image

    path = write_camera_image(tree.root, tree.date, tree.camera, int(tree.image_utime[3]),
                              quadrant_helpers.quadrant_image(40, 32, 17))
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    count_decodes.clear()
    edited = _load(tree, tmp_path)
    assert len(count_decodes) == len(edited)
    assert edited.fingerprint != base.fingerprint
    assert quadrant_helpers.decoded_index(edited.images[1]) == 17
    # Other poses (same images): fingerprint moves, images still served from the cache.
    gt = tree.root / "ground_truth" / f"groundtruth_{tree.date}.csv"
    rows = tree.gt_rows.copy()
    rows[:, 2] += 5.0
    np.savetxt(gt, rows, delimiter=",", fmt="%.17g")
    count_decodes.clear()
    moved = _load(tree, tmp_path)
    assert count_decodes == []
    assert moved.fingerprint != edited.fingerprint
    np.testing.assert_allclose(moved.poses.xy[:, 1], 5.0)


def test_every_nth(nclt_tree, tmp_path, quadrant_helpers):
    tree = nclt_tree(n_images=12, n_before=2, n_after=0)
    s = _load(tree, tmp_path, every_nth=3)
    assert [quadrant_helpers.decoded_index(img) for img in s.images] == [2, 5, 8, 11]
    assert s.info["n_subsampled_out"] == 10 - 4


def test_min_distance(nclt_tree, tmp_path):
    # 2 m/s at 5 Hz: 0.4 m between images; 1.0 m minimum keeps every third image.
    tree = nclt_tree(n_images=12, n_before=0, n_after=0, speed=2.0)
    s = _load(tree, tmp_path, min_distance_m=1.0)
    np.testing.assert_array_equal(s.poses.utime, tree.image_utime[[0, 3, 6, 9]])
    both = _load(tree, tmp_path, every_nth=2, min_distance_m=1.0)  # 0.8 m apart, then >= 1 m
    np.testing.assert_array_equal(both.poses.utime, tree.image_utime[[0, 4, 8]])


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"camera": 6}, "dataset.camera"),
        ({"camera": -1}, "dataset.camera"),
        ({"every_nth": 0}, "dataset.every_nth"),
        ({"min_distance_m": -1.0}, "dataset.min_distance_m"),
        ({"min_distance_m": float("nan")}, "dataset.min_distance_m"),
        ({"on_bad_image": "ignore"}, "dataset.on_bad_image"),
        ({"train_date": ""}, "dataset.train_date"),
        ({"test_date": "../x"}, "dataset.test_date"),
    ],
)
def test_config_validation_names_the_key(kwargs, key):
    with pytest.raises(ValueError, match=key):
        NCLTConfig(root="/data/nclt", **kwargs)


def test_load_function_validates_before_touching_files(tmp_path):
    with pytest.raises(ValueError, match="image_size"):
        load_nclt_session(tmp_path, "2012-03-31", 5, 0, tmp_path / "cache")
    with pytest.raises(ValueError, match="dataset.camera"):
        load_nclt_session(tmp_path, "2012-03-31", 9, 16, tmp_path / "cache")
