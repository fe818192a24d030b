"""Dominance of the first layer, D_1 (paper, eq. 15)."""
from __future__ import annotations

import itertools

import numpy as np

from mlrl_cli.core.learner import Layer, components as layer_components


def dominance(q: np.ndarray, layers: list[Layer], bias: float) -> np.ndarray:
    """D_1 for every cell of the first layer, shape [run, *first layer's bins].

    D_1 = (1 / n_rest) * sum over the bins of the components the first layer does not see of
    [argmax_a Q(o, a) = argmax_a Q_1(phi_1(o), a)], greedy ties toward the lowest action so a
    snapshot is deterministic. `q` is the learner's table [run, cell, action].
    """
    components = layer_components(layers)
    names = list(components)
    grid = np.array(list(itertools.product(*(range(n) for n in components.values()))))
    bin_index = {(name, components[name]): grid[:, i] for i, name in enumerate(names)}

    offset, combined, first = 0, None, None
    for k, layer in enumerate(layers):
        rows = q[:, offset + layer.cell(bin_index)]  # [run, full cell, action]
        term = layer.weight * rows
        combined = bias + term if combined is None else combined + term
        if k == 0:
            first = rows
        offset += layer.n_cells
    agree = np.argmax(combined, axis=-1) == np.argmax(first, axis=-1)  # [run, full cell]
    agree = agree.reshape(q.shape[0], *components.values())
    first_axes = [names.index(c) for c in layers[0].components]
    rest = tuple(1 + i for i in range(len(names)) if i not in first_axes)
    d1 = agree.mean(axis=rest) if rest else agree.astype(float)
    # remaining axes are the first layer's components in `names` order; put them in its order
    kept = sorted(first_axes)
    return np.transpose(d1, [0] + [1 + kept.index(i) for i in first_axes])
