"""How the capture task's observation components map to bins (spec, Discretisation).

`mlrl_cli.tasks.capture.kernel._bin` is its compiled twin, held equal by the tests of the loop.
"""
from __future__ import annotations

import numpy as np

from mlrl_cli.tasks.capture.config import COMPONENTS, CaptureTask


class Binning:
    """The spec's discretisation of one task's components, on arrays [run] of values."""

    def __init__(self, task: CaptureTask):
        self.task = task

    def index(self, component: str, value: np.ndarray, n_bins: int) -> np.ndarray:
        """x uniform over [0, L], y over [-L, L]; ydot by its sign with 2 bins, else uniform
        over [-ydot_max, ydot_max]; outside values go to the first or the last bin."""
        task = self.task
        L = task.sight_radius
        if component == "x":
            raw = np.floor(value / L * n_bins)
        elif component == "y":
            raw = np.floor((value + L) / (2 * L) * n_bins)
        elif component == "ydot":
            if n_bins == 2:
                return (value >= 0).astype(np.int64)
            m = task.ydot_max
            raw = np.floor((value + m) / (2 * m) * n_bins)
        else:
            raise KeyError(component)
        return np.clip(raw, 0, n_bins - 1).astype(np.int64)

    def of_observation(self, obs, features) -> dict[str, int]:
        """One observation o = (x, y, ydot)'s bins {component: bin} of `features`, the
        (component, bins) a learner's layers see (`index` on each component's value)."""
        o = np.asarray(obs, dtype=np.float64)
        return {c: int(self.index(c, o[COMPONENTS.index(c)], n)) for c, n in features}
