"""What a screenshot of the 3D view shows, in numbers: a blank or failed render is one
colour (or the grid alone, in greys); the cell adds large areas that differ from the
background and several distinct colours (the table, the red keep-out volume, the orange
joints, the coloured axes)."""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np
from PIL import Image

# A pixel is "different" when a channel is this far from the background colour.
DIFFERENT = 30
# A pixel has a hue when its channels spread this much (greys: grid lines, labels, text).
CHROMA = 25
STEP = 32  # colours are told apart in steps of this much per channel
COLOUR_SHARE = 0.0005  # of the region's pixels, for a colour to count as present


@dataclass(frozen=True)
class PictureStats:
    pixels: int
    background: tuple[int, int, int]
    different_share: float  # pixels unlike the background
    coloured_share: float  # pixels with a clear hue
    colours: int  # distinct colours with a hue, each on at least COLOUR_SHARE of the pixels

    def __str__(self) -> str:
        return (f"{self.pixels} px, background {self.background}, {self.different_share:.1%} unlike it, "
                f"{self.coloured_share:.1%} coloured, {self.colours} colours")  # fmt: skip


def rgb(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def region(image: np.ndarray, left: float, top: float, right: float, bottom: float) -> np.ndarray:
    """The part of `image` between these fractions of its width and height."""
    h, w = image.shape[:2]
    return image[int(top * h) : int(bottom * h), int(left * w) : int(right * w)]


def picture_stats(image: np.ndarray) -> PictureStats:
    flat = image.reshape(-1, 3)
    colours, counts = np.unique(flat, axis=0, return_counts=True)
    background = colours[np.argmax(counts)]
    different = np.abs(flat - background).max(axis=1) > DIFFERENT
    spread = flat.max(axis=1) - flat.min(axis=1)
    coloured = flat[spread > CHROMA]
    colours = 0
    if len(coloured):
        _, counts = np.unique(coloured // STEP, axis=0, return_counts=True)
        colours = int((counts >= COLOUR_SHARE * len(flat)).sum())
    return PictureStats(len(flat), tuple(int(c) for c in background), float(different.mean()),
                        len(coloured) / len(flat), colours)  # fmt: skip


def shows_the_cell(stats: PictureStats) -> bool:
    """Enough drawn and enough colours that it cannot be a blank view or the grid alone."""
    return stats.different_share >= 0.05 and stats.coloured_share >= 0.005 and stats.colours >= 4
