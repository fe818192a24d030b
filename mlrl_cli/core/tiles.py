"""Offset tilings of a layer (Sutton & Barto, 2nd ed., section 9.5.4): the binnings its tables read.

A layer of one tiling bins each of its components into `bins` uniform bins, 0 ... bins - 1, of
the interval its task kind bins that component over. A layer of T > 1 tilings has T grids of
the same tile width (the interval over `bins`), tiling t displaced along its i-th component
(i = 0, 1, ... in the layer's order) by

    d(t, i) = ((2 i + 1) t mod T) / T  tile widths            (the book's displacements 1, 3, 5, ...
                                                               units of a tile width over T)

so that tile = floor(bins (value - low) / (high - low) + d(t, i)), clamped to 0 ... bins: a
displaced grid needs one tile more to cover the interval (bins + 1 tiles a component, tiling 0
using the extra one only at and beyond the interval's upper end). The book's displacements
t (2 i + 1) grow past a tile width; a whole tile's shift relabels a tiling's tiles without
moving them, so only their fraction of a tile (the mod T) counts.

A *feature* is one binning of one component, as the tasks bin it: `(component, bins)` for a
layer of one tiling (the bins of today's layers), `(component, bins, d)` for an offset tiling.
A batch's bins are {feature: [run]}; one run's (SingleMLRL) {run_key(feature): bin}, which is
the component's name for a layer of one tiling (a component has one binning per learner).
"""
from __future__ import annotations

import math

import numpy as np

Feature = tuple
"""(component, bins) or (component, bins, displacement): see the module."""


def displacement(tiling: int, dimension: int, tilings: int) -> float:
    """d(t, i) of the module docstring [tile widths, in [0, 1)]."""
    return ((2 * dimension + 1) * tiling % tilings) / tilings


def tiling_features(components: tuple[str, ...], bins: tuple[int, ...], tilings: int,
                    tiling: int) -> tuple[Feature, ...]:
    """The features one tiling of a layer reads, in the layer's order of components."""
    if tilings == 1:
        return tuple(zip(components, bins))
    return tuple((name, n, displacement(tiling, i, tilings))
                 for i, (name, n) in enumerate(zip(components, bins)))


def offset(feature: Feature) -> float | None:
    """The feature's displacement d, or None for the bins of a layer of one tiling."""
    return feature[2] if len(feature) == 3 else None


def tiles(feature: Feature) -> int:
    """How many indices the feature takes: its bins, one more for an offset tiling."""
    return feature[1] if len(feature) == 2 else feature[1] + 1


def run_key(feature: Feature):
    """The feature's key in one run's bins (SingleMLRL.cells): see the module."""
    return feature[0] if len(feature) == 2 else feature


def grid_index(scaled: np.ndarray, n_bins: int, shift: float | None = None) -> np.ndarray:
    """Bins [run] of values already scaled to bins (bins (value - low) / (high - low)): floor,
    clamped to 0 ... n_bins - 1; of an offset tiling (`shift` = d), floor(scaled + d) clamped
    to 0 ... n_bins (`shift` an array: each displacement, broadcast against `scaled`)."""
    if shift is None:
        return np.clip(np.floor(scaled), 0, n_bins - 1).astype(np.int64)
    return np.clip(np.floor(scaled + shift), 0, n_bins).astype(np.int64)


def grid_bin(scaled: float, n_bins: int, shift: float | None = None) -> int:
    """grid_index of one value, in Python floats (a task deciding one run at a time)."""
    if shift is None:
        return min(max(math.floor(scaled), 0), n_bins - 1)
    return min(max(math.floor(scaled + shift), 0), n_bins)
