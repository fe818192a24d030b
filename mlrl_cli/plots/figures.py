"""The figures of `mlrl plot`: one function per figure, named after what it shows, that computes
its data, draws it, saves it and returns what was plotted (read back from the axes).

Figures are built on matplotlib.figure.Figure (no pyplot state); they read Results, never run.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Wedge
from matplotlib.ticker import FuncFormatter, MaxNLocator

from mlrl_cli.plots import stats as st
from mlrl_cli.plots.load import Point, Results, fmt_value
from mlrl_cli.plots.summary import late_rates_at, regions_of

# The paper's moving-average windows [trials]: Fig. 5 (2,000) and Fig. 6 (200).
PAPER_WINDOWS = (2000, 200)
FORMATS = ("png", "pdf", "svg")

STYLE = {
    "font.size": 9, "axes.titlesize": 9.5, "axes.labelsize": 9, "legend.fontsize": 8,
    "axes.spines.top": False, "axes.spines.right": False, "axes.grid": True,
    "grid.alpha": 0.25, "grid.linewidth": 0.6, "legend.frameon": False,
    "savefig.dpi": 300, "savefig.bbox": "tight", "lines.linewidth": 1.4,
}
NAMES = {"sarsa1": "SARSA1", "sarsa2": "SARSA2", "mlrl": "MLRL",
         "reference1": "Reference 1", "reference2": "Reference 2",
         "oracle": "Oracle", "random": "Random"}
COLOURS = {"sarsa1": "#1f77b4", "sarsa2": "#2ca02c", "mlrl": "#d62728",
           "reference1": "#404040", "reference2": "#8c564b",
           "oracle": "#404040", "random": "#8c564b"}
FIELDS = {"task.agent_var": "σ², variance of the agent's step [length²]",
          "task.agent_mean_step": "u, mean step of the agent [length]",
          "task.capture_radius": "R, capture radius [length]",
          "task.robot_step": "Δ, robot step [length]",
          "task.sight_radius": "L, sight radius [length]"}


def display_name(learner: str) -> str:
    return NAMES.get(learner, learner)


def colour(learner: str, order: list[str]) -> str:
    if learner in COLOURS:
        return COLOURS[learner]
    cycle = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    return cycle[order.index(learner) % len(cycle)] if learner in order else cycle[0]


def field_label(dotted: str) -> str:
    return FIELDS.get(dotted, dotted)


def point_label(res: Results, point: Point) -> str:
    return ", ".join(f"{short_name(k)} = {fmt_value(v)}" for k, v in zip(res.swept, point))


def short_name(dotted: str) -> str:
    """A swept field as the paper writes it (task.agent_var -> σ²)."""
    return {"task.agent_var": "σ²"}.get(dotted, dotted)


def run_title(res: Results, point: Point) -> str:
    """What was run: task, σ², seeds, trials (and the sweep point)."""
    seeds, trials = res.budget(point)
    parts = [f"{res.kind} task"]
    if res.kind == "capture":
        var = res.value(point, "task.agent_var")
        if var is not None:
            parts.append(f"σ² = {float(var):g} (σ = {np.sqrt(float(var)):.3g})")
    parts += [f"{seeds} seeds", f"{trials:,} trials"]
    extra = [f"{short_name(k)} = {fmt_value(v)}" for k, v in zip(res.swept, point)
             if k != "task.agent_var"]
    return ", ".join(parts + extra)


def _caption(title: str) -> str:
    return title.splitlines()[0] if title else ""


def _plotted(ax, names) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """What the axes show, read back from their lines (tagged with the learner's name)."""
    return {ln.get_gid(): (np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float))
            for ln in ax.get_lines() if ln.get_gid() in names}


def save(fig: Figure, out_base: Path, formats: tuple[str, ...]) -> list[Path]:
    out_base.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = out_base.with_name(f"{out_base.name}.{fmt}")
        fig.savefig(path, format=fmt)
        paths.append(path)
    return paths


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


def _learning_curves(res: Results, point: Point, window: int, out_base: Path,
                     formats: tuple[str, ...], quantity: str, fig_name: str,
                     label=display_name) -> Curves:
    runs = res.success[point]
    order = res.learner_names()
    refs = [n for n in res.references() if n in runs]
    n_trials = min(a.shape[1] for a in runs.values())
    used = min(window, n_trials)
    note = "" if used == window else f" (shortened from {window:,}: only {n_trials:,} trials)"
    bands = {}
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(6.4, 3.8))
        ax = fig.add_subplot()
        for name in (n for n in order if n in runs and n not in refs):
            x, m, s = st.learning_curve(runs[name][:, :n_trials], used)
            c = colour(name, order)
            # a short curve (a window as long as the run) would be invisible without markers
            (line,) = ax.plot(x, m, color=c, label=label(name),
                              marker="o" if len(x) < 50 else None, markersize=3,
                              clip_on=len(x) >= 50)
            line.set_gid(name)
            if np.isfinite(s).any():
                ax.fill_between(x, m - s, m + s, color=c, alpha=0.18, linewidth=0,
                                rasterized=True)   # vector files stay small
                bands[name] = (m - s, m + s)
        references = {}
        for name in refs:
            level = float(runs[name].mean())
            references[name] = level
            line = ax.axhline(level, color=colour(name, order), linestyle=":", linewidth=1.6,
                              label=f"{display_name(name)} ({level:.3f})")
            line.set_gid(name)
        ax.set_xlim(0, n_trials)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=8, integer=True))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:,.0f}"))
        ax.set_xlabel("trial (trials completed) [trials]")
        ax.set_ylabel(f"{quantity} [fraction of trials]")
        low, high = ax.get_ylim()
        # a rate; the band may reach past it. A little room below 0 and above 1 keeps a line
        # that stays at 0 (or 1) in sight instead of under the axis.
        pad = 0.02 * (min(high, 1.0) - max(low, 0.0))
        ax.set_ylim(max(low, -pad), min(high, 1.0 + pad))
        dotted = "; dotted: references (mean over all trials)" if refs else ""
        ax.set_title(f"{fig_name}{quantity.capitalize()}, {used:,}-trial moving average{note}\n"
                     f"{run_title(res, point)}\nband: ±1 std over seeds{dotted}")
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
        lines = _plotted(ax, [n for n in runs if n not in refs])
        labels = {ln.get_gid(): ln.get_label() for ln in ax.get_lines() if ln.get_gid() in runs}
        paths = save(fig, out_base, formats)
    return Curves(paths, used, lines, bands, references, _caption(ax.get_title()), labels)


def capture_rate_moving_average(res: Results, point: Point, window: int, out_base: Path,
                                formats: tuple[str, ...] = ("png",)) -> Curves:
    """Figs. 5 and 6: the capture rate (mean success over seeds) as a `window`-trial moving
    average per learner, ±1 std over seeds as a band, references as dotted levels."""
    fig = {2000: "Fig. 5. ", 200: "Fig. 6. "}.get(window, "")
    return _learning_curves(res, point, window, out_base, formats, "capture rate", fig)


def guiding_success_rate(res: Results, point: Point, window: int, out_base: Path,
                         formats: tuple[str, ...] = ("png",)) -> Curves:
    """Fig. 8: the success rate of the guiding task over trials, moving average, mean over
    seeds with ±1 std as a band; the legend counts each learner's successes, since they may be
    few."""
    runs = res.success[point]

    def label(name: str) -> str:
        k = int(runs[name].sum())
        return f"{display_name(name)} ({k:,} success{'' if k == 1 else 'es'})"
    return _learning_curves(res, point, window, out_base, formats, "success rate", "Fig. 8. ",
                            label)


@dataclass
class DominanceImage:
    paths: list[Path]
    images: dict[int, np.ma.MaskedArray]     # snapshot -> D_1 [n_x, n_y] as drawn, masked outside
    means: dict[int, float]                  # snapshot -> mean over cells inside, then seeds
    caption: str = ""


def first_layer_dominance(res: Results, point: Point, learner: str, out_base: Path,
                          formats: tuple[str, ...] = ("png",)) -> DominanceImage:
    """Fig. 7: D_1 (eq. 15) over the half disc of sight, robot O at the bottom centre, one panel
    per snapshot, averaged over seeds; blue = D_1 high (first layer decides), red = low."""
    dom = res.dominance[point][learner]
    L = res.sight_radius(point)
    inside = regions_of(res, point, learner)["sight"]
    y_edges = np.linspace(-L, L, dom.n_y + 1)
    x_edges = np.linspace(0, L, dom.n_x + 1)
    images, means = {}, {}
    n = len(dom.snapshots)
    with matplotlib.rc_context(STYLE | {"axes.grid": False}):
        fig = Figure(figsize=(3.6 * n + 0.4, 2.9), layout="constrained")
        axes = fig.subplots(1, n, squeeze=False)[0]
        for k, (ax, snap) in enumerate(zip(axes, dom.snapshots)):
            d1 = dom.d1[snap]
            with warnings.catch_warnings():   # a cell no seed recorded stays NaN, then masked
                warnings.simplefilter("ignore", RuntimeWarning)
                image = np.nanmean(d1, axis=0)
            image = np.ma.masked_where(~inside | ~np.isfinite(image), image)
            mesh = ax.pcolormesh(y_edges, x_edges, image, cmap="RdBu", vmin=0.0, vmax=1.0,
                                 shading="flat")
            ax.add_patch(Wedge((0, 0), L, 0, 180, fill=False, edgecolor="0.3", linewidth=0.8))
            ax.plot([0], [0], marker="^", markersize=7, color="black", clip_on=False,
                    zorder=5)
            _draw_region_bounds(ax, L, dom.n_x)
            ax.set_aspect("equal")
            ax.set_xlim(-L * 1.02, L * 1.02)
            ax.set_ylim(0, L * 1.02)
            ax.spines[["top", "right"]].set_visible(False)
            ax.set_xlabel("y, horizontal offset of the agent [length]")
            if k == 0:
                ax.set_ylabel("x, forward distance [length]")
            per_seed = st.region_mean(d1, inside)
            means[snap] = float(np.nanmean(per_seed)) if np.isfinite(per_seed).any() else np.nan
            stage = "early" if k == 0 and n > 1 else "late" if k == n - 1 and n > 1 else ""
            ax.set_title(f"after {snap:,} trials{f' ({stage})' if stage else ''}\n"
                         f"mean D₁ over the half disc = {means[snap]:.3f}")
            images[snap] = np.ma.MaskedArray(np.asarray(mesh.get_array()).reshape(image.shape),
                                             mask=np.ma.getmaskarray(mesh.get_array())
                                             .reshape(image.shape))
        cbar = fig.colorbar(mesh, ax=list(axes), location="right", shrink=0.9, aspect=18, pad=0.02)
        cbar.set_label("D₁, dominance of the first layer\n(blue: high, red: low)")
        seeds = len(dom.seeds)
        fig.suptitle(f"Fig. 7. Dominance of {display_name(learner)}'s first layer (x, y), mean "
                     f"over {seeds} seeds\n{run_title(res, point)}\n▲: the robot O; dashed: bounds "
                     "of the regions 'near robot' and 'edge of sight' of the summary",
                     fontsize=9.5)
        paths = save(fig, out_base, formats)
    return DominanceImage(paths, images, means, _caption(fig.get_suptitle()))


def _draw_region_bounds(ax, L: float, n_x: int) -> None:
    """The bounds of stats.dominance_regions: the arc r = L / n_x and |y| = (1 - f)·w(x)."""
    t = np.linspace(0, np.pi, 90)
    h = L / n_x
    x = np.linspace(0, L, 200)
    w = (1 - st.EDGE_FRACTION) * np.sqrt(L * L - x * x)
    keep = np.hypot(x, w) > h
    curves = [(h * np.cos(t), h * np.sin(t))] + [(sign * w[keep], x[keep]) for sign in (-1, 1)]
    for cx, cy in curves:   # a white halo keeps the dashes visible on dark and light cells
        ax.plot(cx, cy, color="white", linewidth=1.6, alpha=0.8)
        ax.plot(cx, cy, color="black", linestyle=(0, (3, 2)), linewidth=0.8)


@dataclass
class SweepCurves:
    paths: list[Path]
    field: str
    lines: dict[str, tuple[np.ndarray, np.ndarray]]          # learner -> (values, late rate)
    intervals: dict[str, tuple[np.ndarray, np.ndarray]]      # learner -> (low, high)
    caption: str = ""


def late_capture_rate_sweep(res: Results, dotted: str, window: int, out_base: Path,
                            formats: tuple[str, ...] = ("png",),
                            settings: st.BootstrapSettings = st.BOOTSTRAP) -> SweepCurves:
    """The capture rate over the last `window` trials against one swept field, one line per
    learner with its bootstrap confidence interval over seeds; other swept fields are pooled."""
    values = list({p[res.swept.index(dotted)] for p in res.success})
    try:
        values.sort()
    except TypeError:
        values.sort(key=str)
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    # non-numeric values (e.g. a learner's target) stand at evenly spaced positions
    where = {v: (float(v) if numeric else float(i)) for i, v in enumerate(values)}
    quantity = "capture rate" if res.kind == "capture" else "success rate"
    order = res.learner_names()
    refs = set(res.references())
    lines, intervals = {}, {}
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(6.4, 3.8))
        ax = fig.add_subplot()
        for name in order:
            xs, ys, lo, hi = [], [], [], []
            for v in values:
                late = late_rates_at(res, dotted, v, name, window)
                if not len(late):
                    continue
                m, a, b = st.estimate((late,), st.mean, settings)
                xs.append(where[v]), ys.append(m), lo.append(a), hi.append(b)
            if not xs:
                continue
            xs, ys, lo, hi = map(np.asarray, (xs, ys, lo, hi))
            c = colour(name, order)
            style = dict(linestyle=":", marker="s", markersize=3.5) if name in refs else \
                dict(linestyle="-", marker="o", markersize=3.5)
            (line,) = ax.plot(xs, ys, color=c, label=display_name(name), **style)
            line.set_gid(name)
            ax.fill_between(xs, lo, hi, color=c, alpha=0.15, linewidth=0)
            intervals[name] = (lo, hi)
        if not numeric:
            ax.set_xticks([where[v] for v in values], [str(v) for v in values])
        elif min(values) > 0 and len(values) > 2 and max(values) / min(values) >= 10:
            ax.set_xscale("log")
        ax.set_xlabel(field_label(dotted))
        ax.set_ylabel(f"{quantity}, last {window:,} trials [fraction of trials]")
        others = [s for s in res.swept if s != dotted]
        pooled = f"; pooled over {', '.join(others)}" if others else ""
        seeds, trials = res.budget(next(iter(res.success)))
        ax.set_title(f"Late {quantity} against {short_name(dotted)}\n{res.kind} task, "
                     f"{seeds} seeds, {trials:,} trials per point; "
                     f"band: {settings.confidence_level:.0%} bootstrap CI over seeds{pooled}")
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
        lines = _plotted(ax, order)
        paths = save(fig, out_base, formats)
    return SweepCurves(paths, dotted, lines, intervals, _caption(ax.get_title()))
