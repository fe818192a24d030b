"""Parallel speed-up of `mlrl sweep` (issue 3): a slice of the sigma sweep on 1 and 2 workers.

Runs the same slice alternately with --workers 1 and --workers 2 into fresh folders, takes the
median wall time of each over several repetitions, and prints the ratio (target: 2 workers take
at most 0.6 of the time of 1 on a 2-core machine). It also checks the two wrote the same bytes.

    python benchmarks/bench_sweep.py [--repeats 3] [--seeds 40]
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
SWEEP = ROOT / "configs/capture/sigma-sweep.yaml"


def run(out: Path, workers: int, seeds: int) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "mlrl_cli.cli", "sweep", str(SWEEP), "--out", str(out),
                    "--workers", str(workers), "--set", f"seeds={seeds}"],
                   check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - start


def parts(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("part-*.parquet"))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seeds", type=int, default=40, help="seeds per learner and point")
    args = parser.parse_args()
    times: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeats):
            for workers in (1, 2):
                out = Path(tmp) / f"w{workers}-{rep}"
                times[workers].append(run(out, workers, args.seeds))
        same = parts(Path(tmp) / "w1-0") == parts(Path(tmp) / "w2-0")
    one, two = statistics.median(times[1]), statistics.median(times[2])
    steps = "5 sigma^2 x 5 learners x %d seeds x 20,000 trials" % args.seeds
    print(f"sigma sweep slice ({steps}), median of {args.repeats}")
    print(f"  --workers 1: {one:.1f} s   --workers 2: {two:.1f} s   ratio 2/1: {two / one:.2f} "
          f"(target <= 0.6)   same bytes: {same}")


if __name__ == "__main__":
    main()
