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

from mlrl_cli.envs.guiding.config import GuidingTask
from mlrl_cli.envs.guiding.perception import Percept
from mlrl_cli.envs.guiding.world import GuidingWorld, steer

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


def _to_world(task: GuidingTask, cam: tuple[float, float, float], u: float, z: float):
    """The floor point at depth z on the ray of column u, from camera pose cam = (x, y, yaw)."""
    f = task.camera.width / 2 / math.tan(task.camera.fov / 2)
    lat = z * (task.camera.width / 2 - u) / f
    x, y, yaw = cam
    return x + z * math.cos(yaw) - lat * math.sin(yaw), y + z * math.sin(yaw) + lat * math.cos(yaw)


def _floor_depth(task: GuidingTask, row: float) -> float | None:
    """Depth [m] of the floor seen at image row `row` (continuous), None above the horizon."""
    below = row - task.camera.horizon_row
    return task.camera.width / 2 / math.tan(task.camera.fov / 2) * task.camera.height / below \
        if below > 0 else None


def update_estimates(task: GuidingTask, est: Estimates, q: Percept, cam, body_angle: float) -> None:
    """Refresh the estimates from a percept taken at camera pose cam = (x, y, yaw)."""
    H = task.camera.image_height
    if q.body is not None:
        leds = [b for b in (q.led_front, q.led_back) if b is not None]
        depth_h = task.camera.height - task.leds.height
        f = task.camera.width / 2 / math.tan(task.camera.fov / 2)
        zs = [f * depth_h / (b.v - task.camera.horizon_row) for b in leds
              if b.v > task.camera.horizon_row]
        if zs:
            z = sum(zs) / len(zs)
        elif q.body.v_max < H:
            # the lowest row is the nearest face's foot; the centre lies about half a width behind
            z = _floor_depth(task, q.body.v_max) + task.robot.width / 2
        else:
            z = _floor_depth(task, H) + task.robot.width / 2   # runs off the image: nearer than this
        est.guided = _to_world(task, cam, q.body.u, z)
        est.guided_side = _side(est.guided, cam, body_angle)
    if q.cage is not None and q.cage_bottom is not None:
        z = _floor_depth(task, q.cage_bottom)
        if z is not None:
            est.cage = _to_world(task, cam, q.cage.u, z)
            est.cage_side = _side(est.cage, cam, body_angle)


def _side(p, cam, body_angle: float) -> float:
    a = math.atan2(p[1] - cam[1], p[0] - cam[0]) - body_angle
    return 1.0 if math.sin(a) >= 0 else -1.0


class Controller:
    """Runs primitive `index` on a world, one physics step at a time."""

    def __init__(self, task: GuidingTask, world: GuidingWorld, est: Estimates, index: int):
        self.task, self.world, self.est, self.index = task, world, est, index
        self.found = False
        self.side: float | None = None     # a search's sweep direction once it saw its target
        p = world.guiding.pose
        g = est.guided
        self.radius = math.hypot(p.x - g[0], p.y - g[1]) if g is not None else 0.0
        # read once: command() runs every physics step
        self._searching = index in SEARCHES
        self._top = task.robot.top_speed
        self._head_offset, self._neck_max = task.camera.head_offset, task.camera.neck_max
        self._dt = task.physics_dt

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
