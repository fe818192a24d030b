"""The guiding task's figure: Fig. 8, the success rate's learning curves; the kind's `figures`
(tasks/guiding/__init__.py) makes it a job for `mlrl plot`."""
from __future__ import annotations

from pathlib import Path

from mlrl_cli.plots.drawn import Curves
from mlrl_cli.plots.figures import learning_curves
from mlrl_cli.plots.load import PointKey, Results
from mlrl_cli.plots.names import run_title
from mlrl_cli.tasks.guiding.config import RATE


def guiding_success_rate(res: Results, point: PointKey, window: int, out_base: Path,
                         formats: tuple[str, ...] = ("png",)) -> Curves:
    """Fig. 8: the success rate of the guiding task over trials, moving average, mean over
    seeds with ±1 std as a band, the references dotted (from their own run if `res.beside`);
    the legend counts each learner's successes, since they may be few."""
    runs = res.runs[point] | res.references_beside()

    def label(name: str, shown: str) -> str:
        k = int(runs[name].successes.sum())
        return f"{shown} ({k:,} success{'' if k == 1 else 'es'})"
    return learning_curves(res, point, window, out_base, formats, RATE, "Fig. 8. ",
                           run_title(res, point), label)
