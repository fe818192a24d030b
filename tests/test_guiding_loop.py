"""The compiled physics loop of a primitive (Controller.run) against its Python forms, exactly.

Between two camera looks a primitive's physics steps run as one compiled loop: the guided
robot's rules, the guiding robot's control and chipmunk's C functions called by address. Each
piece is held to the Python it replaced, bit for bit, and the whole loop to the per-step path
that `on_physics_step` keeps (itself held to pymunk's public API in test_guiding_compiled).
"""
from __future__ import annotations

import hashlib
import math
import subprocess
import sys

import numpy as np
import pytest
from numba import njit

from mlrl_cli.tasks.guiding import guided as mind
from mlrl_cli.tasks.guiding.chipmunk import (ANGLE_AT, NEXT_DOUBLE, POSITION_AT, RANDOM_STATE,
                                             SPIN_AT, VELOCITY_AT, call_double)
from mlrl_cli.tasks.guiding.config import GuidingTask
from mlrl_cli.tasks.guiding.env import GuidingEnv
from mlrl_cli.tasks.guiding.geometry import py_hypot
from mlrl_cli.tasks.guiding.perception import COLOURS, _blob_of, blob_nb
from mlrl_cli.tasks.guiding.primitives import (Controller, Estimates, _guided_estimate_nb,
                                               look_constants, update_estimates)
from mlrl_cli.tasks.guiding.world import (N_STATE, GuidingWorld, Pose, guided_command_nb,
                                          physics_step_nb)
from tests.test_guiding_compiled import random_pair, random_scene

TASK = GuidingTask()
S = TASK.arena.size


def snapshot(w: GuidingWorld):
    return w.guided.pose, w.guiding.pose, w.neck, w.ir, w.fleeing, w.random_turn, w.steps


# -- the pieces ---------------------------------------------------------------------------------
# The compiled helpers here are not cached: numba's cache tracks a function's own file only,
# so a cached helper would keep the inlined code of an older world.py or primitives.py.

@njit
def hypot_all(xy):
    out = np.empty(len(xy))
    for k in range(len(xy)):
        out[k] = py_hypot(xy[k, 0], xy[k, 1])
    return out


@njit
def libm_hypot_all(xy):
    return np.hypot(xy[:, 0], xy[:, 1])


def test_py_hypot_is_cpythons_hypot_bit_for_bit():
    rng = np.random.default_rng(0)
    n = 100_000
    xy = np.concatenate([
        rng.uniform(-3, 3, (n, 2)),                                            # the arena's scale
        rng.normal(size=(n, 2)) * 10.0 ** rng.integers(-300, 300, (n, 2)),     # every exponent
        rng.uniform(-1, 1, (1000, 2)) * 1e-310,                                # subnormals
    ])
    special = [0.0, -0.0, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 1.0, 3.0,
               math.inf, -math.inf, math.nan]
    xy = np.concatenate([xy, [(a, b) for a in special for b in special]])
    want = np.array([math.hypot(a, b) for a, b in xy.tolist()])
    got = hypot_all(xy)
    np.testing.assert_array_equal(got, want)       # NaN where NaN; inf where inf
    assert np.array_equal(np.signbit(got), np.signbit(want))
    # the C library's hypot, what np.hypot compiles to, is not CPython's: the twin is needed
    assert (libm_hypot_all(xy[:n]) != want[:n]).sum() > 50


def test_avoidance_and_field_velocity_equal_their_python_forms():
    rng = np.random.default_rng(1)
    k = mind.rule_constants(TASK)
    for bits in range(16):
        hits = tuple(bool(bits >> r & 1) for r in range(4))
        for turn in (1.0, -1.0):
            want = mind.avoidance(TASK, hits, turn)
            got = mind.avoidance_nb(*hits, turn, k)
            assert got == ((False, 0.0, 0.0) if want is None else (True, *want))
    cx, cy = TASK.centre
    for x, y, fx, fy in rng.uniform(0, S, (3000, 4)).tolist():
        for px, py in ((x, y), (cx + (x - cx) * 0.02, cy + (y - cy) * 0.02)):   # near c too
            assert mind.field_velocity_nb(px, py, False, fx, fy, k) == mind.field_velocity(TASK, px, py, None)
            assert mind.field_velocity_nb(px, py, True, fx, fy, k) == mind.field_velocity(TASK, px, py, (fx, fy))


@njit
def draws(cp, n):
    out = np.empty(n)
    for k in range(n):
        out[k] = call_double(cp[NEXT_DOUBLE], cp[RANDOM_STATE])
    return out


def test_the_random_source_is_the_generators_stream():
    """Compiled draws through the bit generator's next_double are Generator.random()'s, and
    advance its state: the Python draws after them go on where they stopped."""
    w = GuidingWorld(TASK, Pose(1.0, 1.0, 0.0), Pose(2.0, 2.0, 0.0))
    rng, twin = np.random.default_rng(7), np.random.default_rng(7)
    np.testing.assert_array_equal(draws(w.chipmunk.use(rng), 500), twin.random(500))
    assert rng.random() == twin.random()
    np.testing.assert_array_equal(draws(w.chipmunk.use(rng), 3), twin.random(3))
    other, other_twin = np.random.default_rng(8), np.random.default_rng(8)   # a new generator
    np.testing.assert_array_equal(draws(w.chipmunk.use(other), 3), other_twin.random(3))


@njit
def guided_command_of(s, cp, wk, rk, static_a, static_b):
    return guided_command_nb(s[0], s[1], s[2], s[3], s[4], s[5], s[6], cp, wk, rk, static_a, static_b)


def test_guided_command_equals_the_worlds():
    rng = np.random.default_rng(2)
    seen = set()
    for trial in range(1500):
        g, q = random_pair(rng, near=trial % 2 == 0)
        w = GuidingWorld(TASK, g, q)
        w.random_turn = [0.0, 1.0, -1.0][trial % 3]
        draw, twin = np.random.default_rng(trial), np.random.default_rng(trial)
        got = guided_command_of(np.array([*g, *q, w.random_turn]), w.chipmunk.use(draw),
                                w.world_constants, w.rule_constants, w._static_a, w._static_b)
        want = w.guided_command(twin)
        assert got == (*want, w.random_turn, *w.ir, w.fleeing), trial
        assert draw.random() == twin.random()             # as many draws taken
        seen.add((w.ir, w.fleeing))
    assert len(seen) > 10


@njit
def physics_steps(s, commands, cp, count, buf, wk, rk, static_a, static_b, out):
    for k in range(len(commands)):
        physics_step_nb(s, commands[k, 0], commands[k, 1], commands[k, 2], commands[k, 3], cp, count,
                        buf, wk, rk, static_a, static_b)
        out[k] = s


def test_physics_step_equals_step_driven():
    start = (Pose(1.2, 1.3, 0.4), Pose(1.2, 1.0, 1.6))       # close: contacts and avoidance
    fast, slow = GuidingWorld(TASK, *start), GuidingWorld(TASK, *start)
    cmd = np.random.default_rng(5).uniform(-1, 1, (400, 4)) * (0.2, 0.2, 3.0, 1.5)
    rng_fast, rng_slow = np.random.default_rng(4), np.random.default_rng(4)
    out = np.empty((len(cmd), N_STATE))
    cm = fast.chipmunk
    physics_steps(fast.save_state(), cmd, cm.use(rng_fast), cm.count, cm.buffer, fast.world_constants,
                  fast.rule_constants, fast._static_a, fast._static_b, out)
    for k, (vx, vy, omega, neck) in enumerate(cmd.tolist()):
        slow.step_driven(vx, vy, omega, neck, rng_slow)
        fast.state[:] = out[k]
        fast.load_state()
        assert snapshot(fast) == snapshot(slow), k
    assert rng_fast.random() == rng_slow.random()
    # and chipmunk's own bodies agree with the compiled state
    assert tuple(fast.guided.body.position) == fast.guided.pose[:2]


@pytest.mark.parametrize("field", [POSITION_AT, ANGLE_AT, VELOCITY_AT, SPIN_AT])
def test_a_batch_layout_other_than_expected_is_refused(field):
    w = GuidingWorld(TASK, Pose(1.0, 1.3, 0.2), Pose(2.0, 2.0, 0.0))
    w.chipmunk._check(w.guided.body, w.guided.control)        # as built: passes
    w.chipmunk.handles[field] += 1          # as if pymunk packed its fields otherwise
    with pytest.raises(RuntimeError, match="batch iterators"):
        w.chipmunk._check(w.guided.body, w.guided.control)


# -- the loop -----------------------------------------------------------------------------------

@pytest.mark.parametrize("index", range(8))
def test_controller_run_equals_steps(index):
    """Controller.run(n) against n Controller.step, from random states and estimates (a
    search's sweep before and after a look); the random turns drawn from the same stream."""
    rng = np.random.default_rng(100 + index)
    for trial in range(30):
        g, q, neck, est = random_scene(rng, trial)
        fast, slow = GuidingWorld(TASK, g, q, neck), GuidingWorld(TASK, g, q, neck)
        rng_fast, rng_slow = np.random.default_rng(trial), np.random.default_rng(trial)
        c_fast, c_slow = Controller(TASK, fast, est, index), Controller(TASK, slow, est, index)
        for n in (1, 9, 20):
            c_fast.run(n, rng_fast)
            for _ in range(n):
                c_slow.step(rng_slow)
            assert snapshot(fast) == snapshot(slow), (trial, n)
            u = rng.uniform(0, TASK.camera.width) if trial % 4 else 64.0
            c_fast.look(u)
            c_slow.look(u)
        assert rng_fast.random() == rng_slow.random()


@njit
def guided_estimate_of(stats, x, y, yaw, body_angle, lk):
    return _guided_estimate_nb(stats, x, y, yaw, body_angle, lk)


def test_quick_look_pieces_equal_their_python_forms():
    """blob_nb against _blob_of, and the quick look's estimate against update_estimates of
    Perception(..., cage=False), on rendered scenes: the guided robot near and far, its LEDs
    both, one or none in view, its body cut by the image's bottom."""
    env = GuidingEnv()
    per, lk = env.perception, look_constants(TASK)
    rng = np.random.default_rng(12)
    kinds = set()
    for k in range(400):
        x, y, yaw = *rng.uniform(0.3, S - 0.3, 2), rng.uniform(-math.pi, math.pi)
        d, b = rng.uniform(0.12, 1.6), rng.uniform(-0.6, 0.6)
        g = Pose(x + d * math.cos(yaw + b), y + d * math.sin(yaw + b), rng.uniform(-math.pi, math.pi))
        img = env.camera.render(x, y, yaw, g)
        q = per(img, cage=False)
        stats = per._stats.copy()
        for c, name in enumerate(COLOURS[:3]):
            blob = _blob_of(stats[c].tolist(), per._min_area[name])
            want = (False, 0.0, 0.0, 0) if blob is None else (True, blob.u, blob.v, blob.v_max)
            assert blob_nb(stats, c, per._min_area[name]) == want
        est = Estimates()
        body_angle = yaw - rng.uniform(-1.5, 1.5)
        update_estimates(TASK, est, q, (x, y, yaw), body_angle)
        got = guided_estimate_of(stats, x, y, yaw, body_angle, lk)
        assert got == ((False, 0.0, 0.0, 0.0) if est.guided is None else (True, *est.guided, est.guided_side)), k
        kinds.add((q.body is not None, q.led_front is not None, q.led_back is not None,
                   q.body is not None and q.body.v_max >= TASK.camera.image_height))
    assert len(kinds) >= 6


def episode_hash(env: GuidingEnv, seed: int, decisions: int, hook: bool) -> str:
    """Every decision's observation, reward, poses and flags of random primitives."""
    h = hashlib.sha256()
    env.reset(seed=seed)
    env.action_space.seed(seed)
    for _ in range(decisions):
        obs, r, term, trunc, info = env.run_primitive(
            env.action_space.sample(), on_physics_step=(lambda e: None) if hook else None)
        h.update(np.array([*obs, r, term, trunc, info["time"], *snapshot(env.world)[0],
                           *snapshot(env.world)[1], env.world.neck]).tobytes())
        if term or trunc:
            env.reset()
    return h.hexdigest()


def test_episodes_with_and_without_the_per_step_hook_are_the_same():
    """run_primitive's compiled primitive (steps and quick looks) against its per-step path
    (Controller.step, the quick looks in Python); random starts, and starts near the guided
    robot, where it flees and the searches and estimates change most."""
    env = GuidingEnv(time_limit=60.0)
    for seed in range(3):
        assert episode_hash(env, seed, 150, hook=False) == episode_hash(env, seed, 150, hook=True)
        near = GuidingEnv(time_limit=60.0, start={"min_separation": 0.28, "guided_radius": 0.6})
        assert episode_hash(near, seed, 100, hook=False) == episode_hash(near, seed, 100, hook=True)


def test_a_fresh_process_replays_the_same_bytes():
    """The compiled loop loaded from numba's cache in another process (where pymunk and numpy
    sit at other addresses) gives the bytes of this one: no address is baked into the code."""
    code = ("from tests.test_guiding_loop import episode_hash; from mlrl_cli.tasks.guiding.env "
            "import GuidingEnv; print(episode_hash(GuidingEnv(time_limit=60.0), 11, 60, hook=False))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=str(__import__("pathlib").Path(__file__).resolve().parents[1]))
    assert out.stdout.strip() == episode_hash(GuidingEnv(time_limit=60.0), 11, 60, hook=True)
