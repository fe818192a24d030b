"""The guiding task's physical world on pymunk 7: arena, cage, two tracked robots.

Top view, x east and y north, the arena's inside is [0, size]^2 and the cage stands against
the middle of the north wall, open toward c. Each robot is a dynamic box driven like pymunk's
tank example: a kinematic control body carries the commanded velocity and a pivot joint and a
gear joint with bounded force and torque drag the body after it. Robots therefore push each
other and stall at walls instead of being teleported.

The world owns the simulator state (a fresh pymunk Space per trial, so trials never share
contact caches and a seed replays bit for bit); the parameters stay in `GuidingTask`.

A physics step is taken two ways, held equal bit for bit by the tests: `step` /
`step_driven` from Python (the reference, and the path of callers that need every step), and
`physics_step_nb` from compiled code (primitives.Controller.run, many steps per call), which
works on `state` (the world's changing numbers as an array, `save_state` / `load_state`) and
calls chipmunk through `chipmunk.Chipmunk`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from math import atan2, cos, sin
from typing import NamedTuple

import numpy as np
import pymunk
from numba import njit
from pymunk._chipmunk_cffi import lib as _cp

from mlrl_cli.tasks.guiding import guided as mind
from mlrl_cli.tasks.guiding.chipmunk import (GUIDED_BODY, GUIDED_CONTROL, GUIDING_BODY,
                                             GUIDING_CONTROL, NEXT_DOUBLE, RANDOM_STATE, SPACE,
                                             SPACE_STEP, Chipmunk, call_double, call_void, drive,
                                             read_pose)
from mlrl_cli.tasks.guiding.config import GuidingTask
from mlrl_cli.tasks.guiding.geometry import box_corners, convex_gap, py_hypot


class Pose(NamedTuple):
    """A body's position [m] and heading [rad] in the world."""

    x: float
    y: float
    angle: float


_new_tuple = tuple.__new__     # Pose(x, y, a) without NamedTuple's Python-level __new__


@dataclass(frozen=True)
class Faces:
    """Vertical faces the camera and the IR sensors see: ends a, b [S, 2]."""

    a: np.ndarray
    b: np.ndarray


def arena_faces(task: GuidingTask) -> Faces:
    """The arena walls' inner faces: south, east, north, west."""
    s = task.arena.size
    pts = np.array([(0, 0), (s, 0), (s, s), (0, s)], dtype=float)
    return Faces(pts, np.roll(pts, -1, axis=0))


def cage_outline(task: GuidingTask) -> np.ndarray:
    """The cage as a U of 8 vertices [8, 2] (outer back-left first, then around the U); the
    closing edge lies on the arena's north wall and is no face."""
    ar = task.arena
    s, a, t = ar.size, ar.cage_inner / 2, ar.cage_wall_thickness
    cx = s / 2
    y0 = s - t - ar.cage_inner        # the open side
    return np.array([
        (cx - a - t, s), (cx - a - t, y0), (cx - a, y0), (cx - a, s - t),
        (cx + a, s - t), (cx + a, y0), (cx + a + t, y0), (cx + a + t, s),
    ], dtype=float)


def cage_faces(task: GuidingTask) -> Faces:
    v = cage_outline(task)
    return Faces(v[:-1], v[1:])


def cage_inside(task: GuidingTask, x: float, y: float, outline: np.ndarray | None = None) -> bool:
    """Is (x, y) within the cage's inner square? outline: `cage_outline(task)`, if the caller
    keeps it (it is built anew otherwise)."""
    v = cage_outline(task) if outline is None else outline
    return bool(v[2, 0] < x < v[4, 0] and v[2, 1] < y < v[3, 1])


def tracks(task: GuidingTask, v: float, omega: float) -> tuple[float, float]:
    """Clip a command to what two tracks of top_speed can do; turning has priority."""
    r = task.robot
    return tracks_nb(v, omega, r.top_speed, r.track_gauge)


def steer(task: GuidingTask, angle: float, heading: float, speed: float) -> tuple[float, float]:
    """Turn toward `heading` while driving at `speed` (negative: backwards), slowing while the
    heading error is large so the robot turns on the spot first."""
    r = task.robot
    return steer_nb(angle, heading, speed, r.top_speed, r.track_gauge, r.heading_gain)


@njit(cache=True)
def tracks_nb(v: float, omega: float, top: float, gauge: float) -> tuple[float, float]:
    """`tracks` for compiled code, of tracks of top speed `top` [m/s] and gauge `gauge` [m]."""
    w_max = 2 * top / gauge
    # max(lo, min(hi, x)) spelt out as Python evaluates it (min(a, b) is b if b < a else a),
    # NaN and signed zeros included
    omega = omega if omega < w_max else w_max
    omega = omega if omega > -w_max else -w_max
    v_max = top - abs(omega) * gauge / 2
    v = v if v < v_max else v_max
    return (v if v > -v_max else -v_max), omega


@njit(cache=True)
def steer_nb(angle: float, heading: float, speed: float, top: float, gauge: float,
             gain: float) -> tuple[float, float]:
    """`steer` for compiled code, with the robot's top speed, track gauge and heading gain."""
    err = np.arctan2(np.sin(heading - angle), np.cos(heading - angle))
    c = np.cos(err)
    return tracks_nb(speed * (c if c > 0.0 else 0.0), gain * err, top, gauge)


@njit(cache=True, inline="always")
def guided_command_nb(px, py, pa, qx, qy, qa, random_turn, cp, wk, rk, static_a, static_b):
    """`GuidingWorld.guided_command` for compiled code, from the guided robot's pose (p) and
    the guiding robot's (q), the drawn turn, the random source in the handles cp (`Chipmunk`)
    and constants wk (`world_constants`) and rk (guided.rule_constants): (v, omega,
    random_turn, FL, FR, RL, RR, near)."""
    fl, fr, rl, rr, near = mind.senses(px, py, pa, qx, qy, qa, wk[HALF_L], wk[HALF_W], wk[IR_ANGLE],
                                       wk[IR_RANGE], wk[REACH], static_a, static_b)
    if fl and fr:
        if random_turn == 0.0:
            random_turn = 1.0 if call_double(cp[NEXT_DOUBLE], cp[RANDOM_STATE]) < 0.5 else -1.0
    else:
        random_turn = 0.0
    avoids, v, w = mind.avoidance_nb(fl, fr, rl, rr, random_turn, rk)
    if not avoids:
        vx, vy = mind.field_velocity_nb(px, py, near, qx, qy, rk)
        speed = py_hypot(vx, vy)
        if speed == 0.0:
            v, w = 0.0, 0.0
        else:
            v, w = steer_nb(pa, np.arctan2(vy, vx), speed, wk[TOP], wk[GAUGE], wk[GAIN])
    return v, w, random_turn, fl, fr, rl, rr, near


# `GuidingWorld.state`: the world's changing numbers, as compiled code reads and writes them
GX, GY, GA, QX, QY, QA, NECK, TURN, IR, NEAR, STEPS = range(11)
N_STATE = 11

# `world_constants`, in order
HALF_L, HALF_W, IR_ANGLE, IR_RANGE, REACH, TOP, GAUGE, GAIN, DT = range(9)


def world_constants(task: GuidingTask) -> np.ndarray:
    """The numbers the compiled physics step reads (`physics_step_nb`)."""
    r, g = task.robot, task.guided
    return np.array([r.length / 2, r.width / 2, g.ir_angle, g.ir_range, g.approach_radius,
                     r.top_speed, r.track_gauge, r.heading_gain, task.physics_dt])


@njit(cache=True, inline="always")
def physics_step_nb(s, vx, vy, omega, neck, cp, count, buf, wk, rk, static_a, static_b):
    """`GuidingWorld.step_driven` for compiled code, on the world's state s (GX ... STEPS,
    updated in place) and its chipmunk handles (`Chipmunk`, drawing from its random source)."""
    v, w, turn, fl, fr, rl, rr, near = guided_command_nb(s[GX], s[GY], s[GA], s[QX], s[QY], s[QA],
                                                         s[TURN], cp, wk, rk, static_a, static_b)
    s[TURN] = turn
    s[IR] = fl * 1 + fr * 2 + rl * 4 + rr * 8
    s[NEAR] = near
    a = s[GA]
    drive(cp, count, buf, GUIDED_CONTROL, v * np.cos(a), v * np.sin(a), w)
    drive(cp, count, buf, GUIDING_CONTROL, vx, vy, omega)
    s[NECK] = neck
    call_void(cp[SPACE_STEP], cp[SPACE], wk[DT])
    s[GX], s[GY], s[GA] = read_pose(cp, count, buf, GUIDED_BODY)
    s[QX], s[QY], s[QA] = read_pose(cp, count, buf, GUIDING_BODY)
    s[STEPS] += 1


class _Robot:
    """A box body and its kinematic control body (pymunk's tank example); the world drives
    the control body (GuidingWorld.step_driven)."""

    def __init__(self, task: GuidingTask, space: pymunk.Space, pose: Pose):
        r = task.robot
        self.body = pymunk.Body(r.mass, pymunk.moment_for_box(r.mass, (r.length, r.width)))
        self.body.position = (pose.x, pose.y)
        self.body.angle = pose.angle
        self.shape = pymunk.Poly.create_box(self.body, (r.length, r.width))
        self.shape.friction = 0.0   # track grip is the joints' job; contacts only push
        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.control.position = (pose.x, pose.y)
        pivot = pymunk.PivotJoint(self.control, self.body, (0, 0), (0, 0))
        pivot.max_bias = 0.0        # match velocities only, never snap positions
        pivot.max_force = r.drive_force
        gear = pymunk.GearJoint(self.control, self.body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = r.drive_torque
        space.add(self.body, self.shape, self.control, pivot, gear)
        self.sync()

    def sync(self) -> None:
        """Read the pose once after each physics step (the controllers read it many times),
        by the C calls pymunk's own properties make, without their Python wrappers. The
        chipmunk body is read through its pymunk Body each time, never kept apart from it:
        see `GuidingWorld.close`."""
        body = self.body._body
        p = _cp.cpBodyGetPosition(body)
        self.pose = _new_tuple(Pose, (p.x, p.y, _cp.cpBodyGetAngle(body)))


class GuidingWorld:
    """Arena, cage, the guided robot (white, autonomous) and the guiding robot (black, neck).

    `step(v, omega, neck_rate, rng)` advances one physics step: the guided robot decides by its
    IR sensors and the field, the guiding robot follows the given command.
    """

    def __init__(self, task: GuidingTask, guided: Pose, guiding: Pose, neck: float = 0.0):
        self.task = task
        self.space = pymunk.Space()
        self.space.iterations = task.solver_iterations
        self.space.collision_slop = task.collision_slop
        self._add_statics()
        self.guided = _Robot(task, self.space, guided)
        self.guiding = _Robot(task, self.space, guiding)
        self.neck = neck
        self.steps = 0           # physics steps taken; time is steps * dt, never accumulated
        self.random_turn = 0.0   # the drawn direction of Table 4's 'at random' row, 0 when unset
        self.ir = (False, False, False, False)     # FL, FR, RL, RR at the last step
        self.fleeing = False     # the guiding robot within approach_radius: the flow is Fig. 4
        #                          right's (followed when the IR sensors see nothing)
        self._static_a = np.ascontiguousarray(np.concatenate([arena_faces(task).a, cage_faces(task).a]))
        self._static_b = np.ascontiguousarray(np.concatenate([arena_faces(task).b, cage_faces(task).b]))
        r, g, cam = task.robot, task.guided, task.camera
        self._senses_args = (r.length / 2, r.width / 2, g.ir_angle, g.ir_range, g.approach_radius,
                             self._static_a, self._static_b)
        self._steering = (r.top_speed, r.track_gauge, r.heading_gain)
        self._dt, self._neck_speed, self._neck_max = task.physics_dt, cam.neck_speed, cam.neck_max
        # the compiled steps' view (Controller.run): the state and its constants
        self.chipmunk = Chipmunk(self.space, self.guided.body, self.guided.control,
                                 self.guiding.body, self.guiding.control)
        self.state = np.zeros(N_STATE)
        self.world_constants = world_constants(task)
        self.rule_constants = mind.rule_constants(task)

    def _add_statics(self) -> None:
        ar = self.task.arena
        s, t = ar.size, ar.wall_thickness
        sb = self.space.static_body
        boxes = [((-t, -t), (s + t, 0)), ((-t, s), (s + t, s + t)),
                 ((-t, 0), (0, s)), ((s, 0), (s + t, s))]
        v = cage_outline(self.task)
        boxes += [(tuple(v[1]), (v[2, 0], s)), ((v[2, 0], v[3, 1]), (v[5, 0], s)),
                  ((v[5, 0], v[5, 1]), (v[7, 0], s))]
        for (x0, y0), (x1, y1) in boxes:
            self.space.add(pymunk.Poly(sb, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]))

    # -- what the robots' senses and the camera need ------------------------------------------
    def corners(self, which: str) -> np.ndarray:
        p = (self.guided if which == "guided" else self.guiding).pose
        return box_corners(p.x, p.y, p.angle, self.task.robot.length, self.task.robot.width)

    def camera_pose(self) -> tuple[float, float, float]:
        """Camera position (x, y) on the neck axis and its yaw in the world [rad]."""
        p = self.guiding.pose
        off = self.task.camera.head_offset
        return p.x + off * math.cos(p.angle), p.y + off * math.sin(p.angle), p.angle + self.neck

    def body_gap(self) -> float:
        """Distance between the two robots' bodies [m] (0 when touching)."""
        return convex_gap(self.corners("guided"), self.corners("guiding"))

    # -- one physics step ---------------------------------------------------------------------
    def guided_command(self, rng: np.random.Generator) -> tuple[float, float]:
        """The guided robot's (v, omega): Table 4 first, else the force field."""
        px, py, pa = self.guided.pose
        qx, qy, qa = self.guiding.pose
        fl, fr, rl, rr, near = mind.senses(px, py, pa, qx, qy, qa, *self._senses_args)
        self.ir = (fl, fr, rl, rr)
        if fl and fr:
            if self.random_turn == 0.0:
                self.random_turn = 1.0 if rng.random() < 0.5 else -1.0
        else:
            self.random_turn = 0.0
        cmd = mind.avoidance(self.task, self.ir, self.random_turn)
        self.fleeing = near
        if cmd is not None:
            return cmd
        vx, vy = mind.field_velocity(self.task, px, py, (qx, qy) if near else None)
        speed = math.hypot(vx, vy)
        if speed == 0.0:
            return 0.0, 0.0
        return steer_nb(pa, atan2(vy, vx), speed, *self._steering)

    def step(self, v: float, omega: float, neck_rate: float, rng: np.random.Generator) -> None:
        """One physics step; (v, omega) is the guiding robot's command (clipped to its tracks)."""
        v, omega = tracks(self.task, v, omega)
        a = self.guiding.pose[2]
        speed, most = self._neck_speed, self._neck_max     # clip as max(-a, min(a, x)) does
        rate = neck_rate if neck_rate < speed else speed
        rate = rate if rate > -speed else -speed
        neck = self.neck + rate * self._dt
        neck = neck if neck < most else most
        self.step_driven(v * cos(a), v * sin(a), omega, neck if neck > -most else -most, rng)

    def step_driven(self, vx: float, vy: float, omega: float, neck: float, rng: np.random.Generator) -> None:
        """`step` with the guiding robot's part done (by `step`, or compiled by
        `Controller.step`): its control body's velocity (vx, vy, omega) and the neck's new
        angle. The guided robot decides, both control bodies take their velocities (the tank
        example's drive), chipmunk steps, the poses are read."""
        guided, guiding = self.guided, self.guiding
        v, w = self.guided_command(rng)
        a = guided.pose[2]
        # the C calls of pymunk's velocity properties, without their wrappers
        guided_control, guiding_control = guided.control._body, guiding.control._body
        _cp.cpBodySetVelocity(guided_control, (v * cos(a), v * sin(a)))
        _cp.cpBodySetAngularVelocity(guided_control, w)
        _cp.cpBodySetVelocity(guiding_control, (vx, vy))
        _cp.cpBodySetAngularVelocity(guiding_control, omega)
        self.neck = neck
        # Space.step without its wrapper: the world adds no callbacks and removes nothing
        # during a step, so the wrapper's bookkeeping around this call has nothing to do
        _cp.cpSpaceStep(self.space._space, self._dt)
        guided.sync()
        guiding.sync()
        self.steps += 1

    def close(self) -> None:
        """Tear the world down now, in order, in the calling thread (the one that owns it):
        the joints, shapes and bodies leave the space through pymunk's public API, then the
        compiled step's addresses are forgotten. Idempotent.

        Why: pymunk frees a space's chipmunk objects from finalizers. Every pymunk Body, Shape
        and joint is in a reference cycle (its cffi handle), so it is freed by the cyclic
        collector, in any thread that happens to collect (cffi releases the GIL around each
        chipmunk call), while the space's own finalizer lists its bodies and then removes them
        one by one. A world that kept a chipmunk pointer apart from its pymunk wrapper (as it
        once kept the space's, for the per-step calls) let that finalizer run after the
        wrappers had become garbage: a collection in another thread freed bodies still in the
        list, and the finalizer removed freed memory from the space (SIGSEGV at reset, issue
        20). A world torn down here leaves the space with nothing to free but its static body,
        which the Space itself holds; and no pointer of the world outlives its wrapper."""
        if self.chipmunk is None:
            return
        self.chipmunk.close()
        self.chipmunk = None
        space = self.space
        space.remove(*space.constraints)
        space.remove(*space.shapes)
        space.remove(*space.bodies)

    def save_state(self) -> np.ndarray:
        """`state` from the world's attributes, for compiled steps (`load_state` after them)."""
        s = self.state
        s[GX], s[GY], s[GA] = self.guided.pose
        s[QX], s[QY], s[QA] = self.guiding.pose
        fl, fr, rl, rr = self.ir
        s[NECK], s[TURN], s[IR], s[NEAR] = self.neck, self.random_turn, fl + 2 * fr + 4 * rl + 8 * rr, self.fleeing
        s[STEPS] = self.steps
        return s

    def load_state(self) -> None:
        """The world's attributes from `state`, after compiled steps."""
        s = self.state.tolist()
        self.guided.pose = _new_tuple(Pose, (s[GX], s[GY], s[GA]))
        self.guiding.pose = _new_tuple(Pose, (s[QX], s[QY], s[QA]))
        ir = int(s[IR])
        self.ir = (ir & 1 != 0, ir & 2 != 0, ir & 4 != 0, ir & 8 != 0)
        self.neck, self.random_turn, self.fleeing = s[NECK], s[TURN], s[NEAR] != 0.0
        self.steps = int(s[STEPS])

    @property
    def time(self) -> float:
        """Simulated time since the trial began [s]."""
        return self.steps * self.task.physics_dt
