"""How the capture task's observation components map to bins (spec, Discretisation).

`mlrl_cli.tasks.capture.kernel._bin` is its compiled twin, held equal by the tests of the loop.
"""
from __future__ import annotations

import numpy as np

from mlrl_cli.core.tiles import grid_index, offset, run_key
from mlrl_cli.tasks.capture.config import COMPONENTS, SIGN_UNTILED, CaptureTask


class Binning:
    """The spec's discretisation of one task's components, on arrays [run] of values."""

    def __init__(self, task: CaptureTask):
        self.task = task

    def index(self, component: str, value: np.ndarray, n_bins: int,
              shift: float | None = None) -> np.ndarray:
        """x uniform over [0, L], y over [-L, L]; ydot by its sign with 2 bins, else uniform
        over [-ydot_max, ydot_max]; outside values go to the first or the last bin. Of an
        offset tiling (`shift`, mlrl_cli/core/tiles.py), the same grids displaced, one bin
        more; ydot's sign is a line at 0 for its own sake, which no tiling displaces (refused
        by the config's check)."""
        task = self.task
        L = task.sight_radius
        if component == "x":
            scaled = value / L * n_bins
        elif component == "y":
            scaled = (value + L) / (2 * L) * n_bins
        elif component == "ydot":
            if n_bins == 2:
                if shift is not None:
                    raise ValueError(SIGN_UNTILED)
                return (value >= 0).astype(np.int64)
            m = task.ydot_max
            scaled = (value + m) / (2 * m) * n_bins
        else:
            raise KeyError(component)
        return grid_index(scaled, n_bins, shift)

    def of_observation(self, obs, features) -> dict:
        """One observation o = (x, y, ydot)'s bins {run_key(feature): bin} of `features`, the
        features a learner's tables read (`index` on each component's value)."""
        o = np.asarray(obs, dtype=np.float64)
        return {run_key(f): int(self.index(f[0], o[COMPONENTS.index(f[0])], f[1], offset(f)))
                for f in features}
