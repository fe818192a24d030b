"""`mlrl render` for the guiding task: one episode of a policy named on the command line or of
a trained agent, drawn frame by frame (render.py) and written as a GIF, an MP4 or a PNG of the
last frame."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from mlrl_cli.errors import ConfigError
from mlrl_cli.tasks.animation import write_animation
from mlrl_cli.tasks.guiding.config import Animation, GuidingTask, OracleReference
from mlrl_cli.tasks.guiding.env import GuidingEnv
from mlrl_cli.tasks.guiding.primitives import NAMES
from mlrl_cli.tasks.guiding.references import Oracle
from mlrl_cli.tasks.guiding.render import record_episode


def policy_by_name(name: str, env):
    """A policy by name: 'random' (uniform primitives, seeded with the episode), 'oracle' (the
    reference that herds by the true poses) or one primitive's name or index (A0 ... A7),
    taken at every decision."""
    if name == "random":
        return lambda obs, info: env.action_space.sample()
    if name == "oracle":
        oracle = Oracle(OracleReference(kind="reference", target="oracle"))
        return lambda obs, info: oracle.act(env)
    fixed = {n: i for i, n in enumerate(NAMES)} | {f"A{i}": i for i in range(len(NAMES))} \
        | {f"a{i}": i for i in range(len(NAMES))}
    if name in fixed:
        return lambda obs, info, a=fixed[name]: a
    raise ConfigError(f"--policy: unknown policy {name!r} (random, oracle, A0 ... A7 or one of "
                      f"{', '.join(NAMES)})")


def animate(task: GuidingTask, seed: int, policy: str | Callable[[np.ndarray], int], out: Path,
            max_time: float | None) -> str:
    """`mlrl render`: one episode of `policy` (a name, or a function of the observation: a
    trained agent's) from reset(seed=seed) into `out` (until it ends or max_time simulated
    seconds have passed); returns the line the command prints."""
    env = GuidingEnv(task)
    if isinstance(policy, str):
        act = policy_by_name(policy, env)
    else:
        def act(obs, info):
            return policy(obs)
    env.action_space.seed(seed)
    anim = Animation()
    frames, info = record_episode(env, act, seed, anim, max_time)
    try:
        write_animation(frames, out, anim.fps)
    except OSError as e:
        raise ConfigError(f"--out {out}: cannot write ({e.strerror or e})") from None
    return (f"{out}: {len(frames)} frames, {env.world.time:.0f} s simulated, "
            f"{'success' if info['success'] else 'no success'}")
