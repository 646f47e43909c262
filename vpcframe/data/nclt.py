"""The NCLT dataset plugin (``dataset=nclt``) and the session loader behind it.

One session is one date and one Ladybug3 camera (see :mod:`vpcframe.data.nclt_layout` for the
files). Loading it:

1. lists ``images/<date>/lb3/Cam<N>/<utime>.tiff`` (sorted by time) and reads the date's
   ground truth (NaN rows dropped, yaw unwrapped);
2. interpolates x, y and yaw linearly at each image time; images outside the ground-truth
   time range are dropped (``info["n_outside_gt"]``);
3. subsamples: every ``every_nth``-th image, then at least ``min_distance_m`` of travel between
   kept images (:func:`vpcframe.data.poses.subsample_indices`);
4. decodes the kept images once, rotates them 90° clockwise (upright), resizes them to
   ``image_size²`` and caches them as a read-only memmap (:mod:`vpcframe.data.image_cache`);
   undecodable files follow ``on_bad_image`` (``info["n_bad_images"]``).

Every path problem is reported before any image is decoded. :class:`NCLTDataset` goes further:
it selects both sessions (layout, ground truth, poses) and checks that they overlap
(:mod:`vpcframe.data.overlap`) before decoding an image of either.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from vpcframe.data import image_cache, nclt_layout
from vpcframe.data.errors import DataFormatError
from vpcframe.data.image_io import ImageTransform
from vpcframe.data.overlap import check_pose_overlap
from vpcframe.data.params import check_image_selection, check_name, check_optional_folder, require_root
from vpcframe.data.poses import interpolate_poses, subsample_indices
from vpcframe.data.session import build_session, cache_info
from vpcframe.plugins.contracts import Dataset, DatasetConfig
from vpcframe.types import Poses, Session, SessionPair
from vpcframe.validation import check_int

log = logging.getLogger(__name__)

@dataclass
class NCLTConfig(DatasetConfig):
    """Config of ``dataset=nclt``.

    Attributes:
        root: the NCLT folder holding ``ground_truth/`` and ``images/`` (required).
        train_date, test_date: session dates (``YYYY-MM-DD``, as in the folder names).
        camera: Ladybug3 camera 0..5 (5 faces forward; 0 looks at the sky).
        every_nth: keep every n-th image (``>= 1``).
        min_distance_m: keep an image only after this much travel (metres, ``>= 0``) since the
            last kept one.
        on_bad_image: ``"skip"`` (drop, count and warn) or ``"error"`` for undecodable files.
    """

    root: Optional[str] = None
    train_date: str = "2012-03-31"
    test_date: str = "2012-08-04"
    camera: int = 5
    every_nth: int = 1
    min_distance_m: float = 0.0
    on_bad_image: str = "skip"

    def __post_init__(self) -> None:
        check_optional_folder("dataset.root", self.root)
        check_name("dataset.train_date", self.train_date)
        check_name("dataset.test_date", self.test_date)
        check_int("dataset.camera", self.camera, 0, nclt_layout.N_CAMERAS - 1)
        _, self.min_distance_m = check_image_selection(self.every_nth, self.min_distance_m,
                                                       self.on_bad_image)


@dataclass(frozen=True)
class ImageSelection:
    """The images of one session chosen for loading, before any decoding.

    Attributes:
        paths: the selected TIFFs, in time order.
        poses: their interpolated poses (same order).
        n_found: ``<utime>.tiff`` files in the camera folder.
        n_outside_gt: files dropped for lying outside the ground-truth time range.
        n_subsampled_out: files dropped by ``every_nth`` / ``min_distance_m``.
        gt_rows_dropped_nan, gt_rows_dropped_duplicate: ground-truth rows cleaning removed.
    """

    paths: list[Path]
    poses: Poses
    n_found: int
    n_outside_gt: int
    n_subsampled_out: int
    gt_rows_dropped_nan: int
    gt_rows_dropped_duplicate: int


def select_images(
    root: Path, date: str, camera: int, every_nth: int = 1, min_distance_m: float = 0.0
) -> ImageSelection:
    """Steps 1–3 of loading (list, interpolate poses, subsample); reads no image.

    Raises:
        MissingDataError: a path of the layout is missing, or the camera folder has no image.
        DataFormatError: malformed ground truth, or no image inside its time range.
    """
    root = Path(root)
    nclt_layout.check_layout(root, date, camera)
    utime, paths = nclt_layout.list_camera_images(root, date, camera)
    gt_file = nclt_layout.groundtruth_path(root, date)
    track = nclt_layout.read_groundtruth(gt_file)
    inside, poses = interpolate_poses(track.poses, utime)
    if len(poses) == 0:
        raise DataFormatError(
            f"none of the {len(utime)} images in {nclt_layout.camera_dir(root, date, camera)} "
            f"falls inside the ground-truth time range of {gt_file} "
            f"[{track.poses.utime[0]}, {track.poses.utime[-1]}]"
        )
    paths = [p for p, ok in zip(paths, inside) if ok]
    keep = subsample_indices(poses, every_nth, min_distance_m)
    return ImageSelection(
        paths=[paths[i] for i in keep],
        poses=poses.subset(keep),
        n_found=len(utime),
        n_outside_gt=int(np.count_nonzero(~inside)),
        n_subsampled_out=len(poses) - len(keep),
        gt_rows_dropped_nan=track.n_nan,
        gt_rows_dropped_duplicate=track.n_duplicate,
    )


def load_nclt_session(
    root: Path,
    date: str,
    camera: int,
    image_size: int,
    cache_dir: Path,
    *,
    every_nth: int = 1,
    min_distance_m: float = 0.0,
    on_bad_image: str = "skip",
    selection: ImageSelection | None = None,
) -> Session:
    """Load one NCLT session (a date, a camera) as an upright, square, cached :class:`Session`.

    Args:
        root: the NCLT folder (``ground_truth/``, ``images/``).
        date: the session date, e.g. ``"2012-03-31"``.
        camera: Ladybug3 camera, 0..5.
        image_size: side of the square output images in pixels (``>= 1``).
        cache_dir: where the decoded images are cached (``<cache_dir>/images/``).
        every_nth, min_distance_m: subsampling (see :func:`~vpcframe.data.poses.subsample_indices`).
        on_bad_image: ``"skip"`` or ``"error"``.
        selection: the result of :func:`select_images` for these arguments, when the caller
            has it already (it is not recomputed).

    Returns:
        A session named ``date``: images ``(N, image_size, image_size, 3)`` uint8 (read-only
        memmap), poses at the image times, ``fingerprint`` covering the source files, the
        resize parameters and the poses, and ``info`` with the counts of what was dropped.

    Raises:
        ValueError: a parameter is out of range.
        MissingDataError: root, date folder, camera folder or ground-truth file is missing, or
            the camera folder holds no image.
        DataFormatError: the ground truth is malformed, or no image is left to load.
        BadImageError: an image cannot be decoded and ``on_bad_image == "error"``.
    """
    check_name("dataset.date", date)
    camera = check_int("dataset.camera", camera, 0, nclt_layout.N_CAMERAS - 1)
    transform = ImageTransform(check_int("image_size", image_size, 1),
                               rotate_cw=nclt_layout.STORED_ROTATION_CW)
    every_nth, min_distance_m = check_image_selection(every_nth, min_distance_m, on_bad_image)
    root = Path(root)
    sel = selection or select_images(root, date, camera, every_nth, min_distance_m)

    cached = image_cache.load_or_build(
        sel.paths, transform, cache_dir, label=f"nclt-{date}-cam{camera}",
        on_bad_image=on_bad_image,
    )
    if len(cached.kept) == 0:
        raise DataFormatError(
            f"none of the {len(sel.paths)} selected images in "
            f"{nclt_layout.camera_dir(root, date, camera)} could be decoded "
            f"(first: {cached.bad[0] if cached.bad else '?'})"
        )
    info = {
        "dataset": "nclt",
        "root": str(root),
        "date": date,
        "camera": camera,
        "n_images_found": sel.n_found,
        "n_outside_gt": sel.n_outside_gt,
        "n_subsampled_out": sel.n_subsampled_out,
        "gt_rows_dropped_nan": sel.gt_rows_dropped_nan,
        "gt_rows_dropped_duplicate": sel.gt_rows_dropped_duplicate,
        **cache_info(cached),
    }
    log.info(
        "NCLT %s Cam%d: %d images (%d found, %d outside ground truth, %d subsampled out, "
        "%d undecodable)", date, camera, info["n_images"], sel.n_found, sel.n_outside_gt,
        sel.n_subsampled_out, info["n_bad_images"],
    )
    return build_session("nclt", date, sel.poses, cached, info)


class NCLTDataset(Dataset):
    """``dataset=nclt``: train and test sessions of the NCLT dataset (see the module docs)."""

    config_class = NCLTConfig

    def __init__(self, config: NCLTConfig) -> None:
        super().__init__(config)
        require_root(config.root, "nclt", "the NCLT folder holding ground_truth/ and images/ "
                     "(e.g. dataset.root=/data/nclt)")
        for date in (config.train_date, config.test_date):
            nclt_layout.check_layout(Path(config.root), date, config.camera)

    def load(self, image_size: int, cache_dir: Path) -> SessionPair:
        """Both sessions at ``image_size²`` (see :func:`load_nclt_session`)."""
        c = self.config
        check_int("image_size", image_size, 1)
        dates = (c.train_date, c.test_date)
        # Both sessions' layout and ground truth, and their overlap, before any decoding.
        selections = [select_images(Path(c.root), date, c.camera, c.every_nth, c.min_distance_m)
                      for date in dates]
        check_pose_overlap(selections[0].poses, selections[1].poses, c.train_date, c.test_date)
        sessions = [
            load_nclt_session(
                Path(c.root), date, c.camera, image_size, Path(cache_dir),
                every_nth=c.every_nth, min_distance_m=c.min_distance_m,
                on_bad_image=c.on_bad_image, selection=sel,
            )
            for date, sel in zip(dates, selections)
        ]
        return SessionPair(train=sessions[0], test=sessions[1])
