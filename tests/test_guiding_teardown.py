"""Issue 20: a guiding world is torn down by its owner, never by a collection in another thread.

The crash it fixes: the world kept chipmunk's space pointer apart from its pymunk Space, so
when a trial's world was dropped at reset the space's finalizer ran after the bodies, shapes
and joints had become cyclic garbage; a collection in another thread (cffi releases the GIL
around every chipmunk call) freed bodies the finalizer was still removing (SIGSEGV or
chipmunk's abort, at reset). The subprocess test reproduces that race on purpose: a second
thread collecting without pause, glibc filling freed memory (MALLOC_PERTURB_) so a use after
free shows at once. On the code before the fix it died in 4 runs of 4, within 1 s of resets.
"""
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from mlrl_cli.tasks.guiding.config import GuidingTask
from mlrl_cli.tasks.guiding.env import GuidingEnv

TASK = dict(time_limit=60.0)

RACE = textwrap.dedent("""
    import gc, threading
    from mlrl_cli.tasks.guiding.config import GuidingTask
    from mlrl_cli.tasks.guiding.env import GuidingEnv
    env = GuidingEnv(GuidingTask(time_limit=60.0))
    env.reset(seed=0)
    stop = False
    def collect():
        while not stop:
            gc.collect()
    thread = threading.Thread(target=collect)
    thread.start()
    for i in range({resets}):
        env.reset()
        if i % 10 == 0:
            env.step(i % 8)
    stop = True
    thread.join()
    print("resets done")
""")


def test_resets_survive_a_collecting_thread():
    env = dict(os.environ, MALLOC_PERTURB_="165")
    done = subprocess.run([sys.executable, "-X", "faulthandler", "-c", RACE.format(resets=300)],
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "resets done" in done.stdout


def test_reset_tears_the_last_world_down():
    env = GuidingEnv(GuidingTask(**TASK))
    env.reset(seed=1)
    old = env.world
    env.reset()
    assert old is not env.world
    assert old.chipmunk is None    # its addresses forgotten
    assert not old.space.bodies and not old.space.shapes and not old.space.constraints
    env.close()
    assert env.world is None


def test_a_closed_world_refuses_compiled_calls():
    env = GuidingEnv(GuidingTask(**TASK))
    env.reset(seed=2)
    chipmunk = env.world.chipmunk
    env.world.close()
    env.world.close()     # idempotent
    assert chipmunk.closed and not any(chipmunk.handles[0].tolist())
    with pytest.raises(RuntimeError, match="closed"):
        chipmunk.use(np.random.default_rng(0))


def test_teardown_changes_no_trajectory():
    """The next trial's world is built as before: two envs, one whose worlds are torn down
    at reset (now always), one where the old worlds are kept alive, step the same."""
    a, b = GuidingEnv(GuidingTask(**TASK)), GuidingEnv(GuidingTask(**TASK))
    kept = []
    b._close_world = lambda: kept.append(b.world)
    a.reset(seed=3)
    b.reset(seed=3)
    for trial in range(3):
        for action in (0, 1, 5, 6):
            oa, *_ = a.step(action)
            ob, *_ = b.step(action)
            assert np.array_equal(oa, ob)
        assert a.world.state.tolist() == b.world.state.tolist()
        a.reset()
        b.reset()
