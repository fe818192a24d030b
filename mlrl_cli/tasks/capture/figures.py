"""The capture task's figures: Figs. 5 and 6 (the capture rate's learning curves) and Fig. 7
(the first layer's dominance over the half disc of sight), one function per figure; the kind's `figures`
(tasks/capture/__init__.py) makes a sweep point's figures jobs of them for `mlrl plot`."""
from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Wedge

from mlrl_cli.plots.drawn import Curves
from mlrl_cli.plots.figures import STYLE, learning_curves, save
from mlrl_cli.plots.load import PointKey
from mlrl_cli.plots.names import first_line, legend_names, run_title
from mlrl_cli.tasks.capture.config import FIELD_LABELS, RATE
from mlrl_cli.plots import stats as st
from mlrl_cli.tasks.capture.dominance import (EDGE_FRACTION, CaptureResults, region_curves,
                                              region_mean, regions_of)
from mlrl_cli.tasks.capture.drawn import DominanceImage, RegionCurves

NEVER_COLOUR = "0.8"
"""Fig. 7's cells no seed ever updated (when the results tell them apart)."""


def title(res: CaptureResults, point: PointKey) -> str:
    """What was run: task, σ², seeds, trials (and the sweep point's other fields)."""
    var = res.value(point, "task.agent_var")
    parts = [f"σ² = {float(var):g} (σ = {np.sqrt(float(var)):.3g})"] if var is not None else []
    return run_title(res, point, parts, shown=("task.agent_var",), labels=FIELD_LABELS)


def capture_rate_moving_average(res: CaptureResults, point: PointKey, window: int, out_base: Path,
                                formats: tuple[str, ...] = ("png",)) -> Curves:
    """Figs. 5 and 6: the capture rate (mean success over seeds) as a `window`-trial moving
    average per learner, ±1 std over seeds as a band (the spec's), references as dotted levels."""
    fig = {2000: "Fig. 5. ", 200: "Fig. 6. "}.get(window, "")
    return learning_curves(res, point, window, out_base, formats, RATE, fig, title(res, point))


def first_layer_dominance(res: CaptureResults, point: PointKey, learner: str, out_base: Path,
                          formats: tuple[str, ...] = ("png",)) -> DominanceImage:
    """Fig. 7: D_1 (eq. 15) over the half disc of sight, robot O at the bottom centre, one panel
    per snapshot, averaged over seeds; blue = D_1 high (first layer decides), red = low."""
    dom = res.dominance[point][learner]
    L = res.sight_radius(point)
    inside = regions_of(res, point, learner)["sight"]
    y_edges = np.linspace(-L, L, dom.n_y + 1)
    x_edges = np.linspace(0, L, dom.n_x + 1)
    images, means = {}, {}
    n = len(dom.maps)
    with matplotlib.rc_context(STYLE | {"axes.grid": False}):
        fig = Figure(figsize=(3.6 * n + 0.4, 2.9), layout="constrained")
        axes = fig.subplots(1, n, squeeze=False)[0]
        for k, (ax, snap) in enumerate(zip(axes, dom.maps)):
            d1 = dom.d1[snap]
            with warnings.catch_warnings():   # a cell no seed recorded (or updated) stays NaN
                warnings.simplefilter("ignore", RuntimeWarning)
                image = np.nanmean(d1, axis=0)
            never = inside & ~np.isfinite(image)
            image = np.ma.masked_where(~inside | ~np.isfinite(image), image)
            mesh = ax.pcolormesh(y_edges, x_edges, image, cmap="RdBu", vmin=0.0, vmax=1.0,
                                 shading="flat")
            if never.any():
                ax.pcolormesh(y_edges, x_edges, np.ma.masked_where(~never, never.astype(float)),
                              cmap=matplotlib.colors.ListedColormap([NEVER_COLOUR]),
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
            per_seed = region_mean(d1, inside)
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
        name = legend_names(res.learner_names())[learner]
        fig.suptitle(f"Fig. 7. Dominance of {name}'s first layer (x, y), mean over {seeds} seeds"
                     f"\n{title(res, point)}\n▲: the robot O; dashed: bounds "
                     "of the regions 'near robot' and 'edge of sight' of the summary"
                     + ("; grey: never updated in any seed" if dom.known else ""),
                     fontsize=9.5)
        paths = save(fig, out_base, formats)
    return DominanceImage(paths, images, means, first_line(fig.get_suptitle()))


REGION_STYLE = {"near robot": ("#d62728", "-"), "middle": ("#1f77b4", "-"),
                "edge of sight": ("#ff7f0e", "--"), "sight": ("0.3", ":")}


def dominance_against_trials(res: CaptureResults, point: PointKey, learner: str,
                             out_base: Path, formats: tuple[str, ...] = ("png",)) -> RegionCurves:
    """Mean D_1 per region (near robot, middle, edge of sight, the whole sight) against trials,
    log x axis: averaged over the region's cells per seed (cells never updated left out, when
    the results tell), then over seeds, with a 95% bootstrap band over seeds."""
    dom = res.dominance[point][learner]
    trials = np.asarray(dom.snapshots)
    curves = region_curves(res, point, learner)
    regions = regions_of(res, point, learner)
    means, bands = {}, {}
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(6.4, 4.0), layout="constrained")
        ax = fig.subplots()
        for region, (colour, dash) in REGION_STYLE.items():
            est = [st.estimate((c[np.isfinite(c)],), st.mean) if np.isfinite(c).sum() >= 2
                   else (np.nan,) * 3 for c in curves[region].T]
            m, lo, hi = (np.array(v) for v in zip(*est))
            means[region], bands[region] = m, (lo, hi)
            cells = int(regions[region].sum())
            never = ", never updated" if not np.isfinite(m).any() else ""
            ax.plot(trials, m, color=colour, linestyle=dash, marker="o", markersize=3,
                    label=f"{region} ({cells} cells{never})")
            ax.fill_between(trials, lo, hi, color=colour, alpha=0.15, linewidth=0)
        ax.set_xscale("log")
        ax.set_xlabel("trials completed")
        ax.set_ylabel("mean D₁, dominance of the first layer")
        lows = np.concatenate([b[0] for b in bands.values()])
        lows = lows[np.isfinite(lows)]
        ax.set_ylim(min(0.5, lows.min() - 0.02) if len(lows) else 0.5, 1.01)
        ax.legend(loc="lower left", fontsize=8)
        left_out = "cells never updated left out" if dom.known else \
            "cells never updated count as D₁ = 1 (these results do not tell them apart)"
        name = legend_names(res.learner_names())[learner]
        fig.suptitle(f"D₁ against trials: {name}'s first layer by region, mean "
                     f"over {len(dom.seeds)} seeds, 95% bootstrap band\n{title(res, point)}; "
                     f"{left_out}", fontsize=9.5)
        paths = save(fig, out_base, formats)
    return RegionCurves(paths, trials, means, bands, first_line(fig.get_suptitle()))


def _draw_region_bounds(ax, L: float, n_x: int) -> None:
    """The bounds of dominance_regions: the arc r = L / n_x and |y| = (1 - f)·w(x)."""
    t = np.linspace(0, np.pi, 90)
    h = L / n_x
    x = np.linspace(0, L, 200)
    w = (1 - EDGE_FRACTION) * np.sqrt(L * L - x * x)
    keep = np.hypot(x, w) > h
    curves = [(h * np.cos(t), h * np.sin(t))] + [(sign * w[keep], x[keep]) for sign in (-1, 1)]
    for cx, cy in curves:   # a white halo keeps the dashes visible on dark and light cells
        ax.plot(cx, cy, color="white", linewidth=1.6, alpha=0.8)
        ax.plot(cx, cy, color="black", linestyle=(0, (3, 2)), linewidth=0.8)
