"""Crashes per reset of the guiding task's full pipeline (issue 20), for checking the next
change to the world or its compiled step.

Each child process runs `run_guiding` (the experiment's own loop: GuidingEnv, its compiled
primitives and camera, the MLRL learner of configs/guiding/smoke.yaml) on short trials, so that
it resets the world as often as it can, while a second thread keeps the cyclic collector
running (what a progress bar or a reader thread does in a real run, at its worst) and glibc
fills freed memory with a byte (MALLOC_PERTURB_), so that a use after free shows at once
instead of one time in thousands (after one calm trial of its own that loads numba's kernels:
under the collecting thread that loading alone took a minute or more). A child that dies
counts one crash; its signal is reported.
The figure is crashes per reset over all children, with a 95% upper bound (the rule of three
when there is none).

    python benchmarks/stress_guiding.py [--children 4] [--trials 200] [--time-limit 3] [--calm]

--calm runs without the collecting thread and with freed memory left as it is: the odds of an
ordinary run. Before issue 20's fix, the default settings crashed every child within a second.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time

from rich.console import Console
from rich.progress import Progress
from rich.table import Table

CHILD = """
import gc, sys, threading
from mlrl_cli.config import load_experiment
from mlrl_cli.tasks.guiding.run import run_guiding
cfg = load_experiment("configs/guiding/smoke.yaml", ["task.time_limit={limit}"])
stop = False
def collect():
    while not stop:
        gc.collect()
thread = threading.Thread(target=collect, daemon=True)
# numba's kernels loaded (or compiled) first, calm: the collector's thread holds the GIL through
# each whole collection, and the loading is not what is stressed (the resets are)
run_guiding(cfg.task, cfg.learners["sarsa1"], [{seed} + 100_000], 1)
if {hostile}:
    thread.start()
result = run_guiding(cfg.task, cfg.learners["sarsa1"], [{seed}], {trials})
stop = True
print("resets", {trials}, "steps", int(result.steps.sum()))
"""


def run_child(seed: int, args) -> tuple[int, int, int]:
    """(return code, resets done, primitives taken) of one child."""
    env = dict(os.environ)
    if not args.calm:
        env["MALLOC_PERTURB_"] = "165"
    code = CHILD.format(limit=args.time_limit, hostile=not args.calm, seed=seed, trials=args.trials)
    done = subprocess.run([sys.executable, "-X", "faulthandler", "-c", code], env=env,
                          capture_output=True, text=True, cwd=os.path.dirname(os.path.dirname(
                              os.path.abspath(__file__))))
    words = done.stdout.split()
    if done.returncode == 0 and words[:1] == ["resets"]:
        return 0, int(words[1]), int(words[3])
    if done.returncode > 0:    # an error, not a crash: the benchmark itself is wrong
        sys.exit(f"child {seed} failed: {(done.stderr.strip().splitlines() or ['?'])[-1]}")
    return done.returncode, 0, 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--children", type=int, default=4, help="child processes, one after another")
    ap.add_argument("--trials", type=int, default=200, help="trials (resets) per child")
    ap.add_argument("--time-limit", type=float, default=3.0, help="simulated seconds per trial")
    ap.add_argument("--calm", action="store_true", help="no collecting thread, no MALLOC_PERTURB_")
    args = ap.parse_args()
    console = Console()
    rows, start = [], time.perf_counter()
    with Progress(console=console) as progress:
        bar = progress.add_task("children", total=args.children)
        for seed in range(args.children):
            rows.append(run_child(seed, args))
            progress.advance(bar)
    crashes = [rc for rc, _, _ in rows if rc != 0]
    # a crashed child's resets are not known; count it as its full share
    resets = sum(n for _, n, _ in rows) + len(crashes) * args.trials
    table = Table(title=f"guiding pipeline stress ({'calm' if args.calm else 'hostile'}, "
                        f"{time.perf_counter() - start:.0f} s)")
    for col in ("children", "resets", "primitives", "crashes", "signals", "crashes per reset"):
        table.add_column(col, justify="right")
    signals = ", ".join(sorted({signal.Signals(-rc).name if rc < 0 else f"exit {rc}"
                                for rc in crashes})) or "-"
    rate = f"{len(crashes) / resets:.2g}" if crashes else f"0 (< {3 / resets:.1g}, 95%)"
    table.add_row(str(args.children), f"{resets:,}", f"{sum(p for _, _, p in rows):,}",
                  str(len(crashes)), signals, rate)
    console.print(table)


if __name__ == "__main__":
    main()
