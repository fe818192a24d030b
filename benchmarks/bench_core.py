"""Speed of the MLRL core on the capture task (issue 2).

Measures, in one run, steps per second of
  - the compiled loop (numba engine), one core,
  - the numpy reference (all runs batched, one Python iteration per step),
  - a plain per-step Python loop of the same learner (tests/plain_capture.py),
and prints the ratios against the plain loop, each the median of several repetitions (the
machine is shared and noisy). With --paper it also times `mlrl train configs/capture/paper.yaml`
end to end (all five learners, 100 seeds x 20,000 trials, 2 workers).

    python benchmarks/bench_core.py [--repeats 5] [--paper]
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

from mlrl_cli.core.spec import LayerSpec, TDLearnerConfig  # noqa: E402
from mlrl_cli.tasks.capture.config import CaptureTask  # noqa: E402
from mlrl_cli.tasks.capture.run import run_capture  # noqa: E402
from mlrl_cli.tasks.capture.streams import draw_block, run_generators  # noqa: E402
from tests.plain_capture import PlainLearner, run_trial  # noqa: E402

TASK = CaptureTask()
MLRL = TDLearnerConfig(kind="td", layers=[LayerSpec(inputs={"x": 4, "y": 100}),
                                          LayerSpec(inputs={"x": 4, "y": 100, "ydot": 2})])


def engine_rate(engine: str, seeds: int, trials: int) -> float:
    start = time.perf_counter()
    result = run_capture(TASK, MLRL, list(range(seeds)), trials, [], engine)
    elapsed = time.perf_counter() - start
    return result.steps.sum() / elapsed


def plain_rate(trials: int) -> float:
    spec = TASK.model_dump()
    draws = draw_block([run_generators(0)], trials, TASK.steps_per_trial)
    learner = PlainLearner([(dict(l.inputs), l.weight, l.step_size) for l in MLRL.layers],
                           MLRL.bias, MLRL.epsilon, MLRL.gamma, MLRL.target, spec)
    start = time.perf_counter()
    steps = sum(run_trial(spec, learner, None, draws.sign_u[0, k], draws.noise[0, k],
                          draws.policy[0, k])[1] for k in range(trials))
    return steps / (time.perf_counter() - start)


def median_of(fn, repeats: int) -> float:
    return statistics.median(fn() for _ in range(repeats))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--paper", action="store_true", help="also time mlrl train paper.yaml")
    args = parser.parse_args()

    run_capture(TASK, MLRL, [0], 10, [], "numba")  # compile, or load numba's cache
    plain = median_of(lambda: plain_rate(300), args.repeats)
    numpy_ = median_of(lambda: engine_rate("numpy", 100, 100), args.repeats)
    numba_ = median_of(lambda: engine_rate("numba", 100, 2000), args.repeats)
    print(f"MLRL (2 layers) on the capture task, sigma^2 = {TASK.agent_var}, median of {args.repeats}")
    print(f"{'engine':<22}{'steps/s':>14}{'ns/step':>10}{'x plain':>10}")
    for name, rate in (("plain Python loop", plain), ("numpy batched (R=100)", numpy_),
                       ("numba, one core", numba_)):
        print(f"{name:<22}{rate:>14,.0f}{1e9 / rate:>10.0f}{rate / plain:>10.1f}")
    if args.paper:
        walls = []
        for _ in range(max(1, args.repeats // 2)):
            with tempfile.TemporaryDirectory() as out:
                start = time.perf_counter()
                subprocess.run([sys.executable, "-m", "mlrl_cli.cli", "train",
                                str(ROOT / "configs/capture/paper.yaml"), "--out", out],
                               check=True, capture_output=True, cwd=ROOT)
                walls.append(time.perf_counter() - start)
        wall = statistics.median(walls)
        print(f"mlrl train configs/capture/paper.yaml (2 workers, 100M steps): {wall:.1f} s wall "
              f"(median of {len(walls)}; target <= 30 s)")


if __name__ == "__main__":
    main()
