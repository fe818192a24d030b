"""Speed of the gymnasium task kind on CliffWalking-v1 (issue 11).

Measures, in one run, env steps per second of
  - a unit of `mlrl train configs/gym/cliffwalking.yaml` (one learner on a block of
    seeds_per_unit seeds, all in one vector env: binning, learning, choosing, stepping),
  - the same vector env of the same seeds stepped with uniformly random actions (an env
    whose episode ended is reset, as the runner does): the environment's own cost,
and prints their ratio per learner, each rate the median of several repetitions run in turn
(the machine is shared and noisy). Target: ratio >= 0.5, the learner costing no more than the
environment. With --train it also times `mlrl train configs/gym/cliffwalking.yaml` end to end
(every learner, 100 seeds x 500 episodes, 2 workers).

    python benchmarks/bench_gym.py [--repeats 5] [--episodes 100] [--train]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mlrl_cli.config import load_experiment  # noqa: E402
from mlrl_cli.tasks.gymnasium.envs import LiveEnvs, run_streams  # noqa: E402
from mlrl_cli.tasks.gymnasium.run import run_episodes  # noqa: E402

CONFIG = ROOT / "configs/gym/cliffwalking.yaml"


def learner_rate(cfg, learner: str, seeds: list[int], episodes: int) -> tuple[float, int]:
    start = time.perf_counter()
    result = run_episodes(cfg.task, cfg.learners[learner], seeds, episodes)
    return result.env_steps / (time.perf_counter() - start), result.env_steps


def random_rate(cfg, seeds: list[int], env_steps: int) -> float:
    """The runner's vector env with random actions, for about `env_steps` env steps."""
    envs = LiveEnvs(cfg.task, len(seeds))
    rng = np.random.default_rng(0)
    n = len(seeds)
    try:
        envs.reset([run_streams(s)[0] for s in seeds])
        start = time.perf_counter()
        for _ in range(max(1, env_steps // n)):
            _, _, terminated, truncated = envs.step(rng.integers(0, 4, n))
            ended = terminated | truncated
            if ended.any():
                envs.restart(ended)
        return (env_steps // n) * n / (time.perf_counter() - start)
    finally:
        envs.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=100, help="episodes per seed")
    parser.add_argument("--train", action="store_true", help="also time the whole mlrl train")
    args = parser.parse_args()

    cfg = load_experiment(CONFIG)
    seeds = list(range(cfg.seeds_per_unit))
    print(f"CliffWalking-v1, {len(seeds)} seeds in one vector env, {args.episodes} episodes "
          f"each; median of {args.repeats}")
    print(f"{'learner':<12}{'train steps/s':>16}{'random steps/s':>16}{'ratio':>8}")
    for learner in cfg.learners:
        ours, env = [], []
        for _ in range(args.repeats):   # in turn: both see the same load
            rate, steps = learner_rate(cfg, learner, seeds, args.episodes)
            ours.append(rate)
            env.append(random_rate(cfg, seeds, steps))
        a, b = statistics.median(ours), statistics.median(env)
        print(f"{learner:<12}{a:>16,.0f}{b:>16,.0f}{a / b:>8.2f}")
    if args.train:
        walls = []
        for _ in range(max(1, args.repeats // 2)):
            with tempfile.TemporaryDirectory() as out:
                start = time.perf_counter()
                subprocess.run([sys.executable, "-m", "mlrl_cli.cli", "train", str(CONFIG),
                                "--out", out], check=True, capture_output=True)
                walls.append(time.perf_counter() - start)
        print(f"mlrl train {CONFIG.relative_to(ROOT)} (2 workers): median "
              f"{statistics.median(walls):.1f} s of {len(walls)}")


if __name__ == "__main__":
    main()
