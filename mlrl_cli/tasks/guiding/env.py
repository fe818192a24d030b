"""The guiding task as a Gymnasium environment, `mlrl/Guiding-v0` (paper, 3.2).

One step is one action primitive (Table 3), lasting Delta t simulated seconds: `info["dt"]`
is that duration, for the learner's gamma' = gamma ** dt (eq. 14). The observation is the
pre-processing's 7 numbers (Table 2), computed from the camera image at the end of each
primitive. The reward follows the spec: 0.1 while the guided robot and the cage overlap on the
image, 1 more for A1 taken from such a state, 10 on a confirmed success, which ends the trial;
the time limit truncates it. Randomness only from `self.np_random`, seeded by reset(seed=...).

`run_primitive(action, on_physics_step=...)` is `step` with a hook called after every
physics step (the animation draws frames there). Without a hook a primitive runs as one
compiled call (`Controller.run_looking`: its physics steps and quick looks); with one, the
same compiled code one step per call.
"""
from __future__ import annotations

import math
from typing import Callable

import gymnasium as gym
import numpy as np

from mlrl_cli.tasks.guiding.camera import CameraModel
from mlrl_cli.tasks.guiding.config import OBSERVATION, GuidingTask
from mlrl_cli.tasks.guiding.perception import Percept, Perception
from mlrl_cli.tasks.guiding.primitives import (NAMES, SEARCHES, Controller, Estimates, quick_look_of,
                                               update_estimates)
from mlrl_cli.tasks.guiding.render import frame
from mlrl_cli.tasks.guiding.world import GuidingWorld, Pose, cage_inside, cage_outline

N_ACTIONS = len(NAMES)


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


class GuidingEnv(gym.Env):
    """The guiding robot's view of the guiding task: observation Box(7) in [-1, 1] (-1: not
    detected), action Discrete(8) = primitives A0 ... A7."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, task: GuidingTask | None = None, render_mode: str | None = None, **overrides):
        if task is None:
            task = GuidingTask(**overrides)
        elif overrides:
            task = GuidingTask.model_validate(_merge(task.model_dump(), overrides))
        self.task = task
        self.render_mode = render_mode
        self.observation_space = gym.spaces.Box(-1.0, 1.0, shape=(len(OBSERVATION),), dtype=np.float64)
        self.action_space = gym.spaces.Discrete(N_ACTIONS)
        self.camera = CameraModel(task)
        self.perception = Perception(task)
        self.world: GuidingWorld | None = None
        self.estimates = Estimates()
        self.image: np.ndarray | None = None
        self.percept: Percept | None = None
        # read once: every decision needs them
        prim, dt = task.primitives, task.physics_dt
        self._steps = [max(1, round(d / dt)) for d in prim.durations]    # per primitive
        self._look_every = [max(1, round((prim.search_period if a in SEARCHES else prim.track_period)
                                         / dt)) for a in range(N_ACTIONS)]
        self._cage = cage_outline(task)
        self._quick_look = quick_look_of(task, self.camera, self.perception)

    # -- trial start --------------------------------------------------------------------------
    def _start_poses(self) -> tuple[Pose, Pose]:
        """The guided robot uniformly within start.guided_radius of c; the guiding robot
        uniformly where it is free of walls, cage and the guided robot (choice)."""
        rng, st, s = self.np_random, self.task.start, self.task.arena.size
        cx, cy = self.task.centre
        r, phi = st.guided_radius * math.sqrt(rng.random()), 2 * math.pi * rng.random()
        guided = Pose(cx + r * math.cos(phi), cy + r * math.sin(phi), 2 * math.pi * rng.random() - math.pi)
        v = cage_outline(self.task)
        m = st.wall_margin
        for _ in range(10_000):
            x, y = rng.uniform(m, s - m, size=2)
            in_cage = v[:, 0].min() - m < x < v[:, 0].max() + m and y > v[:, 1].min() - m
            if not in_cage and math.hypot(x - guided.x, y - guided.y) >= st.min_separation:
                return guided, Pose(float(x), float(y), 2 * math.pi * rng.random() - math.pi)
        raise ValueError("start: no free place for the guiding robot; lower start.wall_margin "
                         "or start.min_separation")

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        guided, guiding = self._start_poses()
        self._close_world()
        self.world = GuidingWorld(self.task, guided, guiding)
        self.estimates = Estimates()
        obs = self._look()
        return obs, self._info(0.0, False, {"overlap": False, "approach": False, "success": False})

    def place(self, guided: Pose, guiding: Pose, neck: float = 0.0):
        """Start a trial from given poses instead of random ones (tests, demonstrations);
        returns (observation, info) like reset. Seed first with reset(seed=...)."""
        if self.world is None:
            self.reset()
        self._close_world()
        self.world = GuidingWorld(self.task, guided, guiding, neck)
        self.estimates = Estimates()
        obs = self._look()
        return obs, self._info(0.0, False, {"overlap": False, "approach": False, "success": False})

    # -- decisions ----------------------------------------------------------------------------
    def _look(self) -> np.ndarray:
        """Camera image, pre-processing and the estimates the primitives steer by."""
        w = self.world
        cam = w.camera_pose()
        self.image = self.camera.render(*cam, w.guided.pose)
        self.percept = self.perception(self.image)
        update_estimates(self.task, self.estimates, self.percept, cam, w.guiding.pose.angle)
        return self.perception.observation(self.percept, w.neck)

    def run_primitive(self, action, on_physics_step: Callable[["GuidingEnv"], None] | None = None):
        """`step`, calling on_physics_step(self) after every physics step."""
        a = int(action)
        if not 0 <= a < N_ACTIONS:
            raise ValueError(f"action {action!r} is not one of 0 ... {N_ACTIONS - 1}")
        task, w = self.task, self.world
        n, every = self._steps[a], self._look_every[a]    # steps, and steps between looks
        overlap_before = self.percept.overlap()
        ctrl = Controller(task, w, self.estimates, a)
        if a in SEARCHES:    # what the last image showed counts as the search's first look
            blob = self.percept.body if SEARCHES[a] == "body" else self.percept.cage
            ctrl.look(blob.u if blob is not None else None)
        rng = self.np_random
        if on_physics_step is None:    # the steps and quick looks as one compiled call
            ctrl.run_looking(n, every, rng, self._quick_look)
        else:
            for k in range(n):
                ctrl.run_looking(n, every, rng, self._quick_look, k, k + 1)
                on_physics_step(self)
        obs = self._look()
        g = w.guided.pose
        success = cage_inside(task, g.x, g.y, self._cage) and self.percept.inside()
        given = {"overlap": self.percept.overlap(), "approach": overlap_before and a == 1,
                 "success": success}
        r = task.rewards
        reward = r.overlap * given["overlap"] + r.approach * given["approach"] + r.success * success
        truncated = not success and w.time >= task.time_limit - 1e-9
        return obs, float(reward), success, truncated, self._info(n * task.physics_dt, success, given)

    def step(self, action):
        return self.run_primitive(action)

    def _info(self, dt: float, success: bool, given: dict) -> dict:
        return {"dt": dt, "time": self.world.time, "success": success, "rewards": given}

    def _close_world(self) -> None:
        """The last trial's world torn down here, by the thread stepping this env, never left
        to the collector (GuidingWorld.close says why)."""
        if self.world is not None:
            self.world.close()
            self.world = None

    def close(self):
        self._close_world()
        super().close()

    def render(self):
        if self.render_mode == "rgb_array":
            return frame(self)
        return None
