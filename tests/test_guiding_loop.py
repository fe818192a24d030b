"""The compiled loop of a primitive (Controller.run_looking) and its pieces.

A primitive's physics steps and quick looks run as one compiled loop: the guided robot's
rules, the guiding robot's control, the looks and chipmunk's C functions called by address.
The per-step path that `on_physics_step` keeps runs the same compiled code a step per call;
the two are held equal bit for bit here, and the physics to pymunk's public API in
test_guiding_compiled.
"""
from __future__ import annotations

import hashlib
import math
import subprocess
import sys

import numpy as np
import pytest
from numba import njit

from mlrl_cli.tasks.guiding import guided
from mlrl_cli.tasks.guiding.chipmunk import draw_uniform
from mlrl_cli.tasks.guiding.config import GuidingTask
from mlrl_cli.tasks.guiding.env import GuidingEnv
from mlrl_cli.tasks.guiding.geometry import py_hypot
from mlrl_cli.tasks.guiding.perception import COLOURS, _blob_of, blob_nb
from mlrl_cli.tasks.guiding.primitives import Controller, Estimates
from mlrl_cli.tasks.guiding.world import GuidingWorld, Pose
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


def avoidance_reference(hits, random_turn):
    """Table 4 as it was written in Python (None: nothing seen)."""
    fl, fr, rl, rr = hits
    if not any(hits):
        return None
    w = 2 * TASK.guided.avoid_turn_speed / TASK.robot.track_gauge
    if fl and fr:
        return 0.0, random_turn * w
    if fr:
        return 0.0, w
    if fl:
        return 0.0, -w
    return TASK.robot.top_speed, 0.0


def field_reference(x, y, fleeing_from):
    """The field as it was written in Python, with math.hypot."""
    g = TASK.guided
    cx, cy = TASK.centre
    if fleeing_from is not None:
        turn = g.flee_turn if x < cx else -g.flee_turn
        h = math.atan2(y - fleeing_from[1], x - fleeing_from[0]) + turn
        return g.flee_speed * math.cos(h), g.flee_speed * math.sin(h)
    dx, dy = cx - x, cy - y
    dist = math.hypot(dx, dy)
    if dist <= g.stop_radius:
        return 0.0, 0.0
    speed = g.home_speed * min(1.0, dist / g.slow_radius)
    return speed * dx / dist, speed * dy / dist


def test_avoidance_and_field_velocity_follow_their_python_references():
    """Tolerance 1e-12 m/s and rad/s: the same expressions, libm's against CPython's."""
    rng = np.random.default_rng(1)
    k = GuidingWorld(TASK, Pose(1.0, 1.0, 0.0), Pose(2.0, 2.0, 0.0)).params.guided
    for bits in range(16):
        hits = tuple(bool(bits >> r & 1) for r in range(4))
        for turn in (1.0, -1.0):
            want = avoidance_reference(hits, turn)
            got = guided.avoidance(bits, turn, k)
            assert got == ((False, 0.0, 0.0) if want is None else (True, *want))
    cx, cy = TASK.centre
    for x, y, fx, fy in rng.uniform(0, S, (3000, 4)).tolist():
        for px, py in ((x, y), (cx + (x - cx) * 0.02, cy + (y - cy) * 0.02)):   # near c too
            assert guided.field_velocity(px, py, False, fx, fy, k) == \
                pytest.approx(field_reference(px, py, None), abs=1e-12)
            assert guided.field_velocity(px, py, True, fx, fy, k) == \
                pytest.approx(field_reference(px, py, (fx, fy)), abs=1e-12)


@njit
def draws(route, n):
    out = np.empty(n)
    for k in range(n):
        out[k] = draw_uniform(route.handles[0])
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


@pytest.mark.parametrize("field", ["position_at", "angle_at", "velocity_at", "spin_at"])
def test_a_batch_layout_other_than_expected_is_refused(field):
    w = GuidingWorld(TASK, Pose(1.0, 1.3, 0.2), Pose(2.0, 2.0, 0.0))
    w.chipmunk._check(w.guided.body, w.guided.control)        # as built: passes
    w.chipmunk.handles[field] += 1          # as if pymunk packed its fields otherwise
    with pytest.raises(RuntimeError, match="batch iterators"):
        w.chipmunk._check(w.guided.body, w.guided.control)


# -- the loop -----------------------------------------------------------------------------------

@pytest.mark.parametrize("index", range(8))
def test_controller_in_one_call_equals_step_by_step(index):
    """Controller.run_looking over a whole primitive (steps and quick looks) against the
    same steps taken one call each, from random states and estimates: the world's state, the
    estimates and a search's findings carried between calls; the random turns drawn from the
    same stream."""
    look = GuidingEnv()._quick_look
    rng = np.random.default_rng(100 + index)
    for trial in range(30):
        g, q, neck, est = random_scene(rng, trial)
        est_slow = Estimates(est.guided, est.guided_side, est.cage, est.cage_side)
        fast, slow = GuidingWorld(TASK, g, q, neck), GuidingWorld(TASK, g, q, neck)
        rng_fast, rng_slow = np.random.default_rng(trial), np.random.default_rng(trial)
        c_fast, c_slow = Controller(TASK, fast, est, index), Controller(TASK, slow, est_slow, index)
        u = rng.uniform(0, TASK.camera.width) if trial % 4 else 64.0
        c_fast.look(u)
        c_slow.look(u)
        n, every = 40, 7
        c_fast.run_looking(n, every, rng_fast, look)
        for k in range(n):
            c_slow.run_looking(n, every, rng_slow, look, k, k + 1)
        assert snapshot(fast) == snapshot(slow), trial
        assert (est, c_fast.found, c_fast.side) == (est_slow, c_slow.found, c_slow.side), trial
        assert rng_fast.random() == rng_slow.random()


def test_quick_look_blobs_equal_the_percepts():
    """blob_nb (the quick look's) against _blob_of (Perception's), on rendered scenes: the
    guided robot near and far, its LEDs both, one or none in view, its body cut by the
    image's bottom."""
    env = GuidingEnv()
    per = env.perception
    rng = np.random.default_rng(12)
    kinds = set()
    for k in range(400):
        x, y, yaw = *rng.uniform(0.3, S - 0.3, 2), rng.uniform(-math.pi, math.pi)
        d, b = rng.uniform(0.12, 1.6), rng.uniform(-0.6, 0.6)
        g = Pose(x + d * math.cos(yaw + b), y + d * math.sin(yaw + b), rng.uniform(-math.pi, math.pi))
        img = env.camera.render(x, y, yaw, g)
        q = per(img, cage=False)
        stats = per.stats.copy()
        for c, name in enumerate(COLOURS[:3]):
            blob = _blob_of(stats[c].tolist(), per._min_area[name])
            want = (False, 0.0, 0.0, 0) if blob is None else (True, blob.u, blob.v, blob.v_max)
            assert blob_nb(stats, c, per._min_area[name]) == want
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
