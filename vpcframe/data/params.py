"""Validators specific to the dataset configs and loader functions (names, folders, the
bad-image policy); numbers and choices are checked with :mod:`vpcframe.validation`.

Each raises :class:`ValueError` naming the parameter (``dataset.root``) and what was expected.
"""

from __future__ import annotations

from typing import Any

from vpcframe.validation import check_choice, check_int, check_real

BAD_IMAGE_POLICIES = ("skip", "error")


def check_name(name: str, value: Any) -> str:
    """A non-empty string usable as one path component (no separator, not ``.``/``..``)."""
    if not isinstance(value, str) or not value or value in (".", "..") or "/" in value \
            or "\\" in value:
        raise ValueError(f"{name} must be a non-empty folder/file name without '/', got {value!r}")
    return value


def check_optional_folder(name: str, value: Any) -> str | None:
    """``None`` (not set yet: checked when the dataset is built) or a non-empty path string."""
    if value is not None and (not isinstance(value, str) or not value):
        raise ValueError(f"{name} must be a folder path, got {value!r}")
    return value


def require_root(root: str | None, dataset: str, holding: str) -> str:
    """``root`` (``dataset.root``), which ``dataset=<dataset>`` needs; ``holding`` says what the
    folder holds, for the message."""
    if not root:
        raise ValueError(f"dataset.root is required for dataset={dataset}: {holding}")
    return root



def check_image_selection(every_nth: Any, min_distance_m: Any, on_bad_image: Any) -> tuple[int, float]:
    """The selection keys every on-disk loader has: ``dataset.every_nth`` (``>= 1``),
    ``dataset.min_distance_m`` (metres, ``>= 0``) and ``dataset.on_bad_image`` (one of
    :data:`BAD_IMAGE_POLICIES`). Returns ``(every_nth, min_distance_m)`` as int and float."""
    every_nth = check_int("dataset.every_nth", every_nth, 1)
    min_distance_m = check_real("dataset.min_distance_m", min_distance_m, 0)
    check_choice("dataset.on_bad_image", on_bad_image, BAD_IMAGE_POLICIES)
    return every_nth, min_distance_m
