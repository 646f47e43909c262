"""The bring-your-own loader (dataset=folder) on small folders written by the tests."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vpcframe.data.errors import BadImageError, DataFormatError, MissingDataError
from vpcframe.data.folder import FolderConfig, FolderDataset, load_folder_session
from vpcframe.plugins.registry import get_registry, to_plugin_config

SIZE = 16
#: Custom column names used by most tests, as a user's CSV might have them.
CUSTOM = dict(image_column="file", time_column="t", x_column="north", y_column="east",
              yaw_column="heading")


def write_session(folder: Path, rows: list[dict],
                  header=("file", "t", "north", "east", "heading"),
                  helpers=None, rotate_stored: int = 0) -> Path:
    """Write a session folder: one image per row (named by the row's ``file``; pixel level
    encodes ``row["i"]``), and ``poses.csv`` with ``header`` (rows in the given order)."""
    folder.mkdir(parents=True, exist_ok=True)
    for row in rows:
        if row.get("no_image"):
            continue
        img = helpers.quadrant_image(20, 16, row["i"])
        img = np.rot90(img, k=rotate_stored // 90)  # stored turned counter-clockwise
        path = folder / row["file"]
        path.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(np.ascontiguousarray(img)).save(path, quality=95)
    lines = [",".join(header)]
    for row in rows:
        lines.append(",".join(str(row.get(col, "")) for col in header))
    (folder / "poses.csv").write_text("\n".join(lines) + "\n")
    return folder


def _rows(n: int, t_scale: float = 1.0, shuffle: bool = False, suffix: str = ".png"):
    rows = [{"i": i, "file": f"cam/frame_{chr(97 + i)}{suffix}", "t": 10 + i * t_scale,
             "north": 3.0 * i, "east": -1.0 * i, "heading": 10.0 * i} for i in range(n)]
    if shuffle:
        rows = [rows[j] for j in np.random.default_rng(0).permutation(n)]
    return rows


def _config(**kwargs) -> FolderConfig:
    return FolderConfig(**{**CUSTOM, "time_unit": "s", "yaw_unit": "deg", **kwargs})


def test_custom_columns_units_and_sorting(tmp_path, quadrant_helpers):
    folder = write_session(tmp_path / "mine", _rows(6, shuffle=True), helpers=quadrant_helpers)
    s = load_folder_session(folder, _config(), SIZE, tmp_path / "cache")
    assert s.name == "mine" and s.images.shape == (6, SIZE, SIZE, 3)
    assert not s.info["rows_were_sorted"]
    np.testing.assert_array_equal(s.poses.utime, (10 + np.arange(6)) * 1_000_000)
    np.testing.assert_allclose(s.poses.xy, np.column_stack([3.0 * np.arange(6), -np.arange(6)]))
    np.testing.assert_allclose(s.poses.yaw, np.radians(10.0 * np.arange(6)))
    assert [quadrant_helpers.decoded_index(img) for img in s.images] == list(range(6))
    for img in s.images:
        quadrant_helpers.assert_upright(img)


@pytest.mark.parametrize(
    "unit, values, expected_us",
    [
        ("s", ["1.5", "2.25"], [1_500_000, 2_250_000]),
        ("ms", ["1500", "2250.5"], [1_500_000, 2_250_500]),
        ("us", ["1333000000000000", "1333000000000001"],
         [1_333_000_000_000_000, 1_333_000_000_000_001]),
        ("ns", ["1333000000000000000", "1333000000000001499"],
         [1_333_000_000_000_000, 1_333_000_000_000_001]),
    ],
)
def test_time_units(tmp_path, quadrant_helpers, unit, values, expected_us):
    rows = _rows(2)
    for row, v in zip(rows, values):
        row["t"] = v
    folder = write_session(tmp_path / "s", rows, helpers=quadrant_helpers)
    s = load_folder_session(folder, _config(time_unit=unit), SIZE, tmp_path / "cache")
    np.testing.assert_array_equal(s.poses.utime, expected_us)


def test_radians_are_kept(tmp_path, quadrant_helpers):
    rows = _rows(3)
    for row in rows:
        row["heading"] = 0.5 * row["i"]
    folder = write_session(tmp_path / "s", rows, helpers=quadrant_helpers)
    s = load_folder_session(folder, _config(yaw_unit="rad"), SIZE, tmp_path / "cache")
    np.testing.assert_allclose(s.poses.yaw, [0.0, 0.5, 1.0])


def test_heading_from_travel_when_there_is_no_yaw_column(tmp_path, quadrant_helpers):
    # An L-shaped drive north then east, with a stop at the corner, in a CSV with no heading.
    north = [0.0, 2.0, 4.0, 6.0, 6.0, 6.0, 6.0, 6.0, 6.0]
    east = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 4.0, 6.0]
    rows = [{"i": i, "file": f"f{i}.png", "t": i, "north": n, "east": e}
            for i, (n, e) in enumerate(zip(north, east))]
    folder = write_session(tmp_path / "s", rows, helpers=quadrant_helpers,
                           header=("file", "t", "north", "east"))
    s = load_folder_session(folder, _config(yaw_column=None), SIZE, tmp_path / "cache")
    deg = np.degrees(s.poses.yaw)
    np.testing.assert_allclose(deg[:4], 0.0)            # driving north (+x)
    np.testing.assert_allclose(deg[-2:], 90.0)          # driving east (+y)
    assert deg[4] == deg[3]  # standing still keeps the last heading of travel
    # the camera's mounting angle is added (here: looking left of the direction of travel)
    left = load_folder_session(folder, _config(yaw_column=None, yaw_offset_deg=90.0), SIZE,
                               tmp_path / "cache")
    np.testing.assert_allclose(left.poses.yaw, s.poses.yaw + np.pi / 2)


def test_heading_from_travel_needs_a_moving_track(tmp_path, quadrant_helpers):
    rows = [{"i": i, "file": f"f{i}.png", "t": i, "north": 1.0, "east": 2.0} for i in range(3)]
    folder = write_session(tmp_path / "s", rows, helpers=quadrant_helpers,
                           header=("file", "t", "north", "east"))
    with pytest.raises(DataFormatError, match=r"poses\.csv.*yaw_column=null.*never moves"):
        load_folder_session(folder, _config(yaw_column=None), SIZE, tmp_path / "cache")


def test_missing_column_names_it_and_lists_header(tmp_path, quadrant_helpers):
    folder = write_session(tmp_path / "s", _rows(3), helpers=quadrant_helpers,
                           header=("file", "t", "north", "east", "yaw_deg"))
    with pytest.raises(DataFormatError) as err:
        load_folder_session(folder, _config(), SIZE, tmp_path / "cache")
    msg = str(err.value)
    assert "'heading'" in msg and "dataset.yaw_column" in msg
    assert "header found: file, t, north, east, yaw_deg" in msg


def test_missing_image_is_named_or_skipped(tmp_path, quadrant_helpers, caplog):
    rows = _rows(4)
    rows[2]["no_image"] = True
    folder = write_session(tmp_path / "s", rows, helpers=quadrant_helpers)
    with pytest.raises(MissingDataError, match="frame_c.png"):
        load_folder_session(folder, _config(), SIZE, tmp_path / "cache")
    with caplog.at_level(logging.WARNING):
        s = load_folder_session(folder, _config(on_missing_image="skip"), SIZE, tmp_path / "cache")
    assert s.info["n_missing_images"] == 1 and s.info["missing_images"] == ["frame_c.png"]
    assert "frame_c.png" in caplog.text
    assert [quadrant_helpers.decoded_index(img) for img in s.images] == [0, 1, 3]


def test_upright_rotation(tmp_path, quadrant_helpers):
    folder = write_session(tmp_path / "s", _rows(2), helpers=quadrant_helpers, rotate_stored=90)
    s = load_folder_session(folder, _config(rotate_cw=90), SIZE, tmp_path / "cache")
    for img in s.images:
        quadrant_helpers.assert_upright(img)
    unrotated = load_folder_session(folder, _config(), SIZE, tmp_path / "cache")
    with pytest.raises(AssertionError):
        quadrant_helpers.assert_upright(unrotated.images[0])


def test_jpeg_and_tiff_images(tmp_path, quadrant_helpers):
    rows = _rows(2, suffix=".jpg") + [
        {"i": 2, "file": "c.tiff", "t": 30, "north": 0, "east": 0, "heading": 0}]
    folder = write_session(tmp_path / "s", rows, helpers=quadrant_helpers)
    s = load_folder_session(folder, _config(), SIZE, tmp_path / "cache")
    assert [quadrant_helpers.decoded_index(img) for img in s.images] == [0, 1, 2]


def test_rows_in_order_without_time_column(tmp_path, quadrant_helpers):
    folder = write_session(tmp_path / "s", _rows(3), helpers=quadrant_helpers,
                           header=("file", "north", "east", "heading"))
    s = load_folder_session(folder, _config(time_column=None), SIZE, tmp_path / "cache")
    np.testing.assert_array_equal(s.poses.utime, [0, 1_000_000, 2_000_000])


def test_rows_with_bad_numbers_are_dropped(tmp_path, quadrant_helpers):
    rows = _rows(4)
    rows[1]["heading"] = "n/a"
    rows[3]["north"] = ""
    folder = write_session(tmp_path / "s", rows, helpers=quadrant_helpers)
    s = load_folder_session(folder, _config(), SIZE, tmp_path / "cache")
    assert s.info["n_invalid_poses"] == 2
    assert [quadrant_helpers.decoded_index(img) for img in s.images] == [0, 2]


def test_subsampling(tmp_path, quadrant_helpers):
    folder = write_session(tmp_path / "s", _rows(7), helpers=quadrant_helpers)  # 3.16 m steps
    s = load_folder_session(folder, _config(every_nth=2), SIZE, tmp_path / "cache")
    assert [quadrant_helpers.decoded_index(img) for img in s.images] == [0, 2, 4, 6]
    s = load_folder_session(folder, _config(min_distance_m=7.0), SIZE, tmp_path / "cache")
    assert [quadrant_helpers.decoded_index(img) for img in s.images] == [0, 3, 6]
    assert s.info["n_subsampled_out"] == 4


def test_corrupt_image_policy(tmp_path, quadrant_helpers):
    folder = write_session(tmp_path / "s", _rows(3), helpers=quadrant_helpers)
    (folder / "cam" / "frame_b.png").write_bytes(b"not a png")
    s = load_folder_session(folder, _config(), SIZE, tmp_path / "cache")
    assert s.info["n_bad_images"] == 1 and len(s) == 2
    with pytest.raises(BadImageError, match="frame_b.png"):
        load_folder_session(folder, _config(on_bad_image="error"), SIZE, tmp_path / "cache2")


def test_dataset_plugin_pair_and_cache(tmp_path, quadrant_helpers):
    root = tmp_path / "byo"
    write_session(root / "day1", _rows(5), helpers=quadrant_helpers)
    write_session(root / "day2", _rows(3), helpers=quadrant_helpers)
    cls = get_registry().load("dataset", "folder")
    assert cls is FolderDataset
    config = to_plugin_config(cls, {"name": "folder", "root": str(root), "train": "day1",
                                    "test": "day2", **CUSTOM, "yaw_unit": "deg"})
    pair = cls(config).load(SIZE, tmp_path / "cache")
    assert (len(pair.train), len(pair.test)) == (5, 3)
    assert pair.train.info["n_decoded"] == 5
    again = cls(config).load(SIZE, tmp_path / "cache")
    assert again.train.info["n_decoded"] == 0 and again.train.fingerprint == pair.train.fingerprint


def test_dataset_path_errors(tmp_path, quadrant_helpers):
    with pytest.raises(ValueError, match="dataset.root is required"):
        FolderDataset(FolderConfig())
    with pytest.raises(MissingDataError, match="dataset.root folder not found"):
        FolderDataset(FolderConfig(root=str(tmp_path / "nope")))
    root = tmp_path / "byo"
    write_session(root / "train", _rows(2), helpers=quadrant_helpers)
    with pytest.raises(MissingDataError, match=r"test.*dataset.test.*folders present.*train"):
        FolderDataset(FolderConfig(root=str(root), **CUSTOM))
    write_session(root / "test", _rows(2), helpers=quadrant_helpers)
    (root / "test" / "poses.csv").unlink()
    with pytest.raises(MissingDataError, match="poses file not found"):
        FolderDataset(FolderConfig(root=str(root), **CUSTOM))
    # Column problems surface at construction too, before any decoding.
    write_session(root / "test", _rows(2), helpers=quadrant_helpers)
    with pytest.raises(DataFormatError, match="'image'.*dataset.image_column"):
        FolderDataset(FolderConfig(root=str(root)))


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"time_unit": "min"}, "dataset.time_unit"),
        ({"yaw_unit": "grad"}, "dataset.yaw_unit"),
        ({"rotate_cw": 45}, "dataset.rotate_cw"),
        ({"every_nth": 0}, "dataset.every_nth"),
        ({"min_distance_m": -2.0}, "dataset.min_distance_m"),
        ({"on_missing_image": "warn"}, "dataset.on_missing_image"),
        ({"on_bad_image": "warn"}, "dataset.on_bad_image"),
        ({"x_column": ""}, "dataset.x_column"),
        ({"train": "a/b"}, "dataset.train"),
        ({"delimiter": ";;"}, "dataset.delimiter"),
        ({"yaw_column": ""}, "dataset.yaw_column"),
        ({"yaw_offset_deg": 400.0}, "dataset.yaw_offset_deg"),
    ],
)
def test_config_validation_names_the_key(kwargs, key):
    with pytest.raises(ValueError, match=key):
        FolderConfig(root="/data/mine", **kwargs)
