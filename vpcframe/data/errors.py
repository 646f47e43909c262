"""Errors raised by the dataset loaders.

They subclass the built-in exception a caller would expect (``FileNotFoundError`` for a missing
path, ``ValueError`` for bad content), so ``except ValueError`` keeps working, while
``except DataError`` catches every loader problem at once.
"""

from __future__ import annotations

from pathlib import Path


class DataError(Exception):
    """Base of every error raised while reading a dataset from disk."""


class MissingDataError(DataError, FileNotFoundError):
    """A file or folder the loader needs is absent (the message names it)."""


class DataFormatError(DataError, ValueError):
    """A file exists but its content is not what the layout says (the message names it)."""


class BadImageError(DataFormatError):
    """An image file could not be decoded (corrupt, truncated, unsupported).

    Attributes:
        path: the offending file.
    """

    def __init__(self, path: Path, reason: str) -> None:
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"cannot decode image {self.path}: {reason}")
