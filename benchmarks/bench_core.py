"""Speed of the MLRL core on the capture task (issues 2 and 12).

Measures, in one run, each the median of several repetitions (the machine is shared and noisy):
  - the compiled loop (numba engine), one core: the kernel alone, the draws of its random
    numbers, and the two together as `mlrl train` runs them (one draw of a seed block for all
    five learners of paper.yaml, so a learner's step carries a fifth of the draws);
  - the numpy reference (all runs batched, one Python iteration per step);
  - a plain per-step Python loop of the same learner (tests/plain_capture.py),
and prints ns per step and the ratios against the plain loop. With --paper it also times
`mlrl train configs/capture/paper.yaml` end to end (five learners, 100 seeds x 20,000 trials)
on 2 workers and on 1.

    python benchmarks/bench_core.py [--repeats 5] [--paper]

Targets (issue 12): the kernel with its draws <= 60 ns per step; paper.yaml <= 4.0 s wall on
2 workers and <= 6.5 s on 1 (on an idle 2-core machine).
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mlrl_cli.core.learner import MLRL as Learner  # noqa: E402
from mlrl_cli.core.spec import LayerSpec, TDLearnerConfig  # noqa: E402
from mlrl_cli.tasks.capture import run  # noqa: E402
from mlrl_cli.tasks.capture.config import CaptureTask  # noqa: E402
from mlrl_cli.tasks.capture.streams import draw_block, run_generators  # noqa: E402
from tests.plain_capture import PlainLearner, run_trial  # noqa: E402

TASK = CaptureTask()
MLRL = TDLearnerConfig(kind="td", layers=[LayerSpec(inputs={"x": 4, "y": 100}),
                                          LayerSpec(inputs={"x": 4, "y": 100, "ydot": 2})])
SHARING = 5  # learners of paper.yaml stepping through one draw of a seed block


def compiled_ns(seeds: int, trials: int) -> tuple[float, float]:
    """(kernel ns per step, draws ns per step) of MLRL over `seeds` x `trials`, 10 seeds a block
    as paper.yaml's units, BLOCK_TRIALS trials a draw as run_captures does."""
    kernel = draws = 0.0
    steps = 0
    for first in range(0, seeds, 10):
        gens = [run_generators(s) for s in range(first, first + 10)]
        learner = Learner.from_config(MLRL, len(gens), 3)
        compiled = run._compiled_arguments(TASK, learner)
        for start in range(0, trials, run.BLOCK_TRIALS):
            t0 = time.perf_counter()
            block = draw_block(gens, min(run.BLOCK_TRIALS, trials - start), TASK.steps_per_trial)
            t1 = time.perf_counter()
            out = run._run_td_numba(learner, compiled, block)
            kernel += time.perf_counter() - t1
            draws += t1 - t0
            steps += int(out[1].sum())
    return 1e9 * kernel / steps, 1e9 * draws / steps


def numpy_rate(seeds: int, trials: int) -> float:
    start = time.perf_counter()
    result = run.run_capture(TASK, MLRL, list(range(seeds)), trials, [], "numpy")
    return result.steps.sum() / (time.perf_counter() - start)


def plain_rate(trials: int) -> float:
    spec = TASK.model_dump()
    draws = draw_block([run_generators(0)], trials, TASK.steps_per_trial)
    learner = PlainLearner([(dict(l.inputs), l.weight, l.step_size) for l in MLRL.layers],
                           MLRL.bias, MLRL.epsilon, MLRL.gamma, MLRL.target, spec)
    start = time.perf_counter()
    steps = sum(run_trial(spec, learner, None, draws.sign_u[0, k], draws.noise[0, k],
                          draws.policy[0, k])[1] for k in range(trials))
    return steps / (time.perf_counter() - start)


def train_wall(workers: int) -> float:
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "mlrl_cli.cli", "train",
                        str(ROOT / "configs/capture/paper.yaml"), "--out", out,
                        "--workers", str(workers)], check=True, capture_output=True, cwd=ROOT)
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--paper", action="store_true", help="also time mlrl train paper.yaml")
    args = parser.parse_args()

    run.run_capture(TASK, MLRL, [0], 10, [], "numba")  # compile, or load numba's cache
    plain = 1e9 / statistics.median(plain_rate(300) for _ in range(args.repeats))
    numpy_ = 1e9 / statistics.median(numpy_rate(100, 100) for _ in range(args.repeats))
    measured = [compiled_ns(20, 4000) for _ in range(args.repeats)]
    kernel = statistics.median(k for k, _ in measured)
    draws = statistics.median(d for _, d in measured)
    print(f"MLRL (2 layers) on the capture task, sigma^2 = {TASK.agent_var}, median of {args.repeats}")
    print(f"{'':<46}{'ns/step':>10}{'x plain':>10}")
    rows = (("plain Python loop", plain), ("numpy batched (R=100)", numpy_),
            ("numba kernel alone, one core", kernel), ("draws alone (one learner's)", draws),
            ("numba kernel + draws, one learner", kernel + draws),
            (f"numba kernel + draws shared by {SHARING} learners", kernel + draws / SHARING))
    for name, ns in rows:
        print(f"{name:<46}{ns:>10.1f}{plain / ns:>10.1f}")
    print("target: kernel + draws <= 60 ns per step")
    if args.paper:
        n = max(1, args.repeats // 2)
        for workers, target in ((2, 4.0), (1, 6.5)):
            wall = statistics.median(train_wall(workers) for _ in range(n))
            print(f"mlrl train configs/capture/paper.yaml, {workers} worker{'s' * (workers > 1)}: "
                  f"{wall:.1f} s wall (median of {n}; target <= {target} s)")


if __name__ == "__main__":
    main()
