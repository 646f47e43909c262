"""The NCLT dataset's on-disk layout: where files are, how to read them, how to write them.

::

    <root>/ground_truth/groundtruth_<date>.csv      no header; utime,x,y,z,roll,pitch,yaw
    <root>/images/<date>/lb3/Cam<N>/<utime>.tiff    N in 0..5; JPEG-compressed TIFF, stored
                                                    rotated (90° clockwise makes it upright)

Readers raise :class:`~vpcframe.data.errors.MissingDataError` / ``DataFormatError`` naming the
file or folder. The writers (:func:`write_groundtruth`, :func:`write_camera_image`) produce the
same layout from upright images, for tests and for synthetic worlds that want to exercise the
real loader.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from vpcframe.data.errors import DataFormatError, MissingDataError
from vpcframe.data.poses import CleanTrack, clean_track

#: Columns of a ground-truth file, in order.
GT_COLUMNS = ("utime", "x", "y", "z", "roll", "pitch", "yaw")
#: Ladybug3 cameras: Cam0 (sky) .. Cam5 (forward).
N_CAMERAS = 6
#: Clockwise rotation that makes a stored Ladybug3 frame upright.
STORED_ROTATION_CW = 90
_IMAGE_NAME = re.compile(r"^(\d+)\.tiff?$", re.IGNORECASE)


def groundtruth_path(root: Path, date: str) -> Path:
    """``<root>/ground_truth/groundtruth_<date>.csv``."""
    return Path(root) / "ground_truth" / f"groundtruth_{date}.csv"


def camera_dir(root: Path, date: str, camera: int) -> Path:
    """``<root>/images/<date>/lb3/Cam<camera>``."""
    return Path(root) / "images" / date / "lb3" / f"Cam{camera}"


def _listing(folder: Path, pattern: str) -> str:
    found = sorted(p.name for p in folder.glob(pattern)) if folder.is_dir() else []
    return ", ".join(found) if found else "(none)"


def check_layout(root: Path, date: str, camera: int) -> None:
    """Check that one session's ground-truth file and image folder exist (no file is read).

    Raises:
        MissingDataError: naming the first missing path and what is there instead.
    """
    root = Path(root)
    if not root.is_dir():
        raise MissingDataError(f"NCLT root folder not found: {root} (set dataset.root)")
    date_dir = root / "images" / date
    if not date_dir.is_dir():
        raise MissingDataError(
            f"NCLT images of date {date!r} not found: {date_dir} is missing; "
            f"dates present under {root / 'images'}: {_listing(root / 'images', '*')}"
        )
    gt = groundtruth_path(root, date)
    if not gt.is_file():
        raise MissingDataError(
            f"NCLT ground truth of date {date!r} not found: {gt} is missing; "
            f"files present: {_listing(root / 'ground_truth', 'groundtruth_*.csv')}"
        )
    cam = camera_dir(root, date, camera)
    if not cam.is_dir():
        raise MissingDataError(
            f"NCLT camera folder not found: {cam}; "
            f"cameras present: {_listing(date_dir / 'lb3', 'Cam*')}"
        )


def list_camera_images(root: Path, date: str, camera: int) -> tuple[np.ndarray, list[Path]]:
    """The ``<utime>.tiff`` files of one camera, sorted by time.

    Other files in the folder are ignored.

    Returns:
        ``(utime, paths)``: ``(N,)`` int64 microseconds and the N paths, same order.

    Raises:
        MissingDataError: the folder is missing or holds no ``<utime>.tiff`` file.
    """
    folder = camera_dir(root, date, camera)
    if not folder.is_dir():
        raise MissingDataError(f"NCLT camera folder not found: {folder}")
    found: list[tuple[int, str]] = []
    with os.scandir(folder) as entries:
        for entry in entries:
            m = _IMAGE_NAME.match(entry.name)
            if m and entry.is_file():
                found.append((int(m.group(1)), entry.name))
    if not found:
        raise MissingDataError(f"no NCLT images (<utime>.tiff files) in {folder}")
    found.sort()
    utime = np.array([t for t, _ in found], dtype=np.int64)
    return utime, [folder / name for _, name in found]


def read_groundtruth(path: Path) -> CleanTrack:
    """Read a ground-truth CSV into a cleaned track (NaN rows dropped, sorted, yaw unwrapped).

    Raises:
        MissingDataError: the file does not exist.
        DataFormatError: the file is empty, has a column count other than 7, holds a
            non-numeric value, or has no row with finite utime, x, y and yaw.
    """
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise MissingDataError(f"NCLT ground-truth file not found: {path}")
    try:
        table = pd.read_csv(path, header=None, dtype=np.float64, skip_blank_lines=True)
    except pd.errors.EmptyDataError:
        raise DataFormatError(f"NCLT ground-truth file {path} is empty") from None
    except (pd.errors.ParserError, ValueError) as exc:
        raise DataFormatError(
            f"NCLT ground-truth file {path} is not a headerless numeric CSV with "
            f"{len(GT_COLUMNS)} columns ({','.join(GT_COLUMNS)}): {exc}"
        ) from None
    if table.shape[1] != len(GT_COLUMNS):
        raise DataFormatError(
            f"NCLT ground-truth file {path} has {table.shape[1]} columns, expected "
            f"{len(GT_COLUMNS)} ({','.join(GT_COLUMNS)})"
        )
    cols = table.to_numpy()
    track = clean_track(cols[:, 0], cols[:, 1], cols[:, 2], cols[:, 6])
    if len(track.poses) == 0:
        raise DataFormatError(
            f"NCLT ground-truth file {path} has no row with finite utime, x, y and yaw "
            f"({len(table)} rows read)"
        )
    return track


def write_groundtruth(root: Path, date: str, rows: np.ndarray) -> Path:
    """Write ``rows`` (``(R, 7)``: utime, x, y, z, roll, pitch, yaw; NaN allowed) as the
    date's ground-truth CSV, in the NCLT format (no header). Returns the file's path."""
    rows = np.asarray(rows, dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] != len(GT_COLUMNS):
        raise ValueError(f"rows must have shape (R, {len(GT_COLUMNS)}), got {rows.shape}")
    path = groundtruth_path(root, date)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        for row in rows:
            fields = ["NaN" if not np.isfinite(row[0]) else str(int(row[0]))]
            fields += [repr(float(v)) if np.isfinite(v) else "NaN" for v in row[1:]]
            f.write(",".join(fields) + "\n")
    return path


def write_camera_image(
    root: Path, date: str, camera: int, utime: int, upright: np.ndarray, quality: int = 90
) -> Path:
    """Store the upright ``(H, W, 3)`` uint8 image as NCLT does: rotated 90° counter-clockwise
    (so that the loader's 90° clockwise turn restores it), JPEG-compressed TIFF at
    ``images/<date>/lb3/Cam<camera>/<utime>.tiff``. Returns the file's path."""
    import tifffile

    upright = np.asarray(upright)
    if upright.ndim != 3 or upright.shape[2] != 3 or upright.dtype != np.uint8:
        raise ValueError(f"upright must be (H, W, 3) uint8, got {upright.shape} {upright.dtype}")
    folder = camera_dir(root, date, camera)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{int(utime)}.tiff"
    stored = np.ascontiguousarray(np.rot90(upright, k=STORED_ROTATION_CW // 90))
    tifffile.imwrite(
        path, stored, photometric="rgb", compression="jpeg",
        compressionargs={"level": int(quality)},
    )
    return path
