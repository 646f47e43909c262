"""Decoding one image file and turning it into the square upright uint8 RGB array datasets serve.

:func:`read_image` decodes TIFF (JPEG-compressed included: NCLT's Ladybug3 frames) with
``tifffile`` + ``imagecodecs`` and falls back to Pillow; JPEG/PNG/BMP go to Pillow. Whatever the
file holds (grey, RGBA, 16-bit) comes out as ``(H, W, 3)`` uint8 RGB. Any failure raises
:class:`~vpcframe.data.errors.BadImageError` naming the file. A TIFF whose strips or tiles
reach past the end of the file (a truncated download or copy) is rejected before decoding:
the JPEG decoder would otherwise fill the missing part and return an image of the right
shape with most pixels wrong.

:class:`ImageTransform` is the per-image work after decoding (rotation to upright, resize to a
square); its :meth:`~ImageTransform.cache_key` enters the image cache key.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vpcframe.data.errors import BadImageError
from vpcframe.validation import check_int

#: File suffixes (lower case) decoded with tifffile first.
TIFF_SUFFIXES = (".tif", ".tiff")
#: Suffixes the bring-your-own loader accepts by default.
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp")
#: Pillow resampling filters by the name used in configs and cache keys.
RESAMPLE_NAMES = ("bilinear", "bicubic", "lanczos", "box", "nearest")


def to_rgb_uint8(array: np.ndarray) -> np.ndarray:
    """Convert a decoded image to ``(H, W, 3)`` uint8 RGB.

    Accepts ``(H, W)`` grey, ``(H, W, 1)``, ``(H, W, 3)`` and ``(H, W, 4)`` (alpha dropped), of
    dtype uint8, uint16 (scaled by 1/257) or bool. Raises ``ValueError`` for anything else.
    """
    a = np.asarray(array)
    if a.dtype == np.bool_:
        a = a.astype(np.uint8) * 255
    elif a.dtype == np.uint16:
        a = (a.astype(np.uint32) * 255 + 32767) // 65535
        a = a.astype(np.uint8)
    elif a.dtype != np.uint8:
        raise ValueError(f"unsupported pixel type {a.dtype}")
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(f"unsupported image shape {a.shape}")
    channels = a.shape[2]
    if channels == 1:
        a = np.repeat(a, 3, axis=2)
    elif channels == 4:
        a = a[:, :, :3]
    elif channels != 3:
        raise ValueError(f"unsupported number of channels {channels}")
    return np.ascontiguousarray(a)


class TruncatedTiffError(ValueError):
    """The TIFF's image data extends beyond the end of the file."""


def check_tiff_complete(path: Path) -> None:
    """Raise :class:`TruncatedTiffError` when a strip or tile of the first page ends after
    the last byte of the file (offsets + byte counts from the IFD against the file size).
    A file whose header cannot be parsed at all is left to the decoders."""
    import tifffile

    size = Path(path).stat().st_size
    try:
        with tifffile.TiffFile(path) as tif:
            if not tif.pages:
                return
            page = tif.pages[0]
            ends = [int(o) + int(c) for o, c in zip(page.dataoffsets, page.databytecounts)]
    except Exception:  # unparsable header: the decoders report it
        return
    if ends and max(ends) > size:
        raise TruncatedTiffError(
            f"truncated TIFF: its image data ends at byte {max(ends)} but the file has {size} bytes"
        )


def _read_tifffile(path: Path) -> np.ndarray:
    import tifffile

    with tifffile.TiffFile(path) as tif:
        if not tif.pages:
            raise ValueError("TIFF holds no image")
        return tif.pages[0].asarray()


def _read_pillow(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as im:
        im.load()  # decodes fully: a truncated file fails here, not later
        if im.mode in ("I;16", "I;16B", "I;16L", "I"):
            return np.asarray(im).astype(np.uint16)
        if im.mode not in ("RGB", "L", "RGBA"):
            im = im.convert("RGB")
        return np.asarray(im)


def read_image(path: Path) -> np.ndarray:
    """Decode ``path`` into an ``(H, W, 3)`` uint8 RGB array, as stored (no rotation).

    Raises:
        BadImageError: the file is missing, corrupt, truncated or of an unsupported kind.
    """
    path = Path(path)
    is_tiff = path.suffix.lower() in TIFF_SUFFIXES
    if is_tiff:
        try:
            check_tiff_complete(path)
        except (TruncatedTiffError, OSError) as exc:
            raise BadImageError(path, str(exc)) from None
    readers = (_read_tifffile, _read_pillow) if is_tiff else (_read_pillow,)
    reasons = []
    for reader in readers:
        try:
            return to_rgb_uint8(reader(path))
        except Exception as exc:  # any decoder failure means "bad image", reported below
            reasons.append(f"{reader.__name__.lstrip('_')}: {type(exc).__name__}: {exc}")
    raise BadImageError(path, "; ".join(reasons))


@dataclass(frozen=True)
class ImageTransform:
    """What happens to a decoded image before it is cached.

    Attributes:
        image_size: side in pixels of the square output (``>= 1``).
        rotate_cw: clockwise rotation in degrees applied first to make the image upright
            (0, 90, 180 or 270; NCLT's Ladybug3 frames need 90).
        resample: Pillow filter used to resize (one of :data:`RESAMPLE_NAMES`); Pillow
            antialiases when it shrinks.

    The whole image is resized to ``image_size × image_size`` (the aspect ratio is not kept;
    NCLT's 1616×1232 frames are squeezed, not cropped).
    """

    image_size: int
    rotate_cw: int = 0
    resample: str = "bilinear"

    def __post_init__(self) -> None:
        check_int("image_size", self.image_size, 1)
        if self.rotate_cw not in (0, 90, 180, 270):
            raise ValueError(f"rotate_cw must be one of 0, 90, 180, 270, got {self.rotate_cw!r}")
        if self.resample not in RESAMPLE_NAMES:
            raise ValueError(
                f"resample must be one of {', '.join(RESAMPLE_NAMES)}, got {self.resample!r}"
            )

    def apply(self, rgb: np.ndarray) -> np.ndarray:
        """``(H, W, 3)`` uint8 → ``(image_size, image_size, 3)`` uint8, upright.

        The output is square, so resizing first and rotating the small result is the same
        image as rotating first (up to rounding of the filter's passes) and much cheaper: a
        1616×1232 frame is never copied in transposed order.
        """
        from PIL import Image

        size = int(self.image_size)
        if rgb.shape[0] != size or rgb.shape[1] != size:
            filt = getattr(Image.Resampling, self.resample.upper())
            rgb = np.asarray(Image.fromarray(np.ascontiguousarray(rgb)).resize((size, size), filt))
        if self.rotate_cw:
            rgb = np.rot90(rgb, k=-(self.rotate_cw // 90))
        return np.ascontiguousarray(rgb)

    def cache_key(self) -> dict[str, Any]:
        """JSON-able identity of the transform (part of the image cache key)."""
        return {
            "image_size": int(self.image_size),
            "rotate_cw": int(self.rotate_cw),
            "resample": self.resample,
        }


def load_transformed(path: Path, transform: ImageTransform) -> np.ndarray:
    """Decode ``path`` and apply ``transform``: ``(S, S, 3)`` uint8. Raises BadImageError."""
    rgb = read_image(path)
    try:
        return transform.apply(rgb)
    except Exception as exc:  # e.g. a pathological size Pillow refuses
        raise BadImageError(Path(path), f"cannot resize: {exc}") from exc
