"""Speed of the guiding task's world (issue 5): its real-time factor, and where the time goes.

Real-time factor (RTF) = simulated seconds per wall-clock second, on one core, with the camera
image and the full pre-processing at every decision (the end of every primitive) and the
searches' and tracking's quick looks. The guiding robot takes uniformly random primitives, the
predictor's training regime (paper: 10 hours of simulated time); episodes run to the time
limit or success. Each repetition simulates --seconds; a figure is the median over --repeats.

Three regimes: random starts (the target's), starts 0.5 m from the guided robot, and random
starts with a learner deciding as `run_guiding` does (its LearnerAgent: the MLRL learner of
configs/guiding/paper.yaml with epsilon = 1, so that its primitives are still uniformly random,
and a mesh predictor; per decision the observation's bins with the predictor's output, the
cells, one TD update that also selects the next primitive).

The split is measured on one more run of the learner regime (seed 0, --seconds), with every
named function wrapped in a time.perf_counter pair; a component's time is exclusive: time
spent in a wrapped function called from another component's goes to the inner one. The
components:

    primitive loop      Controller.run_looking: a whole primitive as one compiled call, its
                        physics steps (chipmunk's step, the guided robot's IR sensing and
                        rules, the guiding robot's control, the neck) and the quick looks
                        between them (their camera image, colour statistics and estimate);
                        on the per-step path (a hook, as `mlrl render` uses) the same,
                        one call per step; GuidingWorld.step, pymunk's Space.step
    IR sensing          guided.senses called from Python (none since issue 23)
    guided robot rules  GuidingWorld.guided_command (likewise)
    camera              CameraModel.render (the decision's look; the quick looks' on the
                        per-step path)
    perception          Perception.__call__, .detect and .observation (likewise)
    looks' control      Controller.look, update_estimates (the decision's look)
    learner             LearnerAgent.begin and .learn (bins, predictor, cells, select, learn)
    other               the rest: run_primitive's loop, rewards, resets, the episode loop

The wrappers cost time of their own, partly in the wrapped component, partly in its caller;
both parts are measured on an empty method (`wrapper_cost`) and taken off per call, and the
table's total is printed beside the clean run's wall time, which it should come near.

Last (issue 30), what the world's compiled route into chipmunk buys: the learner regime again
with the primitives on pymunk's public API (`public_run_looking`: one compiled call per physics
step, pymunk's properties and Space.step between), on the same episodes bit for bit, alternated
with the route; and the cheapest conceivable public world, as a bound. With
--profile it prints the hottest functions of one clean repetition (cProfile) instead.

    python benchmarks/bench_guiding.py [--repeats 5] [--seconds 3600] [--profile]
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

# one core: no thread pools anywhere (set before numpy / OpenCV load)
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(var, "1")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import pymunk  # noqa: E402

from mlrl_cli.core.predictor import MeshPredictor  # noqa: E402
from mlrl_cli.core.spec import TDLearnerConfig  # noqa: E402
from mlrl_cli.tasks.guiding import env as env_module  # noqa: E402
from mlrl_cli.tasks.guiding import guided  # noqa: E402
from mlrl_cli.tasks.guiding.camera import CameraModel  # noqa: E402
from mlrl_cli.tasks.guiding.config import PredictorConfig  # noqa: E402
from mlrl_cli.tasks.guiding.env import GuidingEnv  # noqa: E402
from mlrl_cli.tasks.guiding.perception import Perception  # noqa: E402
from mlrl_cli.tasks.guiding.primitives import (CONTROL, ESTIMATE, Controller, plan,  # noqa: E402
                                               quick_look)
from mlrl_cli.tasks.guiding.chipmunk import step_space  # noqa: E402
from mlrl_cli.tasks.guiding.world import GuidingWorld, Pose  # noqa: E402
from numba import njit  # noqa: E402
from mlrl_cli.tasks.guiding import run as experiment  # noqa: E402

PAPER_TRAINING = 10 * 3600.0   # s of simulated time the predictor trains for (paper)
TARGET = 3000.0                # the real-time factor to reach, random starts (issue 5)

# configs/guiding/paper.yaml's MLRL, exploring always: its choices are uniformly random
# primitives, its cost per decision that of the experiment's learner
LEARNER = TDLearnerConfig(kind="td", epsilon=1.0, layers=[
    {"inputs": {"neck": 3, "guided_u": 5, "cage_u": 5}},
    {"inputs": {"neck": 3, "guided_u": 5, "cage_u": 5, "guided_cos": 3, "guided_sin": 3,
                "predicted": 3}}])
PREDICTOR = PredictorConfig()


def learner_agent(seed: int) -> experiment.LearnerAgent:
    """The learner of `run_guiding`'s loop (its LearnerAgent): per decision the bins of the
    observation (with the predictor's output), the cells, one TD update and the next primitive."""
    n_cells = int(np.prod(list(PREDICTOR.inputs.values())))
    predictor = MeshPredictor(np.zeros(n_cells), np.zeros(n_cells, dtype=np.int64))
    policy = np.random.Generator(np.random.PCG64(seed))
    return experiment.LearnerAgent(LEARNER, policy, predictor, PREDICTOR)


def simulate(seconds: float, seed: int, near: bool = False, learns: bool = False):
    """(simulated s, wall s, decisions) of random primitives for about `seconds`; with near,
    each episode starts with the guiding robot 0.5 m from the guided robot, facing it (the
    costlier regime: IR rays and body gaps then matter every step); with learns, a
    `learner_agent` chooses the primitives."""
    env = GuidingEnv()
    env.action_space.seed(seed)
    agent = learner_agent(seed) if learns else None
    simulated, decisions = 0.0, 0
    start = time.perf_counter()
    episode = 0
    while simulated < seconds:
        obs, _ = env.reset(seed=seed * 1000 + episode)
        if near:
            g = env.world.guided.pose
            a = env.np_random.uniform(-math.pi, math.pi)
            obs, _ = env.place(g, Pose(g.x + 0.5 * math.cos(a), g.y + 0.5 * math.sin(a), a + math.pi))
        episode += 1
        action = agent.begin(obs) if learns else env.action_space.sample()
        done = False
        while not done and simulated < seconds:
            obs, reward, term, trunc, info = env.step(action)
            simulated += info["dt"]
            decisions += 1
            done = term or trunc
            action = agent.learn(obs, reward, term, info["dt"]) if learns else env.action_space.sample()
    return simulated, time.perf_counter() - start, decisions


# -- the split ----------------------------------------------------------------------------------

COMPONENTS = {   # functions a version lacks are skipped (the split runs on older code too)
    "primitive loop": [(Controller, "run_looking"), (Controller, "run"), (Controller, "step"),
                       (GuidingWorld, "step"), (GuidingWorld, "step_driven"), (pymunk.Space, "step")],
    "IR sensing": [(guided, "senses")],
    "guided robot rules": [(GuidingWorld, "guided_command")],
    "camera": [(CameraModel, "render")],
    "perception": [(Perception, "__call__"), (Perception, "detect"), (Perception, "observation")],
    "looks' control": [(Controller, "command"), (Controller, "look"),
                       (env_module, "update_estimates")],
    "learner": [(experiment.LearnerAgent, "begin"), (experiment.LearnerAgent, "learn")],
}


class Split:
    """Exclusive wall time per component: each wrapped call charges the time since the last
    entry or exit to the component running until then, and counts the call both against
    the component called (`calls_of`) and the one calling (`calls_from`)."""

    def __init__(self, components=(*COMPONENTS, "other")):
        self.seconds = {name: 0.0 for name in components}
        self.calls_of = dict.fromkeys(components, 0)
        self.calls_from = dict.fromkeys(components, 0)
        self.running = ["other"]
        self.last = time.perf_counter()
        self._undo = []

    def wrap(self, owner, name: str, component: str) -> None:
        if name not in owner.__dict__:
            return
        inner = getattr(owner, name)
        clock, seconds, running = time.perf_counter, self.seconds, self.running
        calls_of, calls_from = self.calls_of, self.calls_from

        def timed(*args, **kwargs):
            now = clock()
            caller = running[-1]
            seconds[caller] += now - self.last
            calls_from[caller] += 1
            calls_of[component] += 1
            self.last = now
            running.append(component)
            try:
                return inner(*args, **kwargs)
            finally:
                now = clock()
                seconds[running.pop()] += now - self.last
                self.last = now

        self._undo.append((owner, name, owner.__dict__[name]))
        setattr(owner, name, timed)

    def __enter__(self):
        for component, targets in COMPONENTS.items():
            for owner, name in targets:
                self.wrap(owner, name, component)
        self.last = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds[self.running[-1]] += time.perf_counter() - self.last
        for owner, name, original in reversed(self._undo):
            setattr(owner, name, original)

    def corrected(self, inside: float, outside: float) -> dict[str, float]:
        """The seconds less the wrappers' own cost: `inside` per call charged to the called
        component, `outside` per call to the calling one (`wrapper_cost`)."""
        return {c: s - self.calls_of[c] * inside - self.calls_from[c] * outside
                for c, s in self.seconds.items()}


def wrapper_cost(n: int = 200_000) -> tuple[float, float]:
    """What a wrapped call adds (median of 5): to the component called (the seconds an empty
    wrapped method gets) and to the calling one (what a wrapped loop of such calls gets
    beyond its bare run time)."""
    class Empty:
        def f(self):
            return None

        def loop(self, n):
            for _ in range(n):
                self.f()
    inside, outside = [], []
    for _ in range(5):
        e = Empty()
        start = time.perf_counter()
        e.loop(n)
        bare = time.perf_counter() - start
        split = Split(components=("called", "calling", "other"))
        split.wrap(Empty, "f", "called")
        split.wrap(Empty, "loop", "calling")
        split.last = time.perf_counter()
        e.loop(n)
        split.__exit__()
        inside.append(split.seconds["called"] / n)
        outside.append((split.seconds["calling"] - bare) / n)
    return statistics.median(inside), statistics.median(outside)


@njit
def _space_steps(route, n, dt):
    for _ in range(n):
        step_space(route, dt)


def _contact_world():
    """(task, world) of two robots driving into each other (contacts to solve)."""
    task = GuidingEnv().task
    world = GuidingWorld(task, Pose(1.0, 1.5, 0.0), Pose(1.4, 1.5, math.pi))
    for robot in (world.guided, world.guiding):
        a = robot.pose.angle
        robot.control.velocity = (0.2 * math.cos(a), 0.2 * math.sin(a))
    return task, world


def _seconds_per_step(steps, n: int) -> float:
    """Seconds of one of `steps(k)`'s k steps: 10 to warm up, then the median of 5 x n."""
    steps(10)
    times = []
    for _ in range(5):
        start = time.perf_counter()
        steps(n)
        times.append((time.perf_counter() - start) / n)
    return statistics.median(times)


def chipmunk_step_cost(n: int = 20_000) -> float:
    """Seconds of one chipmunk cpSpaceStep alone (median of 5), on a world whose two robots
    drive into each other (contacts to solve), called from compiled code."""
    task, world = _contact_world()
    cp = world.chipmunk.use(np.random.default_rng(0))
    return _seconds_per_step(lambda k: _space_steps(cp, k, task.physics_dt), n)


def public_step_cost(n: int = 20_000) -> float:
    """Seconds of one physics step through pymunk's public API from Python (median of 5), on
    chipmunk_step_cost's world: the guiding robot's command set on its control body, Space.step,
    and both robots' poses and the guided robot's velocity read back, as the compiled route
    does each step. A lower bound of a public-API world: the guided robot's rules, its IR rays
    and the neck would still come on top."""
    task, world = _contact_world()
    guided, guiding, space, dt = world.guided, world.guiding, world.space, task.physics_dt

    def steps(k: int) -> None:
        for _ in range(k):
            a = guiding.body.angle
            guiding.control.velocity = (0.2 * math.cos(a), 0.2 * math.sin(a))
            guiding.control.angular_velocity = 0.1
            space.step(dt)
            _ = (guided.body.position, guided.body.angle, guided.body.velocity,
                 guiding.body.position, guiding.body.angle)

    return _seconds_per_step(steps, n)


@njit(cache=True)
def _rules_stand_in(state, control, estimate, handles, x, y, a, x2, y2, a2):
    """The least a compiled call of a public-API world's step could do: take the poses
    pymunk gave, hand back both control bodies' commands."""
    s = state[0]
    s.guided_x, s.guided_y, s.guided_angle = x, y, a
    s.guiding_x, s.guiding_y, s.guiding_angle = x2, y2, a2
    return 0.2 * np.cos(a), 0.2 * np.sin(a), 0.0, 0.2 * np.cos(a2), 0.2 * np.sin(a2), 0.1


def public_world_step_bound(n: int = 20_000) -> float:
    """Seconds of one physics step of the cheapest world on pymunk's public API (median of 5),
    on chipmunk_step_cost's world: the rules as one compiled call per step that does nothing
    but take the poses and return the commands (their own arithmetic is added apart), both
    control bodies' velocities set, Space.step, both poses read. What a public-API primitive
    must pay per step at the least, beside the compiled loop's own arithmetic."""
    task, world = _contact_world()
    guided, guiding, space, dt = world.guided, world.guiding, world.space, task.physics_dt
    state, handles = world.state, world.chipmunk.handles
    control, estimate = np.zeros(1, dtype=CONTROL), np.zeros(1, dtype=ESTIMATE)
    gb, gc, qb, qc = guided.body, guided.control, guiding.body, guiding.control

    def steps(k: int) -> None:
        (x, y), a, (x2, y2), a2 = gb.position, gb.angle, qb.position, qb.angle
        for _ in range(k):
            vx, vy, w, ux, uy, u = _rules_stand_in(state, control, estimate, handles,
                                                   x, y, a, x2, y2, a2)
            gc.velocity, gc.angular_velocity = (vx, vy), w
            qc.velocity, qc.angular_velocity = (ux, uy), u
            space.step(dt)
            (x, y), a, (x2, y2), a2 = gb.position, gb.angle, qb.position, qb.angle

    return _seconds_per_step(steps, n)


# -- a world on pymunk's public API, for what the route buys (issue 30) -------------------------

@njit(cache=True)
def _public_step(state, control, estimate, handles, k, q, x, y, a, x2, y2, a2, settle, look,
                 command):
    """One compiled call per physics step of a primitive on pymunk's public API: with settle,
    the poses pymunk gave after the last step go into the state (and a quick look follows if
    due, as run_steps has it); with command, the next step's commands, in physics_step's
    order (the guiding robot's plan, then the guided robot's rules), as both control bodies'
    (vx, vy, omega)."""
    s, c, e = state[0], control[0], estimate[0]
    if settle:
        s.guided_x, s.guided_y, s.guided_angle = x, y, a
        s.guiding_x, s.guiding_y, s.guiding_angle = x2, y2, a2
        s.steps += 1
        if look:
            quick_look(s, c, e, k, q)
    if not command:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    vx, vy, w, neck = plan(s, c, e, k)
    v, wg = guided.command(s, handles[0], k.world.guided)
    ga = s.guided_angle
    s.neck = neck
    return v * np.cos(ga), v * np.sin(ga), wg, vx, vy, w


def public_run_looking(self, n, every, rng, look, first=0, last=None):
    """Controller.run_looking with pymunk's public API between compiled calls: per physics
    step, one compiled call (`_public_step`), both control bodies' velocities set, Space.step,
    both poses read. The guided robot's rare random turn still draws through the route's
    handle on rng's bit generator (numpy's, not pymunk's)."""
    w = self.world
    handles = w.chipmunk.use(rng).handles
    gb, gc, qb, qc = w.guided.body, w.guided.control, w.guiding.body, w.guiding.control
    space, dt = w.space, self.task.physics_dt
    state, control, estimate, k = w.state, self.control, self.est.record, self.steering
    last = n if last is None else last
    vx, vy, om, ux, uy, u = _public_step(state, control, estimate, handles, k, look, 0.0, 0.0,
                                         0.0, 0.0, 0.0, 0.0, False, False, True)
    for step in range(first, last):
        gc.velocity, gc.angular_velocity = (vx, vy), om
        qc.velocity, qc.angular_velocity = (ux, uy), u
        space.step(dt)
        (x, y), a, (x2, y2), a2 = gb.position, gb.angle, qb.position, qb.angle
        done = step + 1
        vx, vy, om, ux, uy, u = _public_step(state, control, estimate, handles, k, look, x, y, a,
                                             x2, y2, a2, True, done % every == 0 and done != n,
                                             step + 1 < last)


def public_decision_cost(seconds: float, repeats: int) -> tuple[float, float, bool]:
    """(us per decision with the route, with public_run_looking, whether both ran the same
    episodes): the learner regime of `simulate`, the two alternated, median of `repeats`."""
    route_run = Controller.run_looking
    Controller.run_looking = public_run_looking
    try:
        simulate(30.0, 99, learns=True)     # compile _public_step
    finally:
        Controller.run_looking = route_run
    route, public, same = [], [], True
    for k in range(repeats):
        for which in (route_run, public_run_looking):
            Controller.run_looking = which
            try:
                sim, wall, n = simulate(seconds, k, learns=True)
            finally:
                Controller.run_looking = route_run
            (route if which is route_run else public).append((sim, wall / n))
        same &= route[-1][0] == public[-1][0]
    return (statistics.median(w for _, w in route) * 1e6,
            statistics.median(w for _, w in public) * 1e6, same)


def print_public(seconds: float, repeats: int) -> None:
    """The learner regime with the primitives on pymunk's public API (public_run_looking)
    against the route, alternated; and what one of its compiled calls costs doing nothing."""
    route, public, same = public_decision_cost(seconds, repeats)
    if not same:
        raise SystemExit("the public-API primitives ran other episodes than the route's")
    env = GuidingEnv()
    env.reset(seed=1)
    ctrl = Controller(env.task, env.world, env.estimates, 1)
    args = (env.world.state, ctrl.control, env.estimates.record,
            env.world.chipmunk.use(env.np_random).handles, ctrl.steering, env._quick_look,
            *[1.0] * 6, False, False, False)

    def calls(k: int) -> None:
        for _ in range(k):
            _public_step(*args)

    unboxing = _seconds_per_step(calls, 5000)
    print(f"\nthe primitives on pymunk's public API (issue 30; the learner regime, the same "
          f"episodes bit for bit, alternated with the route, median of {repeats} x "
          f"{seconds:.0f} simulated s): {public:.0f} us a decision against the route's "
          f"{route:.0f} us, {public / route:.2f}x; of it, numba's unboxing of the step's "
          f"arguments (the steering and quick-look records) {unboxing * 1e6:.1f}"
          f" us a physics step")


def route_step_cost(n: int = 20_000) -> float:
    """Seconds of one physics step of the world through the compiled route, called from Python
    as the per-step path does (GuidingWorld.step: the guided robot's rules and IR rays, the
    command, chipmunk's step, the state read back), on public_step_cost's world (median of 5)."""
    task = GuidingEnv().task
    world = GuidingWorld(task, Pose(1.0, 1.5, 0.0), Pose(1.4, 1.5, math.pi))
    rng = np.random.default_rng(0)

    def steps(k: int) -> None:
        for _ in range(k):
            world.step(0.2, 0.1, 0.0, rng)

    return _seconds_per_step(steps, n)


def print_split(seconds: float) -> None:
    sim, clean, decisions = simulate(seconds, 0, learns=True)
    with Split() as split:
        sim_i, wall, decisions_i = simulate(seconds, 0, learns=True)
    assert (sim_i, decisions_i) == (sim, decisions)     # the same episodes, wrapped or not
    inside, outside = wrapper_cost()
    net = split.corrected(inside, outside)
    calls = sum(split.calls_of.values())
    print(f"\nsplit of one run with the learner (seed 0, {sim:,.0f} simulated s, {decisions:,} "
          f"decisions): exclusive wall time of the named functions (time.perf_counter at entry "
          f"and exit), less the wrappers' own cost")
    print(f"    {'component':<22}{'wall s':>9}{'share':>9}{'us / decision':>16}")
    total = sum(net.values())
    for name, s in net.items():
        print(f"    {name:<22}{s:>9.3f}{s / total:>9.1%}{s / decisions * 1e6:>16.0f}")
    print(f"    {'total':<22}{total:>9.3f}{1:>9.0%}{total / decisions * 1e6:>16.0f}")
    print(f"    the same run clean took {clean:.3f} s, instrumented {wall:.3f} s: {calls:,} wrapped "
          f"calls, each {inside * 1e6:.2f} us to the called component and {outside * 1e6:.2f} us "
          f"to its caller, taken off above")
    steps = sim / GuidingEnv().task.physics_dt / decisions
    step = chipmunk_step_cost()
    print(f"    of the primitive loop, chipmunk's cpSpaceStep alone (measured apart, two robots in "
          f"contact): {step * 1e6:.1f} us per step, {step * steps * 1e6:.0f} us per decision "
          f"({steps:.1f} steps)")
    public, route = public_step_cost(), route_step_cost()
    loop = net["primitive loop"] / decisions
    print(f"    what the compiled route into chipmunk buys (issue 30): a physics step through "
          f"pymunk's public API from Python (command, Space.step, poses read back; no rules, IR "
          f"or neck) {public * 1e6:.1f} us, against the route's whole step called from Python "
          f"(GuidingWorld.step: rules, IR, command, chipmunk, state) {route * 1e6:.1f} us: "
          f"{public / route:.1f}x a step; per decision {public * steps * 1e6:.0f} us of "
          f"public physics alone against the compiled primitive loop's {loop * 1e6:.0f} us "
          f"with its quick looks: {public * steps / loop:.1f}x")
    bound = public_world_step_bound()
    arithmetic = max(loop - step * steps, 0.0)   # the loop's own: rules, IR, neck, looks
    public_decision = total / decisions - loop + bound * steps + arithmetic
    print(f"    the cheapest public-API world: {bound * 1e6:.1f} us a step (one compiled call "
          f"that only hands over poses and commands, both bodies driven, Space.step, both "
          f"poses read), plus the loop's own arithmetic ({arithmetic * 1e6:.0f} us a decision: "
          f"the loop less cpSpaceStep) would take {public_decision * 1e6:.0f} us a decision "
          f"against {total / decisions * 1e6:.0f} us: the route buys at least "
          f"{public_decision / (total / decisions):.2f}x a decision")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=3600.0, help="simulated s per repetition")
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    simulate(30.0, 99, learns=True)     # compile the numba kernels or load their cache
    if args.profile:
        import cProfile
        import pstats
        cProfile.run(f"simulate({args.seconds}, 0)", "/tmp/bench_guiding.prof")
        pstats.Stats("/tmp/bench_guiding.prof").sort_stats("tottime").print_stats(20)
        return
    print("guiding task, random primitives, camera + perception at every decision, one core")
    for near, learns, what in ((False, False, "random starts"),
                               (True, False, "starts 0.5 m from the guided robot"),
                               (False, True, "random starts, the MLRL learner deciding")):
        runs = [simulate(args.seconds, k, near, learns) for k in range(args.repeats)]
        rtfs = [sim / wall for sim, wall, _ in runs]
        rtf = statistics.median(rtfs)
        per_decision = statistics.median(wall / n for _, wall, n in runs)
        target = f"; target >= {TARGET:,.0f}" if not (near or learns) else ""
        print(f"{what}: real-time factor {rtf:,.0f} (median of {args.repeats} x "
              f"{args.seconds:.0f} simulated s; runs {', '.join(f'{r:,.0f}' for r in rtfs)}{target})")
        print(f"    {per_decision * 1e6:.0f} us per decision; the paper's 10 h of predictor "
              f"training: {PAPER_TRAINING / rtf:.1f} s")
    print_split(args.seconds)
    print_public(args.seconds, args.repeats)


if __name__ == "__main__":
    main()
