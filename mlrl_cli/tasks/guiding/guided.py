"""The guided robot's mind: IR collision avoidance (paper, Table 4) over a force field (Fig. 4).

Pure functions of poses and parameters; `GuidingWorld` calls them once per physics step. A
command is (v, omega): forward speed [m/s] and turning rate [rad/s] of the body.
"""
from __future__ import annotations

import math

import numpy as np

from numba import njit

from mlrl_cli.tasks.guiding.config import GuidingTask
from mlrl_cli.tasks.guiding.geometry import box_corners, box_gap, box_xs_ys, py_hypot, ray_hit

# Which sensor sits where: the order of `ir_rays` and of the booleans `senses` returns.
FL, FR, RL, RR = range(4)


def ir_rays(task: GuidingTask, x: float, y: float, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Origins [4, 2] and unit directions [4, 2] of the sensors FL, FR, RL, RR: at the body's
    corners, each ir_angle outward from the side-parallel direction (paper, Table 1)."""
    r, g = task.robot, task.guided
    fl, rl, rr, fr = box_corners(x, y, angle, r.length, r.width)
    a = g.ir_angle
    headings = (angle + a, angle - a, angle + math.pi - a, angle + math.pi + a)
    dirs = np.array([(math.cos(h), math.sin(h)) for h in headings])
    return np.array([fl, fr, rl, rr]), dirs


@njit(cache=True)
def senses(x, y, angle, qx, qy, qa, half_l, half_w, ir_angle, ir_range, reach,
           static_a, static_b):
    """The guided robot's senses in one compiled call: which of FL, FR, RL, RR see a wall,
    the cage or the guiding robot (pose qx, qy, qa) within ir_range, and whether the guiding
    robot's body is within `reach` of its own (the flow change of Fig. 4).

    Called every physics step, so it works on scalars and tuples only: no array is made and
    no helper takes one (each would cost an allocation or reference counting per call)."""
    mx, my = box_xs_ys(x, y, angle, half_l, half_w)       # FL, RL, RR, FR corners
    ox, oy = box_xs_ys(qx, qy, qa, half_l, half_w)
    origin = (0, 3, 1, 2)                                  # FL, FR, RL, RR sensors' corners
    heading = (angle + ir_angle, angle - ir_angle, angle + np.pi - ir_angle, angle + np.pi + ir_angle)
    seen = 0                                               # bit r: sensor r sees something
    for r in range(4):
        px, py = mx[origin[r]], my[origin[r]]
        dx, dy = np.cos(heading[r]), np.sin(heading[r])
        for k in range(static_a.shape[0] + 4):
            if k < static_a.shape[0]:
                t = ray_hit(px, py, dx, dy, static_a[k, 0], static_a[k, 1], static_b[k, 0], static_b[k, 1])
            else:
                e, j = k - static_a.shape[0], (k - static_a.shape[0] + 1) % 4
                t = ray_hit(px, py, dx, dy, ox[e], oy[e], ox[j], oy[j])
            if t <= ir_range:
                seen |= 1 << r
                break
    near = np.hypot(x - qx, y - qy) <= reach + 2 * np.hypot(half_l, half_w) \
        and box_gap(mx, my, ox, oy) <= reach
    return seen & 1 != 0, seen & 2 != 0, seen & 4 != 0, seen & 8 != 0, near


def avoidance(task: GuidingTask, hits: tuple[bool, bool, bool, bool], random_turn: float):
    """Table 4, or None when nothing is detected. `random_turn` (+1 left, -1 right) is the
    direction drawn for 'turn left or right at random' (kept while both front sensors see).

    Rows in the paper's order: both front -> turn on the spot at random; both rear -> move
    forward; right only -> turn left; left only -> turn right. Choices where the paper is
    silent: 'right' and 'left' are the front sensors (a lone rear sensor moves forward like
    both rear, since turning on the spot would swing the rear into what it sees), and a front
    sensor outranks the rear ones.
    """
    fl, fr, rl, rr = hits
    if not any(hits):
        return None
    w = 2 * task.guided.avoid_turn_speed / task.robot.track_gauge
    if fl and fr:
        return 0.0, random_turn * w
    if fr:
        return 0.0, w          # turn left
    if fl:
        return 0.0, -w         # turn right
    return task.robot.top_speed, 0.0


def field_velocity(task: GuidingTask, x: float, y: float, fleeing_from: tuple[float, float] | None):
    """The force field at (x, y) as a desired velocity (vx, vy) [m/s].

    Normally toward c, slowing within slow_radius and zero within stop_radius (Fig. 4 left).
    While fleeing (Fig. 4 right): away from the guiding robot's centre at flee_speed, turned
    +flee_turn in the left half of the field and -flee_turn in the right half (spec).
    """
    g = task.guided
    cx, cy = task.centre
    if fleeing_from is not None:
        ax, ay = x - fleeing_from[0], y - fleeing_from[1]
        turn = g.flee_turn if x < cx else -g.flee_turn
        h = math.atan2(ay, ax) + turn
        return g.flee_speed * math.cos(h), g.flee_speed * math.sin(h)
    dx, dy = cx - x, cy - y
    dist = math.hypot(dx, dy)
    if dist <= g.stop_radius:
        return 0.0, 0.0
    speed = g.home_speed * min(1.0, dist / g.slow_radius)
    return speed * dx / dist, speed * dy / dist


# the numbers `avoidance_nb` and `field_velocity_nb` read, in the order of `rule_constants`
AVOID_TURN, GAUGE, TOP, HOME, SLOW, STOP, FLEE_SPEED, FLEE_TURN, CX, CY = range(10)


def rule_constants(task: GuidingTask) -> np.ndarray:
    """The parameters `avoidance` and `field_velocity` read, for their compiled twins."""
    r, g = task.robot, task.guided
    return np.array([g.avoid_turn_speed, r.track_gauge, r.top_speed, g.home_speed, g.slow_radius,
                     g.stop_radius, g.flee_speed, g.flee_turn, *task.centre])


@njit(cache=True, inline="always")
def avoidance_nb(fl, fr, rl, rr, random_turn, k):
    """`avoidance` for compiled code, constants k (`rule_constants`): (detected, v, omega)."""
    if not (fl or fr or rl or rr):
        return False, 0.0, 0.0
    w = 2 * k[AVOID_TURN] / k[GAUGE]
    if fl and fr:
        return True, 0.0, random_turn * w
    if fr:
        return True, 0.0, w
    if fl:
        return True, 0.0, -w
    return True, k[TOP], 0.0


@njit(cache=True, inline="always")
def field_velocity_nb(x, y, fleeing, fx, fy, k):
    """`field_velocity` for compiled code (fleeing from (fx, fy) when `fleeing`), constants k
    (`rule_constants`); math.hypot's twin keeps its every bit."""
    if fleeing:
        turn = k[FLEE_TURN] if x < k[CX] else -k[FLEE_TURN]
        h = np.arctan2(y - fy, x - fx) + turn
        return k[FLEE_SPEED] * np.cos(h), k[FLEE_SPEED] * np.sin(h)
    dx, dy = k[CX] - x, k[CY] - y
    dist = py_hypot(dx, dy)
    if dist <= k[STOP]:
        return 0.0, 0.0
    ratio = dist / k[SLOW]
    speed = k[HOME] * (ratio if ratio < 1.0 else 1.0)     # min(1.0, ratio)
    return speed * dx / dist, speed * dy / dist
