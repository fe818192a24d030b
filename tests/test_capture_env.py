"""The single-env Gymnasium wrapper of the capture task."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import mlrl_cli  # noqa: F401  (registers mlrl/Capture-v0)
from mlrl_cli.tasks.capture import env as capture


def test_registered_env_passes_check_env():
    env = gym.make("mlrl/Capture-v0")
    check_env(env.unwrapped, skip_render_check=True)


def test_episode_follows_the_spec_and_is_seeded():
    def episode(seed, policy):
        env = gym.make("mlrl/Capture-v0", agent_var=0.0225)
        obs, info = env.reset(seed=seed)
        assert obs[0] == 5.0 and obs[1] == 0.0
        trace, done, n = [obs], False, 0
        while not done:
            obs, reward, term, trunc, info = env.step(policy(obs, info))
            trace.append(obs)
            done, n = term or trunc, n + 1
            assert reward in (-1.0, 0.0, 1.0)
        return np.array(trace), reward, n

    ref2 = lambda obs, info: capture.reference_action(  # noqa: E731
        capture.CaptureTask(agent_var=0.0225),
        capture.CaptureState(t=np.array([0]), x=np.array([obs[0]]), y=np.array([obs[1]]),
                             ydot=np.array([obs[2]]), sign=np.array([info["sign"]])),
        "position_plus_mean_step")[0]
    a, ra, na = episode(3, ref2)
    b, rb, nb = episode(3, ref2)
    np.testing.assert_array_equal(a, b)
    assert na <= 10
    # x is L (1 - t/T) exactly, never accumulated
    np.testing.assert_array_equal(a[:, 0], 5.0 * (1 - np.arange(len(a)) / 10))
    c, _, _ = episode(4, ref2)
    assert not np.array_equal(a, c)


def test_reference2_captures_more_than_reference1_on_the_gym_env():
    """Told the sign, the controller does better: 300 episodes, rates differ by > 0.1
    (0.29 vs 0.42 over 100 seeds x 20,000 trials at sigma = 0.15; the sampling sd of
    each rate over 300 episodes is about 0.03, so a gap of 0.1 is over 2 sd of the difference)."""
    task = capture.CaptureTask(agent_var=0.0225)
    rates = {}
    for target in ("position", "position_plus_mean_step"):
        env = capture.CaptureEnv(agent_var=0.0225)
        wins = 0
        for ep in range(300):
            obs, info = env.reset(seed=ep)
            done = False
            while not done:
                state = capture.CaptureState(t=np.array([0]), x=obs[None, 0], y=obs[None, 1],
                                             ydot=obs[None, 2], sign=np.array([info["sign"]]))
                act = capture.reference_action(task, state, target)[0]
                obs, r, done, _, info = env.step(act)
            wins += r == 1.0
        rates[target] = wins / 300
    assert rates["position_plus_mean_step"] - rates["position"] > 0.1
