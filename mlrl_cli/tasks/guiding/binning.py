"""How the guiding task's observation components map to bins (choice), for the learners'
layers and the predictor's mesh."""
from __future__ import annotations

import math

import numpy as np

from mlrl_cli.core.learner import Layer
from mlrl_cli.core.predictor import MeshPredictor
from mlrl_cli.tasks.guiding.config import OBSERVATION, PREDICTED, PredictorConfig

NOT_DETECTED = -1.0
"""What the observation holds for a quantity the camera did not detect."""


class Binning:
    """The bins of every component, `predicted` over [-output_range, output_range] [m/s]."""

    def __init__(self, output_range: float):
        self.output_range = output_range

    def index(self, component: str, value: float, n_bins: int) -> int:
        """A component's bin. neck: uniform over [-1, 1]. predicted: uniform over
        [-output_range, output_range]. Image quantities: bin 0 is 'not detected' (-1), the other
        n_bins - 1 bins split [0, 1] uniformly (one bin only: everything is bin 0)."""
        if component == "neck":
            raw = math.floor((value + 1) / 2 * n_bins)
            return min(max(raw, 0), n_bins - 1)
        if component == PREDICTED:
            output_range = self.output_range
            raw = math.floor((value + output_range) / (2 * output_range) * n_bins)
            return min(max(raw, 0), n_bins - 1)
        if n_bins == 1:
            return 0
        if value == NOT_DETECTED:
            return 0
        raw = math.floor(value * (n_bins - 1))
        return 1 + min(max(raw, 0), n_bins - 2)

    def mesh_cell(self, inputs: dict[str, int], obs: np.ndarray) -> int:
        """The predictor's mesh cell of an observation: its inputs' bins, row-major (as a Layer)."""
        layer = Layer(tuple(inputs), tuple(inputs.values()), 1.0, 1.0)
        cell = 0
        for (c, n), stride in zip(inputs.items(), layer.strides):
            cell += self.index(c, float(obs[OBSERVATION.index(c)]), n) * stride
        return cell


class ObservationBins:
    """An observation's bins {component: bin} for the (component, bins) a learner's layers
    see: the neck and the image quantities read from the observation, `predicted` the
    predictor's output at the observation's mesh cell (`pcfg`, the predictor's section)."""

    def __init__(self, features, predictor: MeshPredictor | None = None,
                 pcfg: PredictorConfig | None = None):
        for c, _ in features:
            if c not in OBSERVATION and c != PREDICTED:
                raise ValueError(f"a layer sees {c!r}, not a component of the guiding task "
                                 f"({', '.join(OBSERVATION + (PREDICTED,))})")
            if c == PREDICTED and (predictor is None or pcfg is None):
                raise ValueError(f"a layer sees {PREDICTED!r}: a predictor is needed")
        self.binning = Binning(pcfg.output_range if pcfg else 1.0)
        self.predictor, self.inputs = predictor, pcfg.inputs if pcfg else None
        self.components = [(c, n, OBSERVATION.index(c) if c != PREDICTED else None)
                           for c, n in features]

    def __call__(self, obs) -> dict[str, int]:
        bins = {}
        for c, n, i in self.components:
            value = float(obs[i]) if i is not None else float(self.predictor.mean[
                self.binning.mesh_cell(self.inputs, obs)])
            bins[c] = self.binning.index(c, value, n)
        return bins
