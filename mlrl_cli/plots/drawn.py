"""What a drawn figure shows, read back from its axes: what the figure functions of
mlrl_cli.plots.figures return, and the tests and the report check.

Apart from the drawing because a worker process that drew a figure sends this back to the
process that planned it, which unpickles it without importing matplotlib.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class Curves:
    """What a learning-curve figure shows, read back from its axes."""

    paths: list[Path]
    window: int
    lines: dict[str, tuple[np.ndarray, np.ndarray]]       # learner -> (trials, rate) as plotted
    bands: dict[str, tuple[np.ndarray, np.ndarray]]       # learner -> (low, high) of the band
    references: dict[str, float] = field(default_factory=dict)  # reference -> its dotted level
    caption: str = ""                                     # the title's first line
    labels: dict[str, str] = field(default_factory=dict)  # learner -> its legend entry


@dataclass
class SweepCurves:
    paths: list[Path]
    field: str
    lines: dict[str, tuple[np.ndarray, np.ndarray]]          # learner -> (values, late rate)
    intervals: dict[str, tuple[np.ndarray, np.ndarray]]      # learner -> (low, high)
    caption: str = ""
