"""The guiding task as a Gymnasium env: API, seeding, rewards, time limit, the primitives."""
from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import register, registry
from gymnasium.utils.env_checker import check_env

from mlrl_cli.tasks.guiding.config import GuidingTask
from mlrl_cli.tasks.guiding.env import GuidingEnv
from mlrl_cli.tasks.guiding.world import Pose, cage_outline

if "mlrl/Guiding-v0" not in registry:
    register(id="mlrl/Guiding-v0", entry_point="mlrl_cli.tasks.guiding.env:GuidingEnv")

CX, CY = GuidingTask().centre


def test_registered_env_passes_check_env():
    env = gym.make("mlrl/Guiding-v0", render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")      # no warning from the checker either
        check_env(env.unwrapped)            # with its render check
    assert env.observation_space.shape == (7,) and env.action_space.n == 8
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[1] > frame.shape[0]


def test_constructor_takes_a_task_and_overrides():
    env = GuidingEnv(GuidingTask(time_limit=30.0), camera={"neck_speed": 1.0})
    assert env.task.time_limit == 30.0 and env.task.camera.neck_speed == 1.0
    assert GuidingEnv(time_limit=20.0).task.time_limit == 20.0


def episode(seed, actions, **task):
    env = GuidingEnv(**task)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append(np.concatenate([obs, [r, term, trunc, info["time"]]]))
        if term or trunc:
            break
    g, q = env.world.guided.pose, env.world.guiding.pose
    return np.concatenate([np.concatenate(out), [g.x, g.y, g.angle, q.x, q.y, q.angle]])


def test_same_seed_same_trajectory_bit_for_bit():
    actions = np.random.default_rng(7).integers(0, 8, size=40)
    a, b = episode(3, actions), episode(3, actions)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, episode(4, actions))


def test_info_dt_is_the_primitive_duration_and_the_time_limit_truncates():
    env = GuidingEnv(time_limit=9.0)
    env.reset(seed=0)
    durations = env.task.primitives.durations
    total, truncated = 0.0, False
    for a in (6, 2, 0, 6):
        _, _, term, truncated, info = env.step(a)
        assert info["dt"] == durations[a]
        total += info["dt"]
        assert info["time"] == pytest.approx(total)
        assert set(info["rewards"]) == {"overlap", "approach", "success"} and not term
        if truncated:
            break
    assert truncated and total >= 9.0 and a == 6


def placed(env, guided, guiding, neck=0.0):
    env.reset(seed=0)
    return env.place(guided, guiding, neck)


def test_overlap_approach_and_success_rewards():
    env = GuidingEnv()
    # the guided robot between the guiding robot and the cage: they overlap on the image
    placed(env, Pose(CX, 1.6, 0.0), Pose(CX, 0.9, math.pi / 2))
    assert env.percept.overlap()
    _, r, term, _, info = env.step(0)
    assert info["rewards"] == {"overlap": True, "approach": False, "success": False}
    assert r == pytest.approx(0.1) and not term
    _, r, _, _, info = env.step(1)                  # A1 from an overlapping state
    assert info["rewards"]["approach"] and r == pytest.approx(1.0 + 0.1 * info["rewards"]["overlap"])
    # not overlapping: no reward, A1 or not
    placed(env, Pose(CX, 1.0, 0.0), Pose(0.6, 1.0, 0.0))
    assert not env.percept.overlap()
    _, r, _, _, info = env.step(1)
    assert not info["rewards"]["approach"]
    # the guided robot deep in the cage, seen through its open side: success, trial over
    v = cage_outline(env.task)
    inside = Pose(CX, (v[2, 1] + v[3, 1]) / 2 + 0.05, math.pi / 2)
    placed(env, inside, Pose(CX, 1.4, math.pi / 2))
    _, r, term, trunc, info = env.step(0)
    assert term and not trunc and info["success"] and r == pytest.approx(10 + 0.1)
    # in the cage but not confirmed by the camera (looking away): no success
    placed(env, inside, Pose(CX, 1.4, -math.pi / 2))
    _, r, term, _, info = env.step(0)
    assert not term and not info["success"] and r == 0


def dist(env):
    p, q = env.world.guiding.pose, env.world.guided.pose
    return math.hypot(p.x - q.x, p.y - q.y)


def bearing_around_guided(env):
    p, q = env.world.guiding.pose, env.world.guided.pose
    return math.atan2(p.y - q.y, p.x - q.x)


# the guided robot resting at c, the guiding robot 0.7 m south of it, looking at it
AT_C, SOUTH = Pose(CX, CY, 0.3), Pose(CX, CY - 0.7, math.pi / 2)


def test_a0_stays_a1_approaches_a4_backs_away():
    env = GuidingEnv()
    placed(env, AT_C, SOUTH)
    p0 = env.world.guiding.pose
    env.step(0)
    p = env.world.guiding.pose
    assert math.hypot(p.x - p0.x, p.y - p0.y) < 1e-3
    d0 = dist(env)
    env.step(1)
    assert dist(env) < d0 - 0.15
    placed(env, AT_C, SOUTH)
    d0 = dist(env)
    env.step(4)
    assert dist(env) > d0 + 0.15
    assert env.percept.body is not None          # it backed away facing the guided robot


@pytest.mark.parametrize("action,sense", [(2, -1.0), (3, 1.0)])
def test_a2_a3_circle_the_guided_robot(action, sense):
    env = GuidingEnv()
    placed(env, AT_C, SOUTH)
    a0, d0 = bearing_around_guided(env), dist(env)
    env.step(action)
    turned = math.atan2(math.sin(bearing_around_guided(env) - a0), math.cos(bearing_around_guided(env) - a0))
    assert sense * turned > math.radians(15)     # clockwise (A2) or counter-clockwise (A3)
    assert abs(dist(env) - d0) < 0.1             # around it, not toward or away


def test_a5_searches_for_the_guided_robot_by_turning_the_neck():
    env = GuidingEnv()
    obs, _ = placed(env, AT_C, Pose(CX, CY - 0.7, -math.pi / 2))     # facing away
    assert obs[1] == -1
    necks = []
    for _ in range(4):
        obs, *_ = env.step(5)
        necks.append(env.world.neck)
        if obs[1] != -1:
            break
    assert obs[1] != -1 and abs(obs[1] - 0.5) < 0.25    # found, near the image centre
    assert abs(necks[0]) > 1.0                          # the neck turned first
    # already in view at the centre: the search keeps it
    obs, _ = placed(env, AT_C, SOUTH)
    obs2, *_ = env.step(5)
    assert obs2[1] == pytest.approx(obs[1], abs=0.05) and env.world.neck == 0


def test_a6_moves_away_from_the_cage_and_a7_finds_it():
    env = GuidingEnv()
    v = cage_outline(env.task)
    cage = (CX, (v[2, 1] + v[3, 1]) / 2)
    obs, _ = placed(env, AT_C, Pose(CX + 0.3, CY + 0.3, math.pi / 2))   # cage in view ahead
    assert obs[4] != -1
    d0 = math.hypot(env.world.guiding.pose.x - cage[0], env.world.guiding.pose.y - cage[1])
    env.step(6)
    d = math.hypot(env.world.guiding.pose.x - cage[0], env.world.guiding.pose.y - cage[1])
    assert d > d0 + 0.5
    obs, _ = placed(env, Pose(0.5, 0.5, 0.0), Pose(CX, 1.2, -math.pi / 2))   # cage behind
    assert obs[4] == -1
    for _ in range(5):
        obs, *_ = env.step(7)
        if obs[4] != -1:
            break
    assert obs[4] != -1 and abs(obs[4] - 0.5) < 0.25


def test_run_primitive_hook_sees_every_physics_step():
    env = GuidingEnv()
    env.reset(seed=1)
    steps = []
    env.run_primitive(2, on_physics_step=lambda e: steps.append(e.world.steps))
    assert steps == list(range(1, 41))
    with pytest.raises(ValueError):
        env.step(8)


# -- mlrl render ----------------------------------------------------------------------------
from pathlib import Path  # noqa: E402

from mlrl_cli.cli_render import render  # noqa: E402
from mlrl_cli.errors import ConfigError  # noqa: E402

SMOKE = Path(__file__).resolve().parents[1] / "configs" / "guiding" / "smoke.yaml"


def test_render_writes_a_gif_and_an_mp4(tmp_path):
    from PIL import Image
    import cv2

    gif = tmp_path / "episode.gif"
    render(SMOKE, seed=1, policy="random", out=gif, overrides=None, max_time=2.0)
    with Image.open(gif) as im:
        assert im.n_frames >= 20 and im.size[0] > im.size[1] > 400
    mp4 = tmp_path / "episode.mp4"
    render(SMOKE, seed=1, policy="oracle", out=mp4, overrides=["task.camera.neck_speed=1.0"], max_time=2.0)
    cap = cv2.VideoCapture(str(mp4))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n >= 20


@pytest.mark.parametrize("args,needle", [
    (dict(config=Path("nope.yaml")), "nope.yaml"),
    (dict(overrides=["task.robot.mass=-1"]), "task.robot.mass"),   # loaded as mlrl train loads it
    (dict(overrides=["task.robot.wings=2"]), "robot.wings: unknown field"),
    (dict(policy="clever"), "--policy"),
    (dict(out=Path("episode.avi")), "episode.avi"),
    (dict(out=Path("/no/such/folder/e.gif")), "/no/such/folder"),
    (dict(overrides=["task=3"]), "task: Input should be a valid dictionary"),
])
def test_render_user_errors_are_one_line_config_errors(args, needle, tmp_path):
    kw = dict(config=SMOKE, seed=0, policy="random", out=tmp_path / "e.gif", overrides=None, max_time=1.0)
    kw.update(args)
    with pytest.raises(ConfigError) as e:
        render(**kw)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_render_registers_as_a_typer_command(tmp_path):
    import typer
    from typer.testing import CliRunner

    app = typer.Typer()
    app.command()(render)

    @app.command()
    def other():   # a second command, so that `render` is a sub-command as in `mlrl render`
        pass

    runner = CliRunner()
    help_ = runner.invoke(app, ["render", "--help"])
    assert help_.exit_code == 0 and "--policy" in help_.output and "--seed" in help_.output
    out = tmp_path / "last.png"
    result = runner.invoke(app, ["render", str(SMOKE), "--seed", "2", "--policy", "search_guided",
                                 "--out", str(out), "--max-time", "1"])
    assert result.exit_code == 0, result.output
    assert out.is_file() and "frames" in result.output
    bad = runner.invoke(app, ["render", str(SMOKE), "--out", str(tmp_path / "x.webm")])
    assert isinstance(bad.exception, ConfigError)


def test_random_episodes_stay_in_the_observation_space():
    env = GuidingEnv(time_limit=60.0)
    env.action_space.seed(0)
    allowed = {0.0, 0.1, 1.0, 1.1, 10.0, 10.1, 11.1}
    seen_detected = 0
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            assert env.observation_space.contains(obs)
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            assert round(r, 6) in allowed and info["dt"] > 0
            seen_detected += obs[1] != -1
            done = term or trunc
        assert trunc or info["success"]
    assert seen_detected > 0


@pytest.mark.parametrize("heading", [0.0, math.pi / 2, math.pi / 4])
def test_a1_comes_close_enough_to_make_the_guided_robot_flee(heading):
    env = GuidingEnv()
    placed(env, Pose(CX, CY, heading), SOUTH)
    fled = []
    for _ in range(4):
        env.run_primitive(1, on_physics_step=lambda e: fled.append(e.world.fleeing))
    assert any(fled)


def test_a1_follows_a_fleeing_guided_robot():
    """Pushing from behind its left flank (the left half of the field turns the flight by
    +45 deg): repeated A1 keep the guided robot fleeing, north, out of the field's pull."""
    env = GuidingEnv()
    g = Pose(1.3, 1.5, math.pi / 2)
    a = math.radians(-135)
    placed(env, g, Pose(g.x + 0.45 * math.cos(a), g.y + 0.45 * math.sin(a), a + math.pi))
    fled = []
    for _ in range(5):
        env.run_primitive(1, on_physics_step=lambda e: fled.append(e.world.fleeing))
    assert np.mean(fled) > 0.7          # after the first approach, fleeing nearly throughout
    assert env.world.guided.pose.y > g.y + 0.6
