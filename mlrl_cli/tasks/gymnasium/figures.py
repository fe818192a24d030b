"""A Gymnasium experiment's figures, one function each: the return per episode (Sutton & Barto's
Fig. 6.4 for the cliff walk) and the success rate; the kind's `figures` (the package's
__init__.py) makes a sweep point's jobs of them for `mlrl plot`."""
from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MaxNLocator
from mlrl_cli.plots import stats as st
from mlrl_cli.plots.drawn import Curves
from mlrl_cli.plots.figures import STYLE, colour, learning_curves, save
from mlrl_cli.plots.load import PointKey
from mlrl_cli.plots.names import display_name, first_line, run_title
from mlrl_cli.tasks.gymnasium.config import RATE
from mlrl_cli.tasks.gymnasium.returns import EpisodeResults


def mean_interval(moments: st.Moments, level: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds and its t interval at `level`, per position; NaN with one seed."""
    n, m = moments.n, moments.mean
    if n < 2:
        return m, np.full_like(m, np.nan), np.full_like(m, np.nan)
    from scipy import stats as sps  # a second to import: only the gymnasium figures need it

    half = sps.t.ppf(0.5 + level / 2, n - 1) * moments.std() / np.sqrt(n)
    return m, m - half, m + half


def episode_return(res: EpisodeResults, point: PointKey, window: int, out_base: Path,
                   formats: tuple[str, ...] = ("png",),
                   settings: st.BootstrapSettings = st.BOOTSTRAP) -> Curves:
    """Return per episode: each seed's `window`-episode moving average of its returns, the mean
    over seeds as a line, the t interval of that mean as a band."""
    runs = res.returns[point]
    order = res.learner_names()
    n_episodes = min(r.n_trials for r in runs.values())
    used = min(window, n_episodes)
    lines, bands = {}, {}
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(6.4, 3.8))
        ax = fig.add_subplot()
        for name in (n for n in order if n in runs):
            x = np.arange(used, n_episodes + 1)
            m, lo, hi = (v[:len(x)] for v in mean_interval(runs[name].curves[used],
                                                           settings.confidence_level))
            c = colour(name, order)
            (line,) = ax.plot(x, m, color=c, label=display_name(name))
            line.set_gid(name)
            lines[name] = (x, m)
            if np.isfinite(lo).any():
                ax.fill_between(x, lo, hi, color=c, alpha=0.2, linewidth=0, rasterized=True)
                bands[name] = (lo, hi)
        ax.set_xlim(0, n_episodes)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=8, integer=True))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:,.0f}"))
        ax.set_xlabel("episode (episodes completed)")
        ax.set_ylabel("return per episode [sum of rewards]")
        ax.set_title(f"Return per episode, {used:,}-episode moving average\n"
                     f"{run_title(res, point)} ({res.value(point, 'task.id', '?')})\n"
                     f"line: mean over seeds; band: its {settings.confidence_level:.0%} t "
                     "interval")
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
        labels = {ln.get_gid(): ln.get_label() for ln in ax.get_lines() if ln.get_gid() in runs}
        paths = save(fig, out_base, formats)
    return Curves(paths, used, lines, bands, {}, first_line(ax.get_title()), labels)


def success_rate(res: EpisodeResults, point: PointKey, window: int, out_base: Path,
                 formats: tuple[str, ...] = ("png",)) -> Curves:
    """The success rate (task.success) per episode, moving average, ±1 std over seeds."""
    success = res.value(point, "task.success", {}) or {}
    what = f"success: ending {success.get('ending', '?')}" + (
        f", return >= {success['min_return']:g}" if success.get("min_return") is not None else "")
    return learning_curves(res, point, window, out_base, formats, RATE, "",
                           f"{run_title(res, point)}; {what}")
