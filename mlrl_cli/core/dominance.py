"""Dominance of the first layer, D_1 (paper, eq. 15), and which of its cells were ever updated."""
from __future__ import annotations

from typing import Callable

import numpy as np

from mlrl_cli.core.learner import Layer, components as layer_components


def _over_full_grid(q: np.ndarray, layers: list[Layer],
                    per_cell: Callable[[list[np.ndarray]], np.ndarray],
                    reduce: Callable[..., np.ndarray]) -> np.ndarray:
    """per_cell(rows) over every cell of the full grid (every component of every layer), where
    rows[k] is layer k's action values there [run, full cell, action]; then `reduce` over the
    components the first layer does not see -> [run, *first layer's bins], in its order."""
    if any(layer.tilings > 1 for layer in layers):
        raise ValueError("D_1 (eq. 15) is defined for layers of one tiling: a cell of the full "
                         "grid is then an observation's cell in every layer")
    components = layer_components(layers)
    names = list(components)
    # every cell, the last component fastest (itertools.product's order)
    grid = np.indices(tuple(components.values())).reshape(len(names), -1).T
    bin_index = {(name, components[name]): grid[:, i] for i, name in enumerate(names)}
    rows, offset = [], 0
    for layer in layers:
        rows.append(q[:, offset + layer.cell(bin_index)])
        offset += layer.n_cells
    value = per_cell(rows).reshape(q.shape[0], *components.values())
    first_axes = [names.index(c) for c in layers[0].components]
    rest = tuple(1 + i for i in range(len(names)) if i not in first_axes)
    value = reduce(value, axis=rest) if rest else value
    # remaining axes are the first layer's components in `names` order; put them in its order
    kept = sorted(first_axes)
    return np.transpose(value, [0] + [1 + kept.index(i) for i in first_axes])


def dominance(q: np.ndarray, layers: list[Layer], bias: float) -> np.ndarray:
    """D_1 for every cell of the first layer, shape [run, *first layer's bins].

    D_1 = (1 / n_rest) * sum over the bins of the components the first layer does not see of
    [argmax_a Q(o, a) = argmax_a Q_1(phi_1(o), a)], greedy ties toward the lowest action so a
    snapshot is deterministic. `q` is the learner's table [run, cell, action].
    """
    def agree(rows):
        combined = bias + layers[0].weight * rows[0]     # this order: the bytes of a snapshot
        for layer, r in zip(layers[1:], rows[1:]):
            combined = combined + layer.weight * r
        return np.argmax(combined, axis=-1) == np.argmax(rows[0], axis=-1)

    return _over_full_grid(q, layers, agree, np.mean).astype(float)


def updated(q: np.ndarray, layers: list[Layer]) -> np.ndarray:
    """Whether a first-layer cell was ever updated, shape [run, *first layer's bins]: any of its
    own action values, or of the other layers' cells that share its bins, is not 0. A table
    starts at 0 and every visit adds alpha * delta, so only visits whose every delta was exactly
    0 could leave them all at 0; D_1 = 1 of a cell that is False here means "never updated", not
    "the first layer decides"."""
    return _over_full_grid(q, layers, lambda rows: np.any(
        np.stack([np.any(r != 0.0, axis=-1) for r in rows]), axis=0), np.any)
