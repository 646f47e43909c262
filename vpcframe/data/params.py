"""Validators specific to the dataset configs and loader functions (names, folders, the
bad-image policy); numbers and choices are checked with :mod:`vpcframe.validation`.

Each raises :class:`ValueError` naming the parameter (``dataset.root``) and what was expected.
"""

from __future__ import annotations

from typing import Any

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
