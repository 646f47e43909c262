"""Bring-your-own data (``dataset=folder``): a folder of images plus a CSV of poses per session.

::

    <root>/<train>/poses.csv          one row per image: file name, time, x, y, yaw (optional)
    <root>/<train>/<any image names>  jpg / png / tiff / bmp, any sub-folders the CSV names
    <root>/<test>/...                 the same for the test session

Column names, units (time ``s|ms|us|ns``, yaw ``deg|rad``), the CSV name and delimiter, and
an optional clockwise rotation to make images upright are config keys; image files are used
as they are named. Rows are sorted by time (ties keep the CSV order); rows whose time, x, y or
yaw is empty or non-numeric are dropped and counted (``info["n_invalid_poses"]``); without a
yaw column the heading is derived from the direction of travel. An image
named in the CSV but absent raises (``on_missing_image=error``) or is dropped and counted
(``skip``); undecodable images follow ``on_bad_image``. Decoded images go through the same
image cache as NCLT.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from vpcframe.data import image_cache
from vpcframe.data.errors import DataFormatError, MissingDataError
from vpcframe.data.image_io import ImageTransform
from vpcframe.data.overlap import check_pose_overlap
from vpcframe.data.params import check_image_selection, check_name, check_optional_folder, require_root
from vpcframe.data.poses import heading_from_track, subsample_indices
from vpcframe.data.session import MAX_LISTED, build_session, cache_info
from vpcframe.plugins.contracts import Dataset, DatasetConfig
from vpcframe.types import Poses, Session, SessionPair
from vpcframe.validation import check_choice, check_int, check_real

log = logging.getLogger(__name__)

#: Microseconds per unit of the time column.
TIME_UNITS = {"s": 1_000_000, "ms": 1_000, "us": 1, "ns": 1e-3}
YAW_UNITS = ("rad", "deg")
MISSING_IMAGE_POLICIES = ("error", "skip")


@dataclass
class FolderConfig(DatasetConfig):
    """Config of ``dataset=folder``.

    Attributes:
        root: folder holding one sub-folder per session (required).
        train, test: names of the training and test session sub-folders.
        poses_file: name of the CSV inside each session folder (with a header row).
        delimiter: the CSV's field separator.
        image_column: column with each image's file name, relative to the session folder
            (absolute paths are used as they are).
        time_column: column with the timestamp; ``None`` means "the rows are in time order"
            and gives row ``i`` the time ``i`` seconds.
        x_column, y_column: position columns in metres (x north, y east, or any planar frame).
        yaw_column: heading column; ``None`` derives the heading from the direction of
            travel (:func:`~vpcframe.data.poses.heading_from_track`), for logs without one.
        yaw_offset_deg: added to every heading (read or derived): the camera's mounting
            angle relative to the heading column / the direction of travel (e.g. 90 for a
            camera looking left).
        time_unit: unit of ``time_column``: ``s``, ``ms``, ``us`` or ``ns``.
        yaw_unit: unit of ``yaw_column``: ``rad`` or ``deg``.
        rotate_cw: clockwise rotation (0, 90, 180, 270 degrees) that makes the images upright.
        every_nth, min_distance_m: subsampling, as for NCLT.
        on_missing_image: ``"error"`` or ``"skip"`` for images named in the CSV but absent.
        on_bad_image: ``"skip"`` or ``"error"`` for images that cannot be decoded.
    """

    root: Optional[str] = None
    train: str = "train"
    test: str = "test"
    poses_file: str = "poses.csv"
    delimiter: str = ","
    image_column: str = "image"
    time_column: Optional[str] = "timestamp"
    x_column: str = "x"
    y_column: str = "y"
    yaw_column: Optional[str] = "yaw"
    yaw_offset_deg: float = 0.0
    time_unit: str = "s"
    yaw_unit: str = "rad"
    rotate_cw: int = 0
    every_nth: int = 1
    min_distance_m: float = 0.0
    on_missing_image: str = "error"
    on_bad_image: str = "skip"

    def __post_init__(self) -> None:
        check_optional_folder("dataset.root", self.root)
        check_name("dataset.train", self.train)
        check_name("dataset.test", self.test)
        if not isinstance(self.poses_file, str) or not self.poses_file:
            raise ValueError(f"dataset.poses_file must be a file name, got {self.poses_file!r}")
        if not isinstance(self.delimiter, str) or len(self.delimiter) != 1:
            raise ValueError(f"dataset.delimiter must be one character, got {self.delimiter!r}")
        for key in ("image_column", "x_column", "y_column"):
            value = getattr(self, key)
            if not isinstance(value, str) or not value:
                raise ValueError(f"dataset.{key} must be a column name, got {value!r}")
        for key in ("time_column", "yaw_column"):
            value = getattr(self, key)
            if value is not None and (not isinstance(value, str) or not value):
                raise ValueError(f"dataset.{key} must be a column name or null, got {value!r}")
        self.yaw_offset_deg = check_real("dataset.yaw_offset_deg", self.yaw_offset_deg,
                                         -360.0, 360.0)
        check_choice("dataset.time_unit", self.time_unit, tuple(TIME_UNITS))
        check_choice("dataset.yaw_unit", self.yaw_unit, YAW_UNITS)
        if self.rotate_cw not in (0, 90, 180, 270) or isinstance(self.rotate_cw, bool):
            raise ValueError(
                f"dataset.rotate_cw must be 0, 90, 180 or 270, got {self.rotate_cw!r}"
            )
        _, self.min_distance_m = check_image_selection(self.every_nth, self.min_distance_m,
                                                       self.on_bad_image)
        check_choice("dataset.on_missing_image", self.on_missing_image, MISSING_IMAGE_POLICIES)

    def columns(self) -> dict[str, str]:
        """The CSV columns to read, keyed by the config key that names them."""
        cols = {"image_column": self.image_column, "x_column": self.x_column,
                "y_column": self.y_column}
        for key in ("time_column", "yaw_column"):
            if getattr(self, key) is not None:
                cols[key] = getattr(self, key)
        return cols


def check_folder_session(folder: Path, config: FolderConfig) -> Path:
    """Check that ``folder`` and its poses CSV exist and that the CSV has every configured
    column (only the header is read). Returns the CSV's path.

    Raises:
        MissingDataError: the folder or the CSV is missing.
        DataFormatError: the CSV is empty or lacks a column (the message names it, its config
            key, and lists the header found).
    """
    import pandas as pd

    folder = Path(folder)
    if not folder.is_dir():
        raise MissingDataError(f"session folder not found: {folder}")
    csv = folder / config.poses_file
    if not csv.is_file():
        raise MissingDataError(
            f"poses file not found: {csv} (dataset.poses_file={config.poses_file!r})"
        )
    try:
        header = list(pd.read_csv(csv, nrows=0, sep=config.delimiter).columns)
    except pd.errors.EmptyDataError:
        raise DataFormatError(f"poses file {csv} is empty (a header row is expected)") from None
    missing = [(key, col) for key, col in config.columns().items() if col not in header]
    if missing:
        what = "; ".join(f"no column {col!r} (dataset.{key})" for key, col in missing)
        raise DataFormatError(
            f"poses file {csv}: {what}; header found: {', '.join(map(str, header)) or '(empty)'}"
        )
    return csv


def _to_utime(values: "np.ndarray", unit: str) -> np.ndarray:
    """Time column values (numeric, finite) → int64 microseconds (rounded to nearest)."""
    if np.issubdtype(values.dtype, np.integer):
        v = values.astype(np.int64)
        if unit == "ns":
            return (v + 500) // 1000
        return v * int(TIME_UNITS[unit])
    return np.rint(values.astype(np.float64) * TIME_UNITS[unit]).astype(np.int64)


@dataclass(frozen=True)
class _PoseTable:
    paths: list[Path]
    poses: Poses
    n_invalid: int
    was_sorted: bool


def read_pose_table(csv: Path, folder: Path, config: FolderConfig) -> _PoseTable:
    """Read the poses CSV: image paths (resolved against ``folder``) and time-sorted poses."""
    import pandas as pd

    table = pd.read_csv(csv, sep=config.delimiter, dtype={config.image_column: str},
                        keep_default_na=True)
    names = table[config.image_column]
    numeric = {key: pd.to_numeric(table[col], errors="coerce")
               for key, col in config.columns().items() if key != "image_column"}
    valid = names.notna() & (names.astype(str).str.strip() != "")
    for series in numeric.values():
        valid &= series.notna() & np.isfinite(series.astype(np.float64))
    n_invalid = int((~valid).sum())
    if n_invalid:
        first = int(np.flatnonzero(~valid.to_numpy())[0]) + 2  # 1-based, after the header
        log.warning("%s: dropping %d rows with an empty or non-numeric image/time/x/y/yaw "
                    "(first at line %d)", csv, n_invalid, first)
    keep = valid.to_numpy()
    if not keep.any():
        raise DataFormatError(
            f"poses file {csv} has no row with an image name and numeric time/x/y/yaw"
        )
    if config.time_column is None:
        utime = np.flatnonzero(keep).astype(np.int64) * 1_000_000
    else:
        utime = _to_utime(numeric["time_column"].to_numpy()[keep], config.time_unit)
    xy = np.column_stack([numeric["x_column"].to_numpy(np.float64)[keep],
                          numeric["y_column"].to_numpy(np.float64)[keep]])
    order = np.argsort(utime, kind="stable")
    was_sorted = bool(np.all(order == np.arange(len(order))))
    utime, xy = utime[order], xy[order]
    if config.yaw_column is None:
        try:
            yaw = heading_from_track(xy)
        except ValueError as err:
            raise DataFormatError(f"poses file {csv}: dataset.yaw_column=null needs a moving "
                                  f"track to derive headings from: {err}") from None
    else:
        yaw = numeric["yaw_column"].to_numpy(np.float64)[keep][order]
        if config.yaw_unit == "deg":
            yaw = np.radians(yaw)
    if config.yaw_offset_deg:
        yaw = yaw + np.radians(config.yaw_offset_deg)
    rel = names.to_numpy()[keep][order]
    paths = [folder / str(name).strip() for name in rel]  # an absolute name stays absolute
    return _PoseTable(paths, Poses(utime, xy, yaw), n_invalid, was_sorted)


@dataclass(frozen=True)
class FolderSelection:
    """One session's images chosen for loading, before any decoding (see
    :func:`select_folder_images`)."""

    csv: Path
    table: _PoseTable
    missing: list[Path]
    n_listed: int
    paths: list[Path]
    poses: Poses


def select_folder_images(folder: Path, config: FolderConfig) -> FolderSelection:
    """Read the CSV, drop absent images, subsample; decodes no image (raises like
    :func:`load_folder_session`)."""
    folder = Path(folder)
    csv = check_folder_session(folder, config)
    table = read_pose_table(csv, folder, config)

    exists = np.array([p.is_file() for p in table.paths], dtype=bool)
    missing = [p for p, ok in zip(table.paths, exists) if not ok]
    if missing and config.on_missing_image == "error":
        raise MissingDataError(
            f"{len(missing)} image(s) named in {csv} not found, first: {missing[0]} "
            f"(set dataset.on_missing_image=skip to drop them)"
        )
    if missing:
        log.warning("%s: skipping %d images named in the CSV but absent (first: %s)",
                    csv, len(missing), missing[0])
    poses = table.poses.subset(np.flatnonzero(exists))
    paths = [p for p, ok in zip(table.paths, exists) if ok]
    if not paths:
        raise DataFormatError(f"none of the images named in {csv} exists")
    keep = subsample_indices(poses, config.every_nth, config.min_distance_m)
    return FolderSelection(csv, table, missing, len(exists), [paths[i] for i in keep],
                           poses.subset(keep))


def load_folder_session(
    folder: Path, config: FolderConfig, image_size: int, cache_dir: Path,
    selection: FolderSelection | None = None,
) -> Session:
    """Load one bring-your-own session from ``folder`` with the CSV and policies of ``config``
    (its ``root``/``train``/``test`` are not used here).

    Returns:
        A session named after the folder: images ``(N, image_size, image_size, 3)`` uint8
        (read-only memmap), time-sorted poses, a fingerprint of the files, transform and poses,
        and ``info`` with the counts of dropped rows/images.

    Raises:
        MissingDataError: missing folder, CSV, or (``on_missing_image=error``) image.
        DataFormatError: a missing column, no usable row, or no decodable image.
        BadImageError: an undecodable image with ``on_bad_image=error``.
    """
    size = check_int("image_size", image_size, 1)
    transform = ImageTransform(size, rotate_cw=config.rotate_cw)
    folder = Path(folder)
    sel = selection or select_folder_images(folder, config)
    csv, table, missing, poses, paths = sel.csv, sel.table, sel.missing, sel.poses, sel.paths

    cached = image_cache.load_or_build(
        paths, transform, cache_dir, label=f"folder-{folder.name}",
        on_bad_image=config.on_bad_image,
    )
    if len(cached.kept) == 0:
        raise DataFormatError(f"none of the {len(paths)} images named in {csv} could be decoded")
    info = {
        "dataset": "folder",
        "folder": str(folder),
        "n_rows": len(table.paths) + table.n_invalid,
        "n_invalid_poses": table.n_invalid,
        "rows_were_sorted": table.was_sorted,
        "n_missing_images": len(missing),
        "missing_images": [str(p.name) for p in missing[:MAX_LISTED]],
        "n_subsampled_out": sel.n_listed - len(missing) - len(paths),
        **cache_info(cached),
    }
    return build_session("folder", folder.name, poses, cached, info)


class FolderDataset(Dataset):
    """``dataset=folder``: your own train and test sessions (see the module docs)."""

    config_class = FolderConfig

    def __init__(self, config: FolderConfig) -> None:
        super().__init__(config)
        root = Path(require_root(config.root, "folder", f"the folder holding the {config.train!r} "
                                 f"and {config.test!r} session folders"))
        if not root.is_dir():
            raise MissingDataError(f"dataset.root folder not found: {root}")
        for key in ("train", "test"):
            folder = root / getattr(config, key)
            if not folder.is_dir():
                present = sorted(p.name for p in root.iterdir() if p.is_dir())
                raise MissingDataError(
                    f"session folder not found: {folder} (dataset.{key}); "
                    f"folders present in {root}: {', '.join(present) or '(none)'}"
                )
            check_folder_session(folder, config)

    def load(self, image_size: int, cache_dir: Path) -> SessionPair:
        """Both sessions at ``image_size²`` (see :func:`load_folder_session`)."""
        root, c = Path(self.config.root), self.config
        # Both sessions' CSVs and images listed, and their overlap checked, before decoding.
        selections = [select_folder_images(root / name, c) for name in (c.train, c.test)]
        check_pose_overlap(selections[0].poses, selections[1].poses, c.train, c.test)
        train, test = (load_folder_session(root / name, c, image_size, cache_dir, selection=sel)
                       for name, sel in zip((c.train, c.test), selections))
        return SessionPair(train=train, test=test)
