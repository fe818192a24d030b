"""From a unit to its result tables, for each task."""
from __future__ import annotations

import numpy as np
import pandas as pd

from mlrl_cli.tasks.capture.run import CaptureResult, run_capture


def trials_frame(learner: str, seeds, success, steps, returns) -> pd.DataFrame:
    """The per-trial table: one row per (seed, trial), columns of every task's results."""
    n_runs, n_trials = success.shape
    return pd.DataFrame({
        "learner": np.repeat(np.array([learner], dtype=object), n_runs * n_trials),
        "seed": np.repeat(np.asarray(seeds, dtype=np.int64), n_trials),
        "trial": np.tile(np.arange(n_trials, dtype=np.int64), n_runs),
        "success": success.reshape(-1),
        "steps": steps.reshape(-1).astype(np.int64),
        "return": returns.reshape(-1).astype(np.float64),
    })


def dominance_frame(learner: str, result: CaptureResult) -> pd.DataFrame | None:
    """D_1 snapshots, one row per (seed, snapshot trial, first-layer cell)."""
    if not result.dominance:
        return None
    rows = []
    for trial, d1 in sorted(result.dominance.items()):
        shape = d1.shape[1:]
        idx = np.indices(shape).reshape(len(shape), -1)
        for r, seed in enumerate(result.seeds):
            frame = {"learner": learner, "seed": np.int64(seed), "trial": np.int64(trial)}
            for name, col in zip(result.first_layer, idx):
                frame[f"i_{name}"] = col.astype(np.int64)
            frame["d1"] = d1[r].reshape(-1).astype(np.float64)
            rows.append(pd.DataFrame(frame))
    return pd.concat(rows, ignore_index=True)


def prepare(points, out, console) -> None:
    """Work that units share, done once in this process before they run: the guiding task's
    predictors (trained, or loaded from their artefact), their fit reported and written to
    out/predictor.json (one point: its fit; several: {"points": [{"columns", "fit"}, ...]})."""
    import json

    from mlrl_cli.tasks.guiding.run import get_predictor
    from mlrl_cli.results import PREDICTOR, write_text_atomic

    seen, fits = {}, []
    for point in points:
        cfg = point.config
        if cfg.task.kind != "guiding" or cfg.predictor is None:
            continue
        key = (cfg.task.model_dump_json(), cfg.predictor.model_dump_json())
        if key in seen:
            fits.append({"columns": point.columns, "fit": seen[key]})
            continue
        from rich.progress import Progress

        with Progress(console=console, transient=True) as progress:
            bar = progress.add_task("training the predictor [simulated s]",
                                    total=cfg.predictor.training_time)
            trained = get_predictor(cfg.task, cfg.predictor,
                                    on_time=lambda dt: progress.advance(bar, dt))
        console.print(f"predictor {trained.path.name}: {trained.samples:,} samples, explains "
                      f"{trained.explained_variance:.1%} of the held-out velocity variance")
        seen[key] = trained.fit(cfg.predictor)
        fits.append({"columns": point.columns, "fit": seen[key]})
    if fits:
        body = fits[0]["fit"] if len(points) == 1 else {"points": fits}
        write_text_atomic(out / PREDICTOR, json.dumps(body, indent=1) + "\n")


def run_task_unit(unit, on_trials=None):
    cfg = unit.point.config
    if cfg.task.kind == "guiding":
        from mlrl_cli.tasks.guiding.run import get_predictor, run_guiding

        trained = get_predictor(cfg.task, cfg.predictor) if cfg.predictor else None
        result = run_guiding(cfg.task, cfg.learners[unit.learner], list(unit.seeds), cfg.trials,
                             trained.predictor if trained else None, cfg.predictor, on_trials)
        trials = trials_frame(unit.learner, result.seeds, result.success, result.steps,
                              result.returns)
        trials["duration"] = result.duration.reshape(-1)
        return trials, None
    if cfg.task.kind == "capture":
        result = run_capture(cfg.task, cfg.learners[unit.learner], list(unit.seeds), cfg.trials,
                             cfg.dominance_snapshots, cfg.engine, on_trials)
        trials = trials_frame(unit.learner, result.seeds, result.success, result.steps,
                              result.returns)
        return trials, dominance_frame(unit.learner, result)
    raise ValueError(f"no runner for task {cfg.task.kind!r}")
