"""Not a speed benchmark: what the learners of configs/gym/cliffwalking.yaml end up doing, read
from a results folder of `mlrl train configs/gym/cliffwalking.yaml` (nothing is trained again).

For each learner: the mean return over episodes 100-500 (the folder's trials.parquet; 95%
bootstrap CI over seeds, the plot kit's settings) and the path each seed's saved agent takes
greedily from the start (mlrl_cli.load_agent; ties toward the lowest action, as in dominance
snapshots), one episode in its own CliffWalking env: along the cliff (row 2, 13 steps, the
optimal path), the top row (17 steps, Sutton & Barto's 'safe path'), another way, into the
cliff, or nowhere (a loop: the greedy action of some cell on the way was never tried).

    python benchmarks/cliff_paths.py RESULTS_FOLDER
"""
from __future__ import annotations

import collections
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mlrl_cli import load_agent  # noqa: E402
from mlrl_cli.plots import stats as st  # noqa: E402
from mlrl_cli.results import read_config  # noqa: E402

COLUMNS, CLIFF_ROW, MAX_STEPS = 12, 3, 100   # CliffWalking-v1: s = 12 row + col, 4 x 12
LAST = 100                                   # the curve's plateau: episodes from here on


def greedy_path(agent, max_steps: int = MAX_STEPS) -> str:
    """One greedy episode of the agent from the start, named by the way it goes."""
    env = agent.env
    obs, _ = env.reset(seed=0)      # CliffWalking's start is fixed; the seed only pins it
    rows = []
    for _ in range(max_steps):
        obs, reward, terminated, _, _ = env.step(agent.act(obs, greedy=True))
        if reward == -100:
            return "into the cliff"
        rows.append(obs // COLUMNS)
        if terminated:
            top = min(rows)
            if len(rows) == 13 + 2 * (2 - top):
                return {2: "along the cliff (13 steps)", 1: "row 1 (15 steps)",
                        0: "the top row (17 steps)"}[top]
            return f"up to row {top}, {len(rows)} steps"
    return f"no goal within {max_steps} steps"


def main() -> None:
    if len(sys.argv) != 2:
        sys.exit(__doc__.split("\n\n")[-1].strip())
    folder = Path(sys.argv[1])
    config = read_config(folder)
    trials = pd.read_parquet(folder / "trials.parquet")
    for name in config["learners"]:
        t = trials[trials.learner == name]
        late = t[t.trial >= LAST].groupby("seed")["return"].mean()
        m, lo, hi = st.estimate((late.to_numpy(),), st.mean)
        paths = collections.Counter(greedy_path(load_agent(folder, name, seed))
                                    for seed in sorted(t["seed"].unique()))
        print(f"{name}: mean return over episodes {LAST}-{t.trial.max() + 1} {m:.2f} "
              f"[{lo:.2f}, {hi:.2f}]; greedy paths of {len(late)} seeds: "
              f"{dict(paths.most_common())}", flush=True)


if __name__ == "__main__":
    main()
