"""The cyclic garbage collector during a command's start-up: paused, then what start-up built frozen.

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
"""
from __future__ import annotations

import gc
from contextlib import contextmanager

_paused = False


@contextmanager
def start_up():
    """The collector paused for the block, unless `resume` ended the pause sooner (as a run
    does when its first unit starts); never left off after the block, whatever ends it."""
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
