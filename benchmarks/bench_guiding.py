"""Speed of the guiding task's world (issue 5): its real-time factor.

Real-time factor = simulated seconds per wall-clock second, on one core, with the camera image
and the full pre-processing at every decision (the end of every primitive) and the searches'
quick looks. The guiding robot takes uniformly random primitives, the predictor's training
regime (paper: 10 hours of simulated time); episodes run to the time limit or success. Each
repetition simulates --seconds; the figure is the median over --repeats. With --profile it
prints the hottest functions of one repetition instead.

    python benchmarks/bench_guiding.py [--repeats 5] [--seconds 3600] [--profile]
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

# one core: no thread pools anywhere (set before numpy / OpenCV load)
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(var, "1")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cv2  # noqa: E402

from mlrl_cli.envs.guiding.env import GuidingEnv  # noqa: E402
from mlrl_cli.envs.guiding.world import Pose  # noqa: E402

PAPER_TRAINING = 10 * 3600.0   # s of simulated time the predictor trains for (paper)


def simulate(seconds: float, seed: int, near: bool = False) -> tuple[float, float, int]:
    """(simulated s, wall s, decisions) of random primitives for about `seconds`; with near,
    each episode starts with the guiding robot 0.5 m from the guided robot, facing it (the
    costlier regime: IR rays and body gaps then matter every step)."""
    env = GuidingEnv()
    env.action_space.seed(seed)
    simulated, decisions = 0.0, 0
    start = time.perf_counter()
    episode = 0
    while simulated < seconds:
        env.reset(seed=seed * 1000 + episode)
        if near:
            g = env.world.guided.pose
            a = env.np_random.uniform(-math.pi, math.pi)
            env.place(g, Pose(g.x + 0.5 * math.cos(a), g.y + 0.5 * math.sin(a), a + math.pi))
        episode += 1
        done = False
        while not done and simulated < seconds:
            _, _, term, trunc, info = env.step(env.action_space.sample())
            simulated += info["dt"]
            decisions += 1
            done = term or trunc
    return simulated, time.perf_counter() - start, decisions


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=3600.0, help="simulated s per repetition")
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    simulate(30.0, 99)     # compile the numba kernels or load their cache
    if args.profile:
        import cProfile
        import pstats
        cProfile.run(f"simulate({args.seconds}, 0)", "/tmp/bench_guiding.prof")
        pstats.Stats("/tmp/bench_guiding.prof").sort_stats("tottime").print_stats(20)
        return
    print("guiding task, random primitives, camera + perception at every decision, one core")
    for near, what in ((False, "random starts"), (True, "starts 0.5 m from the guided robot")):
        runs = [simulate(args.seconds, k, near) for k in range(args.repeats)]
        rtfs = [sim / wall for sim, wall, _ in runs]
        rtf = statistics.median(rtfs)
        per_decision = statistics.median(wall / n for _, wall, n in runs)
        print(f"{what}: real-time factor {rtf:,.0f} (median of {args.repeats} x "
              f"{args.seconds:.0f} simulated s; runs {', '.join(f'{r:,.0f}' for r in rtfs)}; "
              f"target >= 1,000)")
        print(f"    {per_decision * 1e6:.0f} us per decision; the paper's 10 h of predictor "
              f"training: {PAPER_TRAINING / rtf:.1f} s (target < 40 s)")


if __name__ == "__main__":
    main()
