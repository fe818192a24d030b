"""How the guiding task's observation components map to bins (choice), for the learners'
layers and the predictor's mesh."""
from __future__ import annotations

import numpy as np

from mlrl_cli.core.learner import Layer
from mlrl_cli.core.predictor import MeshPredictor
from mlrl_cli.core.tiles import grid_bin, offset, run_key
from mlrl_cli.tasks.guiding.config import OBSERVATION, PREDICTED, PredictorConfig

NOT_DETECTED = -1.0
"""What the observation holds for a quantity the camera did not detect."""


class Binning:
    """The bins of every component, `predicted` over [-output_range, output_range] [m/s]."""

    def __init__(self, output_range: float):
        self.output_range = output_range

    def index(self, component: str, value: float, n_bins: int,
              shift: float | None = None) -> int:
        """A component's bin. neck: uniform over [-1, 1]. predicted: uniform over
        [-output_range, output_range]. Image quantities: bin 0 is 'not detected' (-1), the other
        n_bins - 1 bins split [0, 1] uniformly (one bin only: everything is bin 0). Of an offset
        tiling (`shift`, mlrl_cli/core/tiles.py), the uniform grids displaced, one bin more;
        'not detected' stays bin 0, a category that no grid displaces."""
        if component == "neck":
            return grid_bin((value + 1) / 2 * n_bins, n_bins, shift)
        if component == PREDICTED:
            output_range = self.output_range
            return grid_bin((value + output_range) / (2 * output_range) * n_bins, n_bins, shift)
        if n_bins == 1:
            return 0
        if value == NOT_DETECTED:
            return 0
        return 1 + grid_bin(value * (n_bins - 1), n_bins - 1, shift)

    def mesh_cell(self, inputs: dict[str, int], obs: np.ndarray) -> int:
        """The predictor's mesh cell of an observation: its inputs' bins, row-major (as a Layer)."""
        layer = Layer(tuple(inputs), tuple(inputs.values()), 1.0, 1.0)
        cell = 0
        for (c, n), stride in zip(inputs.items(), layer.strides):
            cell += self.index(c, float(obs[OBSERVATION.index(c)]), n) * stride
        return cell


class ObservationBins:
    """An observation's bins {run_key(feature): bin} for the features a learner's tables read
    (core/tiles.py; {component: bin} for layers of one tiling): the neck and the image
    quantities read from the observation, `predicted` the predictor's output at the
    observation's mesh cell (`pcfg`, the predictor's section)."""

    def __init__(self, features, predictor: MeshPredictor | None = None,
                 pcfg: PredictorConfig | None = None):
        for c, *_ in features:
            if c not in OBSERVATION and c != PREDICTED:
                raise ValueError(f"a layer sees {c!r}, not a component of the guiding task "
                                 f"({', '.join(OBSERVATION + (PREDICTED,))})")
            if c == PREDICTED and (predictor is None or pcfg is None):
                raise ValueError(f"a layer sees {PREDICTED!r}: a predictor is needed")
        self.binning = Binning(pcfg.output_range if pcfg else 1.0)
        self.predictor, self.inputs = predictor, pcfg.inputs if pcfg else None
        self.components = [(f[0], f[1], offset(f), run_key(f),
                            OBSERVATION.index(f[0]) if f[0] != PREDICTED else None)
                           for f in features]

    def __call__(self, obs) -> dict:
        bins = {}
        for c, n, shift, key, i in self.components:
            value = float(obs[i]) if i is not None else float(self.predictor.mean[
                self.binning.mesh_cell(self.inputs, obs)])
            bins[key] = self.binning.index(c, value, n, shift)
        return bins
