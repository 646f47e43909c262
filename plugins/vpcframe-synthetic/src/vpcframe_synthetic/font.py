"""The letters on the synthetic buildings' signs: Pillow's default bitmap font
(``ImageFont.load_default_imagefont``, shipped inside Pillow: nothing is downloaded, and a
bitmap font draws the same pixels on every machine), rasterised once into a glyph table."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw, ImageFont

#: The characters the signs use, in glyph-index order (other characters are drawn as a space).
CHARSET = "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789 "


def _glyph_table() -> np.ndarray:
    """``(len(CHARSET), rows, cols)`` bool ink of each character, cropped to the box that holds
    the ink of all of them (so letters fill their cell)."""
    font = ImageFont.load_default_imagefont()
    width = max(int(font.getbbox(ch)[2]) for ch in CHARSET)
    height = max(int(font.getbbox(ch)[3]) for ch in CHARSET)
    cells = []
    for ch in CHARSET:
        image = Image.new("1", (width, height), 0)
        ImageDraw.Draw(image).text((0, 0), ch, fill=1, font=font)
        cells.append(np.array(image, dtype=bool))
    table = np.stack(cells)
    rows = np.flatnonzero(table.any(axis=(0, 2)))
    cols = np.flatnonzero(table.any(axis=(0, 1)))
    return table[:, rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]


#: ``(len(CHARSET), GLYPH_ROWS, GLYPH_COLS)`` bool: ``GLYPHS[i, row, col]`` is an ink pixel of
#: ``CHARSET[i]`` (row 0 at the top).
GLYPHS = _glyph_table()
GLYPH_ROWS, GLYPH_COLS = GLYPHS.shape[1:]


def encode(text: str) -> np.ndarray:
    """Glyph indices ``(len(text),)`` int of ``text`` (upper-cased; other characters → space)."""
    space = CHARSET.index(" ")
    return np.array([CHARSET.index(c) if c in CHARSET else space for c in text.upper()], int)
