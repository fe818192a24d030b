"""`mlrl render` for a Gymnasium env: one episode filmed through the env's own
`render_mode="rgb_array"` frames (one after reset, one after each step) and written as the
guiding task's films are (mlrl_cli.tasks.animation)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable

from gymnasium.error import DependencyNotInstalled

from mlrl_cli.errors import ConfigError
from mlrl_cli.tasks.animation import write_animation
from mlrl_cli.tasks.gymnasium.config import Film, GymnasiumTask
from mlrl_cli.tasks.gymnasium.envs import make_env

POLICIES = ("random",)
"""The policies `--policy` names for a Gymnasium env (a trained agent: `--agent`)."""


def film(task: GymnasiumTask, seed: int, policy: str | Callable[[Any], int], out: Path,
         max_time: float | None, settings: Film | None = None) -> str:
    """One episode of `policy` (a name of POLICIES, or a function of the observation: a
    trained agent's) from reset(seed=seed) into `out`, until it ends or settings.max_steps;
    returns the line `mlrl render` prints."""
    settings = settings or Film()
    if max_time is not None:
        raise ConfigError(f"--max-time: simulated time is the guiding task's; an episode of "
                          f"{task.id} ends at its time limit (task.max_episode_steps) or after "
                          f"{settings.max_steps:,} steps")
    if isinstance(policy, str) and policy not in POLICIES:
        raise ConfigError(f"--policy: unknown policy {policy!r} for a Gymnasium env (random, or "
                          "a trained agent with --agent)")
    # frames drawn off screen need no display: SDL's dummy video driver (pygame's), unless set
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    try:
        env = make_env(task, render_mode="rgb_array")
    except ValueError as e:
        raise ConfigError(str(e)) from None
    modes = env.metadata.get("render_modes", [])
    if "rgb_array" not in modes:
        env.close()
        raise ConfigError(f"task.id {task.id!r}: the env renders no rgb_array frames (its "
                          f"render_modes: {', '.join(modes) or 'none'})")
    try:
        if isinstance(policy, str):      # random: the action space's own stream, seeded
            env.action_space.seed(seed)

            def policy(obs):
                return env.action_space.sample()
        obs, _ = env.reset(seed=seed)
        try:
            frames, total, steps = [env.render()], 0.0, 0
        except DependencyNotInstalled as e:
            raise ConfigError(f"task.id {task.id!r}: cannot render ({e})") from None
        terminated = truncated = False
        while not (terminated or truncated) and steps < settings.max_steps:
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            frames.append(env.render())
            total, steps = total + float(reward), steps + 1
        fps = env.metadata.get("render_fps") or settings.fps
    finally:
        env.close()
    try:
        write_animation(frames, out, fps)
    except OSError as e:
        raise ConfigError(f"--out {out}: cannot write ({e.strerror or e})") from None
    end = ("terminated" if terminated else "truncated" if truncated
           else f"stopped after {settings.max_steps:,} steps")
    return f"{out}: {len(frames)} frames, {steps} steps, return {total:g}, {end}"
