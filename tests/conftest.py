"""Before the suite's workers start: numba's on-disk cache filled once.

Every kernel is compiled with `cache=True`, so a process loads it from `__pycache__` when an
earlier one compiled it. On a fresh checkout (CI) the cache is empty, and the two test workers
and the `mlrl` commands they start, all starting at once, each compiled the same kernels (a
capture learner's shape about 15 s, the guiding world's about a minute). Here, before xdist
starts its workers, two chains of tiny `mlrl train` runs of the shipped configs (one a core)
compile the kernels most tests use once; the tests then load them. On a warm cache the chains
cost a few seconds. Only the suite's controller does it (not each worker), only for the whole
suite (`pytest` without paths, as CI runs it) and only on more than one worker: a run of some
tests, or `-n 0`, starts at once. Measured on a fresh checkout (2 cores): 11:29 without it, 10:55
with it (90 s of it the chains); the suite's CPU 1,320 s and 1,256 s.
"""
from __future__ import annotations

import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--workers", "1", "--checkpoint", "0"]
CAPTURE = ["--set", "seeds=1", "--set", "trials=2", "--set", "dominance_snapshots=[2]",
           "--set", "dominance_maps=[2]"]
GYM = ["--set", "seeds=1", "--set", "trials=2"]
GUIDING = ["--set", "seeds=1", "--set", "trials=1", "--set", "task.time_limit=5"]
# the capture loop's shape of two tables on three features with Q-learning, which several
# tests use (test_capture_core's mlrl_q, test_traces at lambda = 0, the q-tiles digests): run
# after the paper config's kernels are cached, on the chain that ends first (its traced twin
# too made this chain the longer by 15 s, more than it saved)
CAPTURE_Q = [*CAPTURE, "--set", "learners.mlrl.target=q_learning"]
CHAINS = [
    [("configs/capture/paper.yaml", CAPTURE), ("configs/pomdp/tiger.yaml", GYM),
     ("configs/gym/mountaincar-tiles.yaml", GYM)],
    [("configs/gym/cliffwalking.yaml", GYM), ("configs/guiding/smoke.yaml", GUIDING),
     ("configs/capture/paper.yaml", CAPTURE_Q)],
]
"""Two chains of (config, --set options), each run in order, the two side by side."""


def _chain(runs, folder: Path) -> list[list[str]]:
    """The commands of one chain (argument lists): `mlrl train` of each config into `folder`."""
    return [[sys.executable, "-m", "mlrl_cli", "train", str(ROOT / config), "--out",
             str(folder / Path(config).stem), *TINY, *options] for config, options in runs]


def _run_chain(commands) -> subprocess.Popen:
    script = " && ".join(shlex.join(c) for c in commands)     # POSIX quoting for sh
    return subprocess.Popen(["/bin/sh", "-c", script], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session):
    config = session.config
    workers = getattr(config.option, "numprocesses", None)
    whole = config.args_source == pytest.Config.ArgsSource.TESTPATHS
    if hasattr(config, "workerinput") or not whole or not workers or workers == 1:
        return
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="mlrl-warm-") as tmp:
        chains = [_run_chain(_chain(runs, Path(tmp) / str(i))) for i, runs in enumerate(CHAINS)]
        errors = [p.communicate()[1] for p in chains]
    failed = [e for p, e in zip(chains, errors) if p.returncode]
    # a chain that fails compiles less: the tests then compile the rest, and say what failed
    last = failed[0].strip().splitlines()[-1:] if failed else []
    note = f"; a warm-up chain failed: {last[0] if last else 'no message'}" if failed else ""
    reporter = config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_line(f"numba's cache warmed in {time.monotonic() - start:.0f} s{note}")


# modules whose tests take the longest (20-65 s each on a fresh checkout: docs run as written,
# capture shapes compiled), moved to the front of the collection, whole, so that xdist hands
# them out first and the suite's tail is made of short tests: a long one there leaves the other
# worker idle for its length
SLOW_FIRST = ("test_readme", "test_docs_python_api", "test_tiles", "test_traces",
              "test_capture_core", "test_same_bytes")


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(SLOW_FIRST)}
    items.sort(key=lambda item: rank.get(Path(str(item.fspath)).stem, len(rank)))   # stable
