"""Making the configured env, one per run or a vector env of them, and each run's streams.

A run (one seed) owns two streams spawned from `numpy.random.SeedSequence(seed)`: the env's,
which seeds the run's own env by `reset(seed=...)` once (its later resets continue that
stream), and the learner's, two uniforms (u_explore, u_choice) per decision. What one run
draws depends on nothing but its seed: not on the runs beside it, nor on the workers.
"""
from __future__ import annotations

import json
from functools import lru_cache

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from mlrl_cli.tasks.gymnasium.config import GymnasiumTask

DRAWS_PER_BLOCK = 1024
"""Decisions whose uniforms a run draws at once; results do not depend on it (a run's stream
yields the same numbers in blocks of any size)."""


def make_env(task: GymnasiumTask) -> gym.Env:
    """gymnasium.make of the task's id, kwargs and time limit; ValueError in one line."""
    limit = {} if task.max_episode_steps is None else {"max_episode_steps": task.max_episode_steps}
    try:
        return gym.make(task.id, **limit, **task.kwargs)
    except Exception as e:  # noqa: BLE001 - any failure of a user's env is one line
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ValueError(f"task.id {task.id!r}: gymnasium.make failed ({reason})") from None


@lru_cache(maxsize=32)
def _spaces(task_json: str) -> tuple[spaces.Space, spaces.Space]:
    env = make_env(GymnasiumTask.model_validate_json(task_json))
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def env_spaces(task: GymnasiumTask) -> tuple[spaces.Space, spaces.Space]:
    """(observation space, action space) of the task's env, made once per process."""
    return _spaces(json.dumps(task.model_dump(mode="json"), sort_keys=True))


def n_actions(action_space: spaces.Space) -> int:
    """The number of actions of a Discrete action space (counted from its start)."""
    if not isinstance(action_space, spaces.Discrete):
        raise ValueError(f"the action space is {action_space}: MLRL's tables need a Discrete "
                         "action space")
    return int(action_space.n)


class LiveEnvs:
    """The runs' envs, those still in their episodes stepped together as one vector env: a run
    done with its episodes leaves it, so the others do not wait on a run that no longer learns.
    Autoreset is off: the runner resets an env whose episode ended (`restart`)."""

    def __init__(self, task: GymnasiumTask, n_runs: int):
        self._envs = [make_env(task) for _ in range(n_runs)]
        self.runs = np.arange(n_runs)            # the runs in the vector env, in its order
        self.vec = self._vector()

    def _vector(self) -> SyncVectorEnv:
        return SyncVectorEnv([lambda e=e: e for e in (self._envs[r] for r in self.runs)],
                             copy=False, autoreset_mode=AutoresetMode.DISABLED)

    def reset(self, seeds: list[int]):
        """Every run's first reset, seeding its env; the observations [run, ...]."""
        return self.vec.reset(seed=seeds)[0]

    def step(self, actions: np.ndarray):
        """A step of the runs in the vector env with their actions (`actions` of every run):
        (observations, rewards, terminated, truncated), each of those runs only."""
        obs, reward, terminated, truncated, _ = self.vec.step(actions[self.runs])
        return obs, reward, terminated, truncated

    def restart(self, runs: np.ndarray):
        """Reset these runs' envs (a bool mask of every run); the vector env's observations."""
        return self.vec.reset(options={"reset_mask": runs[self.runs]})[0]

    def keep(self, live: np.ndarray) -> None:
        """Go on with the live runs only (a bool mask of every run)."""
        if live[self.runs].all():
            return
        for r in self.runs[~live[self.runs]]:
            self._envs[r].close()
        self.runs = self.runs[live[self.runs]]
        if len(self.runs):
            self.vec = self._vector()

    def close(self) -> None:
        for r in self.runs:
            self._envs[r].close()


def run_streams(seed: int) -> tuple[int, np.random.Generator]:
    """A run's env seed (for its env's first reset) and its learner's generator."""
    env_ss, policy_ss = np.random.SeedSequence(seed).spawn(2)
    return int(env_ss.generate_state(1)[0]), np.random.Generator(np.random.PCG64(policy_ss))


class Draws:
    """The learner's uniforms of a batch of runs: a decision of run r takes the next pair
    (u_explore, u_choice) of r's own stream, whichever runs decide beside it."""

    def __init__(self, generators: list[np.random.Generator], block: int = DRAWS_PER_BLOCK):
        self.generators, self.block = generators, block
        self.buffer = np.stack([g.random((block, 2)) for g in generators])
        self.next = np.zeros(len(generators), dtype=np.int64)
        self._runs = np.arange(len(generators))

    def take(self, deciding: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A pair for every run, arrays [run]; only the `deciding` runs use theirs up."""
        u = self.buffer[self._runs, self.next]
        self.next += deciding
        for r in np.flatnonzero(self.next == self.block):
            self.buffer[r] = self.generators[r].random((self.block, 2))
            self.next[r] = 0
        return u[:, 0], u[:, 1]
