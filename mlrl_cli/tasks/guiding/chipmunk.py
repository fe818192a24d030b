"""Chipmunk's C functions, and numpy's bit generator, called from compiled code.

The guiding world's compiled physics step (world.physics_step_nb) calls chipmunk's C functions
by their addresses in pymunk's cffi module, and a Generator's next_double by its address, with
pointers and doubles only: chipmunk's own accessors pass a cpVect (two doubles) by value,
which has no portable declaration here, so positions and velocities go through pymunk's batch
iterators (pymunk.batch's machinery, called on one body at a time) and a float buffer of ours.
Addresses are data (int64 arrays), never constants of the compiled code, so numba's cache
stays valid from one process to the next. `Chipmunk` checks the route against pymunk's public
API on every world, and the tests hold whole trajectories equal to pymunk's.
"""
from __future__ import annotations

import ctypes

import numpy as np
import pymunk
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic
from pymunk._chipmunk_cffi import ffi as _ffi
from pymunk._chipmunk_cffi import lib as _cp
from pymunk.batch import BodyFields, get_body_layout


def _pointer_or_double(t):
    return ir.DoubleType() if isinstance(t, types.Float) else ir.IntType(8).as_pointer()


def _c_call(returns, *arg_types):
    """The codegen of a call through a function address: integer arguments go as pointers
    (void *), floats as doubles."""
    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(returns, [_pointer_or_double(t) for t in arg_types])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        values = [builder.inttoptr(v, ir.IntType(8).as_pointer()) if isinstance(t, types.Integer)
                  else context.cast(builder, v, t, types.float64) for t, v in zip(arg_types, args[1:])]
        out = builder.call(f, values)
        return context.get_dummy_value() if isinstance(returns, ir.VoidType) else out
    return codegen


@intrinsic
def call_void(typingctx, address, a, b):
    """void f(a, b) for the C function at `address` (int64), from compiled code."""
    return types.void(address, a, b), _c_call(ir.VoidType(), a, b)


@intrinsic
def call_double(typingctx, address, a):
    """double f(a) for the C function at `address` (int64), from compiled code."""
    return types.float64(address, a), _c_call(ir.DoubleType(), a)


def _address(name: str) -> int:
    return int(_ffi.cast("uintptr_t", _ffi.addressof(_cp, name)))


def random_source(rng: np.random.Generator) -> tuple[int, int]:
    """(next_double, its state) of a Generator's bit generator: `call_double(*source)` is
    rng.random(), drawn from and advancing the same stream (numpy's Generator.random() is this
    call), without a Generator object for numba to unbox (some 20 us a call)."""
    c = rng.bit_generator.ctypes
    return ctypes.cast(c.next_double, ctypes.c_void_p).value, c.state_address


# `Chipmunk.handles`: the C functions, the space, the bodies, the batch requests and where the
# buffer holds what; then the random source (set per call)
(SPACE_STEP, BODY_GET, BODY_SET, SPACE, GUIDED_BODY, GUIDED_CONTROL, GUIDING_BODY, GUIDING_CONTROL,
 GET_REQUEST, SET_REQUEST, POSITION_AT, ANGLE_AT, VELOCITY_AT, SPIN_AT, NEXT_DOUBLE,
 RANDOM_STATE) = range(16)
_FUNCTIONS = [_address(name) for name in ("cpSpaceStep", "pmSpaceBodyGetIteratorFuncBatched",
                                          "pmSpaceBodySetIteratorFuncBatched")]
_GET_FIELDS = BodyFields.POSITION | BodyFields.ANGLE
_SET_FIELDS = BodyFields.VELOCITY | BodyFields.ANGULAR_VELOCITY


class Chipmunk:
    """What compiled code needs to drive one world's chipmunk space: `handles` (int64
    addresses and buffer offsets, indexed by SPACE ... SPIN_AT), `buffer` (float64, the batch
    iterators' values) and `count` (int32 view of the buffer's fill count, reset before each
    iterator call so that every call reads or writes from the buffer's start)."""

    def __init__(self, space: pymunk.Space, guided: pymunk.Body, guided_control: pymunk.Body,
                 guiding: pymunk.Body, guiding_control: pymunk.Body):
        self.buffer = np.zeros(8)
        self._array = _ffi.new("pmFloatArray *")
        self._array.num, self._array.max = 0, len(self.buffer)   # never full: never reallocated
        self._array.arr = _ffi.from_buffer("double[]", self.buffer)
        int_size = _ffi.sizeof("int")
        at = _ffi.offsetof("pmFloatArray", "num") // int_size
        self.count = np.frombuffer(_ffi.buffer(self._array), dtype=f"i{int_size}")[at:at + 1]
        self._requests = []
        for fields in (_GET_FIELDS, _SET_FIELDS):
            request = _ffi.new("pmBatchedData *")
            request.floatArray, request.fields = self._array, fields.value
            self._requests.append(request)
        get, put = get_body_layout(_GET_FIELDS), get_body_layout(_SET_FIELDS)
        address = [space._space, guided._body, guided_control._body, guiding._body,
                   guiding_control._body, *self._requests]
        self.handles = np.array(_FUNCTIONS + [int(_ffi.cast("uintptr_t", a)) for a in address] +
                                [get[BodyFields.POSITION][0], get[BodyFields.ANGLE][0],
                                 put[BodyFields.VELOCITY][0], put[BodyFields.ANGULAR_VELOCITY][0],
                                 0, 0], dtype=np.int64)
        self._rng = None
        self.closed = False
        self._check(guided, guided_control)

    def close(self) -> None:
        """Forget every address (the world's space is going): `use` refuses from now on, so no
        compiled call can reach freed memory."""
        self.handles[:] = 0
        self._rng = None
        self.closed = True

    def use(self, rng: np.random.Generator) -> np.ndarray:
        """The handles, drawing from rng (its `random_source`, looked up when rng changes)."""
        if self.closed:
            raise RuntimeError("this world is closed: its chipmunk space is gone")
        if rng is not self._rng:
            self.handles[NEXT_DOUBLE], self.handles[RANDOM_STATE] = random_source(rng)
            self._rng = rng       # held: the handles point into its bit generator
        return self.handles

    def _check(self, body: pymunk.Body, control: pymunk.Body) -> None:
        """The batch route reads and writes what pymunk's properties do (pymunk.batch is
        experimental and may change; a wrong layout would move robots silently): body's pose
        read, and control's velocity written (and set back to rest: a kinematic body at rest)."""
        got = read_pose(self.handles, self.count, self.buffer, GUIDED_BODY)
        x, y = body.position
        if got != (x, y, body.angle):
            raise RuntimeError(f"pymunk {pymunk.version}: its batch iterators do not read bodies "
                               f"as this module expects ({got} for {(x, y, body.angle)})")
        drive(self.handles, self.count, self.buffer, GUIDED_CONTROL, 0.25, -0.5, 0.75)
        written = (*control.velocity, control.angular_velocity)
        drive(self.handles, self.count, self.buffer, GUIDED_CONTROL, 0.0, 0.0, 0.0)
        if written != (0.25, -0.5, 0.75):
            raise RuntimeError(f"pymunk {pymunk.version}: its batch iterators do not write bodies "
                               f"as this module expects ({written} for (0.25, -0.5, 0.75))")


@njit(cache=True, inline="always")
def read_pose(cp, count, buf, body):
    """(x, y, angle) of body `body` (GUIDED_BODY or GUIDING_BODY) through the batch getter."""
    count[0] = 0
    call_void(cp[BODY_GET], cp[body], cp[GET_REQUEST])
    at = cp[POSITION_AT]
    return buf[at], buf[at + 1], buf[cp[ANGLE_AT]]


@njit(cache=True, inline="always")
def drive(cp, count, buf, control, vx, vy, omega):
    """Set a control body's velocity (vx, vy) and angular velocity through the batch setter."""
    at = cp[VELOCITY_AT]
    buf[at], buf[at + 1], buf[cp[SPIN_AT]] = vx, vy, omega
    count[0] = 0
    call_void(cp[BODY_SET], cp[control], cp[SET_REQUEST])
