"""Not a speed benchmark: what the learners of configs/gym/cliffwalking.yaml end up doing.

For each learner, reruns its 100 seeds x 500 episodes in this process (the very episodes of
`mlrl train`; with a results folder given, checked against its trials.parquet), then prints
the mean return over episodes 100-500 (95% bootstrap CI over seeds, the plot kit's settings)
and the path each seed's final greedy policy takes from the start (ties toward the lowest
action, as in dominance snapshots): along the cliff (row 2, 13 steps, the optimal path), the
top row (17 steps, Sutton & Barto's 'safe path'), another way, into the cliff, or nowhere
(a loop: the greedy action of some cell on the way was never tried).

    python benchmarks/cliff_paths.py [RESULTS_FOLDER]
"""
from __future__ import annotations

import collections
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mlrl_cli.config import load_experiment  # noqa: E402
from mlrl_cli.core.learner import MLRL  # noqa: E402
from mlrl_cli.plots import stats as st  # noqa: E402
from mlrl_cli.tasks.gymnasium.run import run_episodes  # noqa: E402

START, GOAL, MOVES = (3, 0), (3, 11), ((-1, 0), (0, 1), (1, 0), (0, -1))   # up right down left


def greedy_path(learner: MLRL, run: int, max_steps: int = 100) -> str:
    names = {c for layer in learner.layers for c in layer.components}
    (row, col), rows = START, []
    for _ in range(max_steps):
        values = {"row": row, "col": col}
        bins = {(c, n): np.full(learner.q.shape[0], values[c])
                for c, n in (("row", 4), ("col", 12)) if c in names}
        # greedy, ties to the lowest action: the path is deterministic
        a = int(np.argmax(learner.q_values(learner.cells(bins))[run]))
        row, col = min(max(row + MOVES[a][0], 0), 3), min(max(col + MOVES[a][1], 0), 11)
        if row == 3 and 0 < col < 11:
            return "into the cliff"
        rows.append(row)
        if (row, col) == GOAL:
            top = min(rows)
            if len(rows) == 13 + 2 * (2 - top):
                return {2: "along the cliff (13 steps)", 1: "row 1 (15 steps)",
                        0: "the top row (17 steps)"}[top]
            return f"up to row {top}, {len(rows)} steps"
    return "no goal within 100 steps"


def main() -> None:
    cfg = load_experiment(ROOT / "configs/gym/cliffwalking.yaml")
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else None
    trials = pd.read_parquet(folder / "trials.parquet") if folder else None
    seeds = cfg.seed_list
    for name, learner_cfg in cfg.learners.items():
        res = run_episodes(cfg.task, learner_cfg, seeds, cfg.trials)
        if trials is not None:
            t = trials[trials.learner == name].sort_values(["seed", "trial"])
            assert np.array_equal(t["return"].to_numpy().reshape(len(seeds), -1), res.returns)
        m, lo, hi = st.estimate((res.returns[:, 100:].mean(axis=1),), st.mean)
        learner = MLRL.from_config(learner_cfg, len(seeds), res.q.shape[2])
        learner.q[:] = res.q
        paths = collections.Counter(greedy_path(learner, r) for r in range(len(seeds)))
        print(f"{name}: mean return over episodes 100-500 (the last 400) {m:.2f} [{lo:.2f}, {hi:.2f}]; "
              f"greedy paths of {len(seeds)} seeds: {dict(paths.most_common())}", flush=True)


if __name__ == "__main__":
    main()
