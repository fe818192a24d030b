"""The guiding robot's eight action primitives (paper, Table 3) as closed-loop controllers.

A primitive runs for its Delta t, one command (v, omega, neck rate) per physics step. What the
controllers may know (choice): the guiding robot's own pose and neck angle (odometry and the
neck encoder, read from the simulator), and where the guided robot and the cage are as the
camera saw them, never the simulator's state of either. At the start of a primitive the last
observation's percept is turned into world estimates (bearing from the weight centre's column,
depth from the LEDs' rows or the body's lowest row, as a pinhole camera gives it), carried in
world coordinates by odometry and refreshed by a quick look (weight centre and LEDs) every
track_period while the primitive runs. The searches (A5, A7) turn the neck
(and, at its limit, the body) toward where the target was last seen, looking through the
camera every search_period, and stop once the target is near the image centre. Motions that
need an estimate and have none stay still.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from math import atan2, cos, sin

import numpy as np
from numba import njit

from mlrl_cli.tasks.guiding.camera import CameraModel, _raster
from mlrl_cli.tasks.guiding.config import GuidingTask
from mlrl_cli.tasks.guiding.geometry import py_hypot
from mlrl_cli.tasks.guiding.perception import (BACK_I, BODY_I, COLOURS, FRONT_I, NO_CAGE, Percept,
                                               Perception, blob_nb, colour_stats)
from mlrl_cli.tasks.guiding.world import (GA, GX, GY, NECK, QA, QX, QY, GuidingWorld,
                                          physics_step_nb, steer, steer_nb, tracks_nb)

NAMES = ("stay", "toward_guided", "clockwise_around_guided", "counter_clockwise_around_guided",
         "away_from_guided", "search_guided", "away_from_cage", "search_cage")
"""A0 ... A7 (paper, Table 3)."""

SEARCHES = {5: "body", 7: "cage"}
"""The searching primitives and the colour each looks for."""


@dataclass
class Estimates:
    """Where the guiding robot believes things are, in world coordinates [m], from its camera;
    `side` is +1 if the target was last seen left of the body's heading, -1 if right."""

    guided: tuple[float, float] | None = None
    guided_side: float = 1.0
    cage: tuple[float, float] | None = None
    cage_side: float = 1.0


def _to_world(task: GuidingTask, cam: tuple[float, float, float], u: float, z: float, f: float | None = None):
    """The floor point at depth z on the ray of column u, from camera pose cam = (x, y, yaw);
    f: the focal length, if the caller has it."""
    c = task.camera
    if f is None:
        f = c.focal_length
    lat = z * (c.width / 2 - u) / f
    x, y, yaw = cam
    cy, sy = cos(yaw), sin(yaw)
    return x + z * cy - lat * sy, y + z * sy + lat * cy


def _floor_depth(task: GuidingTask, row: float, f: float | None = None) -> float | None:
    """Depth [m] of the floor seen at image row `row` (continuous), None above the horizon;
    f: the focal length, if the caller has it."""
    c = task.camera
    below = row - c.horizon_row
    if not below > 0:
        return None
    if f is None:
        f = c.focal_length
    return f * c.height / below


def update_estimates(task: GuidingTask, est: Estimates, q: Percept, cam, body_angle: float) -> None:
    """Refresh the estimates from a percept taken at camera pose cam = (x, y, yaw)."""
    c = task.camera
    f = c.focal_length
    body = q.body
    if body is not None:
        horizon, depth_h = c.horizon_row, c.height - task.leds.height
        zs = [f * depth_h / (b.v - horizon) for b in (q.led_front, q.led_back)
              if b is not None and b.v > horizon]
        if zs:
            z = sum(zs) / len(zs)
        elif body.v_max < c.image_height:
            # the lowest row is the nearest face's foot; the centre lies about half a width behind
            z = _floor_depth(task, body.v_max, f) + task.robot.width / 2
        else:   # runs off the image: nearer than this
            z = _floor_depth(task, c.image_height, f) + task.robot.width / 2
        est.guided = _to_world(task, cam, body.u, z, f)
        est.guided_side = _side(est.guided, cam, body_angle)
    if q.cage is not None and q.cage_bottom is not None:
        z = _floor_depth(task, q.cage_bottom, f)
        if z is not None:
            est.cage = _to_world(task, cam, q.cage.u, z, f)
            est.cage_side = _side(est.cage, cam, body_angle)


def _side(p, cam, body_angle: float) -> float:
    a = math.atan2(p[1] - cam[1], p[0] - cam[0]) - body_angle
    return 1.0 if math.sin(a) >= 0 else -1.0


# _plan's constants, in the order of `plan_constants`
TOP, GAUGE, GAIN, HEAD_OFFSET, NECK_MAX, NECK_SPEED, DT, APPROACH_STOP, ORBIT_GAIN = range(9)


def plan_constants(task: GuidingTask) -> np.ndarray:
    """The numbers `_plan` reads, in its order (one array: fewer arguments per call)."""
    r, cam, prim = task.robot, task.camera, task.primitives
    return np.array([r.top_speed, r.track_gauge, r.heading_gain, cam.head_offset, cam.neck_max,
                     cam.neck_speed, task.physics_dt, prim.approach_stop, prim.orbit_gain])


@njit(cache=True, inline="always")
def _plan(i, searching, px, py, pa, neck, gx, gy, has_g, r, cx, cy, has_c, radius, sweep, k):
    """`Controller.command` and the guiding robot's part of `GuidingWorld.step`, compiled:
    its control body's velocity (vx, vy, omega) and the neck's new angle. From primitive i
    (searching: one of SEARCHES), the guiding robot's pose and neck, the estimates (g, c;
    has_*: known), r = math.hypot(g - pose) (CPython's hypot: libm's, which compiled code
    has, differs in the last bit), the primitive's starting radius, a search's sweep
    direction (0 once found) and the constants k (`plan_constants`). Every expression is the
    Python's, in its order, so the result is the same to the bit."""
    top, gauge, gain, most, dt = k[TOP], k[GAUGE], k[GAIN], k[NECK_MAX], k[DT]
    nrate = 0.0
    if searching:                              # _search
        v, w = 0.0, 0.0
        if sweep != 0.0:
            if abs(neck) >= most and neck * sweep > 0:
                w = sweep * k[NECK_SPEED]      # neck at its stop: the body turns on
            else:
                nrate = sweep * k[NECK_SPEED]
    else:
        v, w = 0.0, 0.0
        if has_g:                              # _neck_toward
            off = k[HEAD_OFFSET]
            x, y = px + off * np.cos(pa), py + off * np.sin(pa)
            want = np.arctan2(gy - y, gx - x) - pa
            want = np.arctan2(np.sin(want), np.cos(want))
            want = want if want < most else most
            want = want if want > -most else -most
            nrate = (want - neck) / dt
        if i == 6:
            if has_c:
                v, w = steer_nb(pa, np.arctan2(py - cy, px - cx), top, top, gauge, gain)
        elif i != 0 and has_g:
            dx, dy = gx - px, gy - py
            toward = np.arctan2(dy, dx)
            if i == 1:
                if not r <= k[APPROACH_STOP]:
                    v, w = steer_nb(pa, toward, top, top, gauge, gain)
            elif i == 4:
                v, w = steer_nb(pa, toward, -top, top, gauge, gain)
            elif r != 0.0:
                ex, ey = -dx / r, -dy / r
                sense = -1.0 if i == 2 else 1.0
                tx, ty = -ey * sense, ex * sense
                kk = k[ORBIT_GAIN] * (radius - r)
                vx, vy = top * tx + kk * ex, top * ty + kk * ey
                v, w = steer_nb(pa, np.arctan2(vy, vx), top, top, gauge, gain)
    # GuidingWorld.step: the tracks, the drive, the neck
    v, w = tracks_nb(v, w, top, gauge)
    speed = k[NECK_SPEED]
    rate = nrate if nrate < speed else speed
    rate = rate if rate > -speed else -speed
    neck = neck + rate * dt
    neck = neck if neck < most else most
    neck = neck if neck > -most else -most
    return v * np.cos(pa), v * np.sin(pa), w, neck


@njit(cache=True, inline="always")
def _steps(n, i, searching, orbits, gx, gy, has_g, cx, cy, has_c, radius, sweep, k, s, cp, count,
           buf, wk, rk, static_a, static_b):
    """n physics steps of primitive i: `Controller.step` n times, on the world's state s
    (`GuidingWorld.state`) and chipmunk handles (cp, count, buf: `Chipmunk`), the estimates
    and the search's sweep held as they are (they change only at a look)."""
    for _ in range(n):
        px, py, pa = s[QX], s[QY], s[QA]
        r = py_hypot(gx - px, gy - py) if has_g and orbits else 0.0
        vx, vy, w, neck = _plan(i, searching, px, py, pa, s[NECK], gx, gy, has_g, r, cx, cy, has_c,
                                radius, sweep, k)
        physics_step_nb(s, vx, vy, w, neck, cp, count, buf, wk, rk, static_a, static_b)


@njit(cache=True)
def _run(n, i, searching, orbits, gx, gy, has_g, cx, cy, has_c, radius, sweep, k, s, cp, count, buf,
         wk, rk, static_a, static_b):
    """`_steps` as one compiled call (Controller.run)."""
    _steps(n, i, searching, orbits, gx, gy, has_g, cx, cy, has_c, radius, sweep, k, s, cp, count,
           buf, wk, rk, static_a, static_b)


# `look_constants`, in order
(HEAD, WIDTH, FOCAL, HORIZON, LED_DROP, IMAGE_H, CAM_H, HALF_BODY, MIN_AREA, LED_MIN_AREA,
 CENTRE_TOL) = range(11)


def look_constants(task: GuidingTask) -> np.ndarray:
    """The numbers a quick look reads (`_quick_look_nb`)."""
    c, p = task.camera, task.perception
    return np.array([c.head_offset, c.width, c.focal_length, c.horizon_row,
                     c.height - task.leds.height, c.image_height, c.height, task.robot.width / 2,
                     p.min_area, p.led_min_area, task.primitives.search_centre_tolerance])


@njit(cache=True, inline="always")
def _guided_estimate_nb(stats, x, y, yaw, body_angle, lk):
    """`update_estimates` of a quick look's percept (the guided robot only; its cage is None),
    from colour_stats' stats and the camera pose (x, y, yaw): (seen, gx, gy, side)."""
    seen, u, _, v_max = blob_nb(stats, BODY_I, lk[MIN_AREA])
    if not seen:
        return False, 0.0, 0.0, 0.0
    f, horizon = lk[FOCAL], lk[HORIZON]
    zsum, nz = 0.0, 0              # sum(zs) / len(zs) over the LEDs seen below the horizon
    for c in (FRONT_I, BACK_I):
        led, _, v, _ = blob_nb(stats, c, lk[LED_MIN_AREA])
        if led and v > horizon:
            zsum += f * lk[LED_DROP] / (v - horizon)
            nz += 1
    if nz > 0:
        z = zsum / nz
    else:                          # _floor_depth of the body's lowest row, or the image's
        below = (v_max if v_max < lk[IMAGE_H] else lk[IMAGE_H]) - horizon
        if not below > 0:
            raise ValueError("the guided robot's lowest row is above the horizon")
        z = f * lk[CAM_H] / below + lk[HALF_BODY]
    lat = z * (lk[WIDTH] / 2 - u) / f                      # _to_world
    cy, sy = np.cos(yaw), np.sin(yaw)
    gx, gy = x + z * cy - lat * sy, y + z * sy + lat * cy
    a = np.arctan2(gy - y, gx - x) - body_angle            # _side
    return True, gx, gy, 1.0 if np.sin(a) >= 0 else -1.0


@njit(cache=True)
def _looking(n, every, colour, i, searching, orbits, guided, cx, cy, has_c, cage_side, search,
             radius, k, s, cp, count, buf, wk, rk, static_a, static_b, img, lab, scene, lut, stats,
             no_mask, lk):
    """A whole primitive between two decisions in one compiled call: n physics steps, a
    quick look every `every` steps (not at n, where the decision's own look follows), as
    `GuidingEnv.run_primitive` takes them with its per-step path. The look of a search
    (colour: COLOURS index of its target) feeds `Controller.look` (search = [found, side,
    side known], in place); the others' refresh the guided robot's estimate (guided = [x, y,
    known, side], in place), as `update_estimates` does with a percept of `Perception(...,
    cage=False)`. img, lab: scratch images; scene: `CameraModel`'s; lut, stats, no_mask:
    `Perception`'s; lk: `look_constants`."""
    done = 0
    while done < n:
        m = every if every < n - done else n - done
        sweep = 0.0                                        # Controller._sweep
        if searching and search[0] == 0.0:
            sweep = search[1] if search[2] != 0.0 else (guided[3] if i == 5 else cage_side)
        _steps(m, i, searching, orbits, guided[0], guided[1], guided[2] != 0.0, cx, cy, has_c,
               radius, sweep, k, s, cp, count, buf, wk, rk, static_a, static_b)
        done += m
        if done == n:
            break
        pa, neck = s[QA], s[NECK]                          # GuidingWorld.camera_pose
        x, y, yaw = s[QX] + lk[HEAD] * np.cos(pa), s[QY] + lk[HEAD] * np.sin(pa), pa + neck
        _raster(img, lab, x, y, yaw, s[GX], s[GY], s[GA], *scene)
        if colour >= 0:                                    # Perception.detect, Controller.look
            colour_stats(img, lut, 1 << colour, stats, no_mask, -1)
            seen, u, _, _ = blob_nb(stats, colour, lk[MIN_AREA])
            if seen:
                W = lk[WIDTH]
                if abs(u / W - 0.5) <= lk[CENTRE_TOL]:
                    search[0] = 1.0
                search[1], search[2] = (1.0 if u < W / 2 else -1.0), 1.0
        else:                                  # Perception(cage=False), update_estimates
            colour_stats(img, lut, NO_CAGE, stats, no_mask, -1)
            seen, gx, gy, side = _guided_estimate_nb(stats, x, y, yaw, pa, lk)
            if seen:
                guided[0], guided[1], guided[2], guided[3] = gx, gy, 1.0, side


class Controller:
    """Runs primitive `index` on a world: `step` takes one physics step (its command
    compiled), `run` n of them and `run_looking` the whole primitive with its quick looks,
    each as one compiled call; `command` is the reference (the command `GuidingWorld.step`
    takes). The tests hold each to the one before it."""

    def __init__(self, task: GuidingTask, world: GuidingWorld, est: Estimates, index: int):
        self.task, self.world, self.est, self.index = task, world, est, index
        self.found = False
        self.side: float | None = None     # a search's sweep direction once it saw its target
        p = world.guiding.pose
        g = est.guided
        self.radius = math.hypot(p.x - g[0], p.y - g[1]) if g is not None else 0.0
        # read once: command() and step() run every physics step
        self._searching = index in SEARCHES
        self._top = task.robot.top_speed
        self._head_offset, self._neck_max = task.camera.head_offset, task.camera.neck_max
        self._dt = task.physics_dt
        self._k = plan_constants(task)
        self._orbits = index in (1, 2, 3)     # the primitives that need r (step)
        self._look = look_constants(task)

    def _sweep(self) -> float:
        """A search's sweep direction until it has found its target, else 0."""
        if not self._searching or self.found:
            return 0.0
        if self.side is not None:
            return self.side
        return self.est.guided_side if self.index == 5 else self.est.cage_side

    def step(self, rng) -> None:
        """One physics step of the primitive: `world.step(*self.command(), rng)`, the command
        compiled (the path of a caller that needs every step, and `run`'s reference)."""
        w, est = self.world, self.est
        px, py, pa = w.guiding.pose
        g, c = est.guided, est.cage
        if g is None:
            gx = gy = r = 0.0
        else:
            gx, gy = g
            r = math.hypot(gx - px, gy - py) if self._orbits else 0.0
        cx, cy = c if c is not None else (0.0, 0.0)
        w.step_driven(*_plan(self.index, self._searching, px, py, pa, w.neck, gx, gy, g is not None,
                             r, cx, cy, c is not None, self.radius, self._sweep(), self._k), rng)

    def run(self, n: int, rng) -> None:
        """n physics steps of the primitive, `step` n times as one compiled loop (no look
        between them: the estimates and a search's sweep stay as they are)."""
        w, est = self.world, self.est
        g, c = est.guided, est.cage
        gx, gy = g if g is not None else (0.0, 0.0)
        cx, cy = c if c is not None else (0.0, 0.0)
        cm = w.chipmunk
        _run(n, self.index, self._searching, self._orbits, gx, gy, g is not None, cx, cy,
             c is not None, self.radius, self._sweep(), self._k, w.save_state(), cm.use(rng),
             cm.count, cm.buffer, w.world_constants, w.rule_constants, w._static_a, w._static_b)
        w.load_state()

    def run_looking(self, n: int, every: int, rng, camera: CameraModel,
                    perception: Perception) -> None:
        """The whole primitive, n physics steps with a quick look every `every` steps (not
        at n), as one compiled call: what `GuidingEnv.run_primitive` does step by step with
        its hook (`step`, `look`, `update_estimates`), held equal to it by the tests."""
        w, est = self.world, self.est
        g, c = est.guided, est.cage
        guided = np.array([*(g if g is not None else (0.0, 0.0)), g is not None, est.guided_side])
        search = np.array([self.found, self.side or 0.0, self.side is not None])
        colour = COLOURS.index(SEARCHES[self.index]) if self._searching else -1
        cx, cy = c if c is not None else (0.0, 0.0)
        cm = w.chipmunk
        _looking(n, every, colour, self.index, self._searching, self._orbits, guided, cx, cy,
                 c is not None, est.cage_side, search, self.radius, self._k, w.save_state(),
                 cm.use(rng), cm.count, cm.buffer, w.world_constants, w.rule_constants, w._static_a,
                 w._static_b, *camera.scratch, camera._scene, perception._lut, perception._stats,
                 perception._no_mask, self._look)
        w.load_state()
        gx, gy, known, side = guided.tolist()
        if known:
            est.guided, est.guided_side = (gx, gy), side
        found, side, known = search.tolist()
        self.found, self.side = found != 0.0, side if known else None

    def _neck_toward(self, target) -> float:
        """Neck rate that turns the camera toward a world point (rate-limited by the world)."""
        if target is None:
            return 0.0
        px, py, pa = self.world.guiding.pose
        off = self._head_offset        # world.camera_pose(), spelt out
        x, y = px + off * cos(pa), py + off * sin(pa)
        want = atan2(target[1] - y, target[0] - x) - pa
        want = atan2(sin(want), cos(want))
        most = self._neck_max          # max(-most, min(most, want))
        want = want if want < most else most
        want = want if want > -most else -most
        return (want - self.world.neck) / self._dt

    def command(self) -> tuple[float, float, float]:
        """(v, omega, neck rate) for the next physics step."""
        if self._searching:
            return self._search()
        task, top, i = self.task, self._top, self.index
        p, g = self.world.guiding.pose, self.est.guided
        neck = self._neck_toward(g)
        if i == 6:
            c = self.est.cage
            if c is None:
                return 0.0, 0.0, neck
            return (*steer(task, p.angle, atan2(p.y - c[1], p.x - c[0]), top), neck)
        if i == 0 or g is None:
            return 0.0, 0.0, neck
        dx, dy = g[0] - p.x, g[1] - p.y
        toward = atan2(dy, dx)
        if i == 1:
            if math.hypot(dx, dy) <= task.primitives.approach_stop:
                return 0.0, 0.0, neck
            return (*steer(task, p.angle, toward, top), neck)
        if i == 4:   # backs away, facing the guided robot so the camera keeps it in view
            return (*steer(task, p.angle, toward, -top), neck)
        # A2 clockwise, A3 counter-clockwise: tangent to the circle around the estimate, pulled
        # back to the radius the primitive started at
        r = math.hypot(dx, dy)
        if r == 0.0:
            return 0.0, 0.0, neck
        ex, ey = -dx / r, -dy / r                       # outward radial unit vector
        sense = -1.0 if i == 2 else 1.0
        tx, ty = -ey * sense, ex * sense                # tangent, counter-clockwise for sense +1
        k = task.primitives.orbit_gain * (self.radius - r)
        vx, vy = top * tx + k * ex, top * ty + k * ey
        return (*steer(task, p.angle, atan2(vy, vx), top), neck)

    def _search(self) -> tuple[float, float, float]:
        if self.found:
            return 0.0, 0.0, 0.0
        cam = self.task.camera
        side = self.side if self.side is not None else (
            self.est.guided_side if self.index == 5 else self.est.cage_side)
        if abs(self.world.neck) >= cam.neck_max and self.world.neck * side > 0:
            return 0.0, side * cam.neck_speed, 0.0     # neck at its stop: the body turns on
        return 0.0, 0.0, side * cam.neck_speed

    def look(self, u: float | None) -> None:
        """A search's look through the camera (u: the target's weight centre, None if not
        seen): stop once the target is near the image centre, else turn toward it."""
        if u is None:
            return
        W = self.task.camera.width
        if abs(u / W - 0.5) <= self.task.primitives.search_centre_tolerance:
            self.found = True
        self.side = 1.0 if u < W / 2 else -1.0     # left of the image centre: turn left
