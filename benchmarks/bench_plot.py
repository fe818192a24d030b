"""Time and peak memory of `mlrl plot` (issue 12): the paper's results and the sigma sweep.

Runs `mlrl plot RESULTS --out <temp>` in a fresh process per repetition and reports the median
wall time and the median peak resident memory. The peak is wait4's ru_maxrss: the largest of the
process and of the descendants it waited for (the figure workers, which `mlrl plot` joins), not
their sum. With --baseline DIR (a checkout of another commit, e.g. `git archive main | tar -x -C
DIR`) it runs the same with that code, alternating with this one, and prints the ratios: the
machine is shared and noisy, so compare in one run. The load average is printed before and
after. --workers N is passed to this code's `mlrl plot` (not the baseline's).

    python benchmarks/bench_plot.py --paper results/capture-paper \\
        --sweep results/capture-sigma-sweep [--repeats 3] [--baseline DIR] [--workers N]

Targets: the paper's results <= 3 s; the sigma sweep (50 M rows) <= 1 GB peak.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def plot_once(code: Path, results: Path, extra: list[str] = ()) -> tuple[float, float]:
    """(wall s, peak resident MB) of one `mlrl plot` run by the code in `code`."""
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "mlrl_cli.cli", "plot", str(results),
                                 "--out", out, *extra], cwd=code, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
        err = proc.stderr.read().decode()
        proc.stderr.close()
        if status != 0:
            raise SystemExit(f"mlrl plot {results} failed ({code}): {err.strip()[-500:]}")
    return wall, usage.ru_maxrss / 1024  # ru_maxrss is in KB on Linux


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--paper", type=Path, default=ROOT / "results/capture-paper")
    parser.add_argument("--sweep", type=Path, default=ROOT / "results/capture-sigma-sweep")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline", type=Path, default=None,
                        help="a checkout of the code to compare with")
    parser.add_argument("--workers", type=int, default=None,
                        help="mlrl plot --workers N for this code (default: its default)")
    args = parser.parse_args()
    codes = {"this": ROOT} | ({"baseline": args.baseline.resolve()} if args.baseline else {})
    extra = {"this": [] if args.workers is None else ["--workers", str(args.workers)]}
    print("load average (1, 5, 15 min) before: " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    # absolute: each code's `mlrl plot` runs in its own folder
    for name, results in (("paper", args.paper.resolve()), ("sigma sweep", args.sweep.resolve())):
        runs: dict[str, list[tuple[float, float]]] = {c: [] for c in codes}
        for _ in range(args.repeats):
            for code, path in codes.items():
                runs[code].append(plot_once(path, results, extra.get(code, [])))
        row = {}
        for code, got in runs.items():
            wall = statistics.median(w for w, _ in got)
            peak = statistics.median(m for _, m in got)
            row[code] = (wall, peak)
            print(f"mlrl plot {name} ({code} code): {wall:.2f} s wall, {peak:,.0f} MB peak "
                  f"(median of {args.repeats})")
        if "baseline" in row:
            (w, m), (bw, bm) = row["this"], row["baseline"]
            print(f"  this / baseline: time {w / bw:.2f}, peak memory {m / bm:.2f}")
    print("load average (1, 5, 15 min) after: " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    print("targets: paper <= 3 s; sigma sweep <= 1,000 MB peak")


if __name__ == "__main__":
    main()
