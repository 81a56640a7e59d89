"""What a test can say about a written figure beyond its file size: it is a PNG of a
plausible size whose pixels are not one blank background (a figure that drew nothing, or
only its frame, fails)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def assert_drawn_png(path, min_width: int = 600, min_height: int = 400,
                     min_ink: float = 0.01, min_colours: int = 3) -> np.ndarray:
    """The image of ``path``: at least min_width x min_height pixels, at least ``min_ink``
    of them differing from the most common (background) colour, and at least
    ``min_colours`` distinct colours.  Returns the RGB(A) array."""
    import matplotlib.image as mpimg
    path = Path(path)
    assert path.suffix == ".png" and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    img = mpimg.imread(path)
    h, w = img.shape[:2]
    assert w >= min_width and h >= min_height, f"{path}: {w} x {h} pixels"
    pixels = np.round(img.reshape(h * w, -1)[:, :3] * 255).astype(np.uint8)
    colours, counts = np.unique(pixels, axis=0, return_counts=True)
    ink = 1.0 - counts.max() / counts.sum()
    assert ink >= min_ink, f"{path}: only {ink:.1%} of the pixels differ from the background"
    assert len(colours) >= min_colours, f"{path}: {len(colours)} colours"
    return img
