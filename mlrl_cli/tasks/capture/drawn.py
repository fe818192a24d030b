"""What Fig. 7 and "D_1 against trials" show, read back from their axes: what those figure
functions (tasks/capture/figures.py) return, and the claims and the report read.

Apart from the drawing because a worker process that drew a figure sends this back to the
process that planned it, which unpickles it without importing matplotlib.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class DominanceImage:
    paths: list[Path]
    images: dict[int, np.ma.MaskedArray]     # snapshot -> D_1 [n_x, n_y] as drawn, masked outside
    means: dict[int, float]                  # snapshot -> mean over cells inside, then seeds
    caption: str = ""


@dataclass
class RegionCurves:
    """What "D_1 against trials" shows: per region, the mean over seeds and its band."""

    paths: list[Path]
    trials: np.ndarray
    means: dict[str, np.ndarray]                        # region -> [snapshot]
    bands: dict[str, tuple[np.ndarray, np.ndarray]]     # region -> (low, high) [snapshot]
    caption: str = ""
