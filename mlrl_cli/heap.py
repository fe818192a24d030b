"""The heap of a command: the cyclic garbage collector paused during start-up, then what
start-up built frozen; and at the end, an exit that does not tear the heap down.

Start-up (the imports of pandas, numba and matplotlib, the config, the plan, reading results)
builds a few hundred thousand long-lived objects and next to no garbage. With the collector on,
it walks them again and again as they pile up: about 0.2 s of the 1.5 s before `mlrl train`
forks its workers (issue 12). So `mlrl train`, `sweep` and `plot` pause it (`start_up`), and
`resume`, once start-up is over (before any task kind works: its preparation, the warm-up, the
units; once a figure worker has made its imports), freezes what start-up built (`gc.freeze`:
the collector never walks those objects again, so neither it nor forked workers' collections
touch their pages, which a copy-on-write fork would otherwise copy) and turns it back on.
No physics, images or compiling runs with the collector paused: only imports, planning and
reading. This is the pattern the `gc` module's documentation gives for a process that forks
workers. Outside the CLI (a Python caller of `run_plan`), nothing here changes the collector.

At exit, the interpreter frees its objects one by one (numba's and llvmlite's types, pyarrow,
the config): 0.1-0.15 s after every command has done its work. `exit_now`, which only the
`mlrl` entry point calls, ends the process as the interpreter would, threads joined and exit
handlers run, but without that teardown (Instagram's `atexit.register(os._exit, 0)`, made to
keep the exit code and every other handler).
"""
from __future__ import annotations

import atexit
import gc
import os
import sys
import threading
from contextlib import contextmanager

_paused = False


@contextmanager
def start_up():
    """The collector paused for the block, unless `resume` ended the pause sooner (as run_plan
    does before any task kind works); never left off after the block, whatever ends it."""
    pause()
    try:
        yield
    finally:
        resume()


def pause() -> None:
    """Pause the collector (if it is on) until `resume`."""
    global _paused
    if gc.isenabled():
        gc.disable()
        _paused = True


def resume() -> None:
    """Freeze what was built while paused and turn the collector back on; else nothing."""
    global _paused
    if _paused:
        gc.freeze()
        gc.enable()
        _paused = False


def exit_now(code=0):
    """End the process with `code` (as SystemExit reads it: None is 0, a number itself, any
    other value printed to stderr and 1) the way the interpreter's finalisation begins, then
    stop before it frees the objects: threading's own shutdown (its exit callbacks, such as
    concurrent.futures', then every thread that is not a daemon joined), every exit handler
    (pools, Dask clients, coverage), stdout and stderr flushed, then os._exit. The two private
    calls are the ones Py_FinalizeEx makes, in its order. (What it skips is the freeing: a file
    object left open and unflushed loses its buffer, where the interpreter would flush it on
    freeing it; mlrl writes every file in a `with`.) Ctrl-C while threads are joined ends the
    process with 130, as an interrupted run does."""
    if code is not None and not isinstance(code, int):
        print(code, file=sys.stderr)
        code = 1
    try:
        threading._shutdown()
        atexit._run_exitfuncs()
    except KeyboardInterrupt:
        code = 130
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more can reach it
            pass
    os._exit(code or 0)
