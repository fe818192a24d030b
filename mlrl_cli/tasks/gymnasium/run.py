"""One learner on a block of seeds of a Gymnasium env: every seed its own env in one vector
env, all stepping together, each through its own `trials` episodes.

Per vector step, every run still in its episodes takes a step: the learner learns from the
transition and chooses the next action (eq. 13). A terminated episode's last update has the
target r alone; a truncated one (the time limit) bootstraps from Q(o', a') like any other
step. When an episode ends, its env is reset and the run chooses the first action of the next
from its first observation. Each decision takes one pair of the run's own uniforms (so a
run's results depend on its seed alone). A run done with its episodes leaves the vector env.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from mlrl_cli.core.learner import MLRL, components
from mlrl_cli.results import TRIALS, trials_table
from mlrl_cli.tasks.gymnasium.binning import Observation
from mlrl_cli.tasks.gymnasium.config import GymnasiumTask, Success
from mlrl_cli.tasks.gymnasium.envs import Draws, LiveEnvs, n_actions, run_streams


@dataclass
class EpisodeResult:
    """Per-episode outcomes [run, episode] and the learner's final tables [run, cell, action]."""

    seeds: list[int]
    success: np.ndarray
    steps: np.ndarray
    returns: np.ndarray
    q: np.ndarray
    env_steps: int = 0          # steps of the vector env, times its runs (the benchmark's unit)


def is_success(success: Success, terminated, truncated, total) -> np.ndarray:
    """Whether episodes that ended so count (`task.success`)."""
    ok = {"terminated": terminated & ~truncated, "truncated": truncated & ~terminated,
          "any": np.ones_like(terminated)}[success.ending]
    return ok if success.min_return is None else ok & (total >= success.min_return)


def run_episodes(task: GymnasiumTask, learner_cfg, seeds: list[int], n_trials: int,
                 on_trials=None) -> EpisodeResult:
    """Each seed: `n_trials` episodes of one learner, all seeds stepping in one vector env."""
    n_runs = len(seeds)
    envs = LiveEnvs(task, n_runs)
    try:
        space = envs.vec.single_action_space
        observation = Observation(envs.vec.single_observation_space, task.observation)
        learner = MLRL.from_config(learner_cfg, n_runs, n_actions(space))
        start = int(space.start)
        features = list(components(learner.layers).items())
        streams = [run_streams(s) for s in seeds]
        draws = Draws([g for _, g in streams])
        shape = (n_runs, n_trials)
        success, steps, returns = np.zeros(shape, bool), np.zeros(shape, np.int64), np.zeros(shape)
        episode = np.zeros(n_runs, dtype=np.int64)
        length = np.zeros(n_runs, dtype=np.int64)
        total = np.zeros(n_runs)
        live = np.ones(n_runs, dtype=bool)         # runs still in their episodes
        reward, terminated, truncated = np.zeros(n_runs), np.zeros(n_runs, bool), \
            np.zeros(n_runs, bool)

        def cells_of(obs):
            cols[envs.runs] = observation.columns(obs, len(envs.runs))
            return learner.cells(observation.bins(cols, features))

        obs = envs.reset([env_seed for env_seed, _ in streams])
        cols = observation.columns(obs, n_runs)
        cells = cells_of(obs)
        action = learner.select(learner.q_values(cells), *draws.take(live))
        n_steps, reported = 0, 0
        while live.any():
            obs, reward[envs.runs], terminated[envs.runs], truncated[envs.runs] = \
                envs.step(action + start)
            n_steps += len(envs.runs)
            cells_next = cells_of(obs)
            action = learner.learn(cells, action, reward, cells_next, learner.gamma, terminated,
                                   draws.take(live), live)
            cells = cells_next
            length += live
            total += np.where(live, reward, 0.0)
            ended = live & (terminated | truncated)
            if not ended.any():
                continue
            r, k = np.flatnonzero(ended), episode[ended]
            success[r, k] = is_success(task.success, terminated[r], truncated[r], total[r])
            steps[r, k], returns[r, k] = length[r], total[r]
            episode[r] += 1
            length[r], total[r] = 0, 0.0
            live &= episode < n_trials
            again = ended & live
            if again.any():   # the next episode's first action, from its first observation
                fresh = cells_of(envs.restart(again))
                first = learner.select(learner.q_values(fresh), *draws.take(again))
                action = np.where(again, first, action)
                cells = [np.where(again, f, c) for f, c in zip(fresh, cells)]
            envs.keep(live)
            done = int(episode.sum())
            if on_trials and done - reported >= n_runs:
                on_trials(done - reported)
                reported = done
        if on_trials and int(episode.sum()) > reported:
            on_trials(int(episode.sum()) - reported)
        return EpisodeResult(list(seeds), success, steps, returns, learner.q, n_steps)
    finally:
        envs.close()


def run_unit(config, learner: str, seeds: list[int], on_trials=None) -> dict[str, pd.DataFrame]:
    """One unit of an experiment config: its episodes as trials (steps and return are the
    episode's)."""
    result = run_episodes(config.task, config.learners[learner], list(seeds), config.trials,
                          on_trials)
    return {TRIALS: trials_table(learner, result.seeds, result.success, result.steps,
                                 result.returns)}
