"""Physics and the guided robot's rules in the guiding task's pymunk world."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from mlrl_cli.tasks.guiding import guided
from mlrl_cli.tasks.guiding.config import GuidingTask
from mlrl_cli.tasks.guiding.world import GuidingWorld, Pose, cage_outline

TASK = GuidingTask()
S = TASK.arena.size
CX, CY = TASK.centre
HALF_L, HALF_W = TASK.robot.length / 2, TASK.robot.width / 2
TURN = 2 * TASK.guided.avoid_turn_speed / TASK.robot.track_gauge
RULES = GuidingWorld(TASK, Pose(1.0, 1.0, 0.0), Pose(2.0, 2.0, 0.0)).params.guided


def field_velocity(x, y, fleeing_from=None):
    """The field at (x, y), fleeing from fleeing_from if given."""
    fx, fy = fleeing_from if fleeing_from is not None else (0.0, 0.0)
    return guided.field_velocity(x, y, fleeing_from is not None, fx, fy, RULES)


def avoidance(hits, random_turn):
    """Table 4's (v, omega) for the sensors' hits (FL, FR, RL, RR), None when none sees."""
    detected, v, omega = guided.avoidance(sum(h << r for r, h in enumerate(hits)), random_turn, RULES)
    return (v, omega) if detected else None
PARKED = Pose(0.3, 0.3, 0.0)          # the guiding robot out of the way, in a corner
# pymunk finds a contact after the step that makes it, so a body may sink into another by up
# to one step's travel at top speed (1 cm at 1/20 s); passing through would be far more
STEP_TRAVEL = TASK.robot.top_speed * TASK.physics_dt


def run(world, seconds, command=(0.0, 0.0, 0.0), rng=None, each=None):
    rng = rng or np.random.default_rng(0)
    for _ in range(round(seconds / TASK.physics_dt)):
        world.step(*(command(world) if callable(command) else command), rng)
        if each is not None:
            each(world)


def test_defaults_follow_the_paper_and_bad_values_are_rejected():
    assert (TASK.robot.length, TASK.robot.width, TASK.robot.mass) == (0.25, 0.12, 0.855)
    assert (TASK.camera.width, TASK.camera.image_height, TASK.camera.fov) == (128, 32, 2.0)
    assert TASK.primitives.durations == (1, 1, 2, 2, 1, 1, 5, 1)
    assert TASK.rewards.success == 10
    # the flee reach departs from the paper's 0.15 m: calibrated with the references (issue 9)
    assert TASK.guided.approach_radius == 0.3 > TASK.guided.ir_range
    for bad in ({"physics_dt": 0}, {"robot": {"mass": -1}}, {"camera": {"fov": 4}},
                {"arena": {"cage_inner": 2.9}}, {"robot": {"wheels": 3}}, {"kind": "capture"},
                {"palette": {"cage": [0, 300, 0]}}, {"primitives": {"durations": [1] * 7}},
                {"primitives": {"durations": [1, 1, 2, 2, 1, 1, 0, 1]}},
                {"start": {"guided_radius": 0.9}}, {"start": {"wall_margin": 1.5}},
                {"start": {"min_separation": 0.1}}, {"guided": {"flee_speed": 0.3}},
                {"guided": {"home_speed": 0}}):
        with pytest.raises(ValidationError):
            GuidingTask(**bad)
    for name, field in GuidingTask.model_fields.items():
        sub = field.annotation
        fields = sub.model_fields.items() if hasattr(sub, "model_fields") else [(name, field)]
        for n, f in fields:
            assert f.description and ("(paper" in f.description or "(choice" in f.description
                                      or n in ("kind",) or hasattr(f.annotation, "model_fields")), n


@pytest.mark.parametrize("start", [(0.6, 0.6, 0.0), (2.4, 0.7, 2.0), (0.5, 2.0, -1.0), (2.5, 1.5, 3.0)])
def test_guided_robot_left_alone_reaches_the_field_centre(start):
    far = Pose(2.7, 0.3, 0.0) if start[0] < CX else PARKED
    w = GuidingWorld(TASK, Pose(*start), far)
    run(w, 40)
    p = w.guided.pose
    assert math.hypot(p.x - CX, p.y - CY) <= TASK.guided.stop_radius + 0.01


def test_force_field_points_to_centre_or_away_turned_by_half():
    vx, vy = field_velocity(0.5, 1.5)
    assert vx == pytest.approx(TASK.robot.top_speed) and vy == pytest.approx(0)
    assert field_velocity(CX, CY + 0.01) == (0.0, 0.0)
    slow = field_velocity(CX + 0.15, CY)
    assert math.hypot(*slow) == pytest.approx(TASK.robot.top_speed * 0.15 / TASK.guided.slow_radius)
    # approached from below (Fig. 4 right): away is north, turned +45 deg left, -45 deg right
    for x, expected in ((1.0, 135.0), (2.0, 45.0)):
        vx, vy = field_velocity(x, 1.5, (x, 1.2))
        assert math.degrees(math.atan2(vy, vx)) == pytest.approx(expected)
        assert math.hypot(vx, vy) == pytest.approx(TASK.robot.top_speed)


@pytest.mark.parametrize("x,sign", [(1.0, 1.0), (2.0, -1.0)])
def test_guided_robot_flees_when_approached_veering_by_half(x, sign):
    """Facing north, the guiding robot below it within the flee reach: it moves away
    (north) and turns toward +45 deg in the left half, -45 deg in the right half, while the
    plain field would pull it toward the centre line."""
    reach = TASK.guided.approach_radius
    gap = 0.8 * reach
    w = GuidingWorld(TASK, Pose(x, 1.5, math.pi / 2), Pose(x, 1.5 - 2 * HALF_L - gap, math.pi / 2))
    assert w.body_gap() == pytest.approx(gap)
    p0 = w.guided.pose
    poses = []
    run(w, 2.0, each=lambda w: poses.append((w.fleeing, w.guided.pose)))
    assert poses[0][0] and not poses[-1][0]                  # it fled, then got out of reach
    p = [pose for fleeing, pose in poses if fleeing][-1]      # where the flight ended
    assert p.y > p0.y + 0.02                                  # away from the guiding robot
    assert sign * (p.angle - p0.angle) > math.radians(10)     # turned toward its half's side
    assert sign * (p.x - p0.x) < 0                            # veered outward, not to c
    # not approached (0.15 m beyond the reach): no fleeing; the field turns it toward c instead
    w = GuidingWorld(TASK, Pose(x, 1.5, math.pi / 2),
                     Pose(x, 1.5 - 2 * HALF_L - reach - 0.15, math.pi / 2))
    fled = []
    run(w, 1.0, each=lambda w: fled.append(w.fleeing))
    assert not any(fled) and sign * (w.guided.pose.x - x) > 0


def test_table4_rules_as_pure_function():
    top = TASK.robot.top_speed
    av = lambda hits, turn=1.0: avoidance(hits, turn)   # noqa: E731
    assert av((False, False, False, False)) is None
    assert av((True, True, False, False), 1.0) == (0.0, TURN)       # both front: at random
    assert av((True, True, False, False), -1.0) == (0.0, -TURN)
    assert av((False, False, True, True)) == (top, 0.0)            # both rear: forward
    assert av((False, True, False, False)) == (0.0, TURN)          # right only: turn left
    assert av((False, True, False, True)) == (0.0, TURN)
    assert av((True, False, False, False)) == (0.0, -TURN)         # left only: turn right
    assert av((True, False, True, False)) == (0.0, -TURN)
    assert av((False, False, True, False)) == (top, 0.0)           # a lone rear: forward (choice)


def _near_wall(pose):
    w = GuidingWorld(TASK, pose, Pose(2.6, 0.4, 0.0))
    return w, w.guided_command(np.random.default_rng(0))


def test_table4_rows_trigger_their_commands_in_the_world():
    gap = 0.1      # sensor corners 0.1 m from the wall: within the 0.2 m range
    # both front: facing the north wall (away from the cage)
    w, cmd = _near_wall(Pose(0.5, S - HALF_L - gap, math.pi / 2))
    assert w.ir == (True, True, False, False) and cmd[0] == 0 and abs(cmd[1]) == pytest.approx(TURN)
    turns = set()
    for seed in range(12):
        w = GuidingWorld(TASK, Pose(0.5, S - HALF_L - gap, math.pi / 2), Pose(2.6, 0.4, 0.0))
        turns.add(np.sign(w.guided_command(np.random.default_rng(seed))[1]))
    assert turns == {-1.0, 1.0}                                  # left or right at random
    # both rear: back to the south wall
    w, cmd = _near_wall(Pose(0.5, HALF_L + gap, math.pi / 2))
    assert w.ir == (False, False, True, True) and cmd == (TASK.robot.top_speed, 0.0)
    # right only: heading north along the east wall
    w, cmd = _near_wall(Pose(S - HALF_W - 0.05, 1.5, math.pi / 2))
    assert not w.ir[guided.FL] and not w.ir[guided.RL] and w.ir[guided.FR]
    assert cmd == (0.0, pytest.approx(TURN))
    # left only: heading north along the west wall
    w, cmd = _near_wall(Pose(HALF_W + 0.05, 1.5, math.pi / 2))
    assert w.ir[guided.FL] and not w.ir[guided.FR] and not w.ir[guided.RR]
    assert cmd == (0.0, pytest.approx(-TURN))
    # the guiding robot is an obstacle too: it stands ahead on the left
    w = GuidingWorld(TASK, Pose(1.5, 1.0, 0.0), Pose(1.5 + HALF_L + 0.08 + HALF_W, 1.1, math.pi / 2))
    cmd = w.guided_command(np.random.default_rng(0))
    assert w.ir[guided.FL] and not w.ir[guided.FR] and cmd == (0.0, pytest.approx(-TURN))
    # and the cage's walls: facing the cage's east wall from outside
    v = cage_outline(TASK)
    w, cmd = _near_wall(Pose(v[7, 0] + HALF_L + gap, 2.7, math.pi))
    assert w.ir[guided.FL] and w.ir[guided.FR]


def test_avoidance_keeps_the_guided_robot_off_the_walls():
    """Started facing a wall, it turns away and never touches it."""
    w = GuidingWorld(TASK, Pose(0.4, 0.4, -2.3), Pose(2.6, 2.0, 0.0))
    gaps = []
    walls = lambda w: gaps.append(min(c for p in w.corners("guided") for c in (p[0], p[1], S - p[0], S - p[1])))  # noqa: E731
    run(w, 10, each=walls)
    assert min(gaps) > 0


@pytest.mark.parametrize("heading", [0.0, math.pi / 2, math.pi, -math.pi / 2, math.pi / 4])
def test_a_robot_cannot_pass_through_a_wall(heading):
    """The guiding robot driven at full speed into a wall for 15 s stays in the arena."""
    w = GuidingWorld(TASK, Pose(CX, CY, 0.0), Pose(0.6 if math.cos(heading) < 0 else 2.4, 0.6, heading))
    worst = []
    run(w, 15, command=(TASK.robot.top_speed, 0.0, 0.0),
        each=lambda w: worst.append(min(min(p[0], p[1], S - p[0], S - p[1]) for p in w.corners("guiding"))))
    assert min(worst) > -STEP_TRAVEL     # contact found a step late, never crossed
    c = w.corners("guiding")
    assert min(min(p[0], p[1], S - p[0], S - p[1]) for p in c) < 0.02   # it did reach the wall


def test_a_robot_cannot_pass_through_the_other_robot():
    """The guiding robot chases the guided robot at full speed for 10 s: they touch, yet
    never overlap by more than one step's travel (at the paper's 0.15 m reach, where it
    flees from the touch instead of outrunning the chase)."""
    task = GuidingTask(guided={"approach_radius": 0.15})
    w = GuidingWorld(task, Pose(CX, CY, math.pi / 2), Pose(CX - 0.6, CY, 0.0))

    def chase(w):
        p, q = w.guiding.pose, w.guided.pose
        err = math.atan2(q.y - p.y, q.x - p.x) - p.angle
        return TASK.robot.top_speed, 3.0 * math.atan2(math.sin(err), math.cos(err)), 0.0

    depth = []

    def overlap(w):     # signed distance of each body's corners to the other body (< 0: inside)
        a, b = w.guided.shape, w.guiding.shape
        depth.append(min(min(b.point_query(tuple(c)).distance for c in w.corners("guided")),
                         min(a.point_query(tuple(c)).distance for c in w.corners("guiding"))))
    run(w, 10, command=chase, each=overlap)
    assert min(depth) > -STEP_TRAVEL
    assert min(depth) < 0.01             # they did touch


def test_random_turn_and_replay_are_seeded():
    def trace(seed):
        w = GuidingWorld(TASK, Pose(0.5, S - HALF_L - 0.1, math.pi / 2), Pose(2.5, 0.5, 1.0))
        rng = np.random.default_rng(seed)
        out = []
        run(w, 5, command=(0.1, 0.2, 0.5), rng=rng,
            each=lambda w: out.append((*w.guided.pose, *w.guiding.pose, w.neck)))
        return np.array(out)
    np.testing.assert_array_equal(trace(1), trace(1))
    assert any(not np.array_equal(trace(1), trace(s)) for s in range(2, 8))


def test_shipped_configs_validate_and_world_yaml_writes_out_every_field():
    from pathlib import Path

    from mlrl_cli.schema import read_yaml, validate

    root = Path(__file__).resolve().parents[1] / "configs" / "guiding"
    world = read_yaml(root / "world.yaml")
    assert validate(GuidingTask, world["task"], "world.yaml: task") == GuidingTask()

    def keys(d, prefix=""):
        return {prefix + k for k in d} | {x for k, v in d.items() if isinstance(v, dict)
                                           for x in keys(v, prefix + k + ".")}
    assert keys(world["task"]) == keys(GuidingTask().model_dump())
    smoke = validate(GuidingTask, read_yaml(root / "smoke.yaml")["task"], "smoke.yaml: task")
    assert smoke.time_limit < GuidingTask().time_limit


def test_a_robot_turning_on_the_spot_against_a_wall_turns_free():
    """Side-on against the west wall, a turn on the spot swings a corner into the wall: the
    tracks' torque must push the body off it (drive_torque above drive_force times the half
    diagonal), or the robot is held there by its own drive (as it was at 0.5 N m)."""
    def turned(task):
        half_w = task.robot.width / 2
        w = GuidingWorld(task, Pose(CX, CY, 0.0), Pose(half_w + 0.005, 1.0, -math.pi / 2))
        a0 = w.guiding.pose.angle
        run(w, 1.0, command=(0.0, 3.0, 0.0))
        return abs(w.guiding.pose.angle - a0)

    assert TASK.robot.drive_torque > TASK.robot.drive_force * math.hypot(HALF_L, TASK.robot.width / 2)
    assert turned(TASK) > 1.0                                   # rad in 1 s, nearly free
    assert turned(GuidingTask(robot={"drive_torque": 0.5})) < 0.3   # the old default: stuck
