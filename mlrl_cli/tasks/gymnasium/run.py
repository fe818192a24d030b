"""One learner on a block of seeds of a Gymnasium env: every seed its own env in one vector
env, all stepping together, each through its own `trials` episodes.

Per vector step, every run still in its episodes takes a step: the learner learns from the
transition and chooses the next action (eq. 13). A terminated episode's last update has the
target r alone; a truncated one (the time limit) bootstraps from Q(o', a') like any other
step. When an episode ends, its env is reset and the run chooses the first action of the next
from its first observation. Each decision takes one pair of the run's own uniforms (so a
run's results depend on its seed alone). A run done with its episodes leaves the vector env.
The unit runs on tasks/unit.py's skeleton (`run_loops`): `_Episodes` is its `UnitLoop`, a piece
every time each run has ended one more episode on average.
"""
from __future__ import annotations

import numpy as np

from mlrl_cli.core.generators import Draws
from mlrl_cli.core.kernels import trace_arrays, trace_rule_of
from mlrl_cli.core.learner import MLRL, features as learner_features, layout
from mlrl_cli.results import SavedAgent
from mlrl_cli.tasks.gymnasium import kernel
from mlrl_cli.tasks.gymnasium.binning import Observation
from mlrl_cli.tasks.gymnasium.config import GymnasiumTask, Success
from mlrl_cli.tasks.gymnasium.envs import LiveEnvs
from mlrl_cli.tasks.kind import n_actions
from mlrl_cli.tasks.unit import UnitLoop, UnitResult, UnitRun, run_loops


def is_success(success: Success, terminated, truncated, total) -> np.ndarray:
    """Whether episodes that ended so count (`task.success`)."""
    ok = {"terminated": terminated & ~truncated, "truncated": truncated & ~terminated,
          "any": np.ones_like(terminated)}[success.ending]
    return ok if success.min_return is None else ok & (total >= success.min_return)


class NumpyEngine:
    """The numpy engine, the compiled one's reference: the batched learner's own methods
    (MLRL.cells, select, learn)."""

    def __init__(self, learner: MLRL):
        self.learner = learner
        self.cells: list[np.ndarray] = []
        self.action = np.zeros(learner.q.shape[0], dtype=np.int64)

    def choose(self, bins, mask, u) -> None:
        """The masked runs' first action of an episode, at the observation of `bins`."""
        fresh = self.learner.cells(bins)
        self.learner.begin(mask)
        first = self.learner.select(self.learner.q_values(fresh), *u)
        self.action = np.where(mask, first, self.action)
        self.cells = [np.where(mask, f, c) for f, c in zip(fresh, self.cells or fresh)]

    def learn(self, bins, reward, terminated, u, live) -> None:
        """Every live run learns from its step to the observation of `bins`, and chooses a'."""
        nxt = self.learner.cells(bins)
        self.action = self.learner.learn(self.cells, self.action, reward, nxt, self.learner.gamma,
                                         terminated, u, live)
        self.cells = nxt


class CompiledEngine(NumpyEngine):
    """The same, bit for bit, in one compiled loop per call (mlrl_cli.tasks.gymnasium.kernel)."""

    def __init__(self, learner: MLRL, features):
        super().__init__(learner)
        self.features = features
        self.tables, self.rule = kernel.learner_constants(learner, features)
        self.trace_rule = trace_rule_of(learner)
        self.traces = trace_arrays(self.trace_rule, *learner.q.shape)
        self.cells = np.zeros((learner.q.shape[0], len(learner.tables)), dtype=np.int64)
        self._bins_out = np.zeros((learner.q.shape[0], len(features)), dtype=np.int64)

    def _bins(self, bins) -> np.ndarray:
        """The bins as one array [run, feature] (the kernels' layout)."""
        for j, f in enumerate(self.features):
            self._bins_out[:, j] = bins[f]
        return self._bins_out

    def choose(self, bins, mask, u) -> None:
        kernel.first_actions(self.learner.q, self._bins(bins), self.tables, self.rule, *u, mask,
                             self.cells, self.action, self.trace_rule, self.traces)

    def learn(self, bins, reward, terminated, u, live) -> None:
        kernel.learn_step(self.learner.q, self.learner.updates, self._bins(bins), self.tables,
                          self.rule, kernel.Transition(reward, terminated, *u, live), self.cells,
                          self.action, self.trace_rule, self.traces)




def run_episodes(task: GymnasiumTask, learner_cfg, seeds: list[int], n_trials: int,
                 on_trials=None, engine: str = "numba",
                 start: SavedAgent | None = None) -> UnitResult:
    """Each seed: `n_trials` episodes of one learner, all seeds stepping in one vector env;
    from `start` (a saved agent of fewer episodes) if given: the outcomes then hold the
    episodes from start.trials on. `own["env_steps"]`: the vector env's steps times its runs
    (the benchmark's unit)."""
    unit = UnitRun(seeds, n_trials, start, on_trials)
    return run_loops({"": _Episodes(task, learner_cfg, unit, engine)})[""]


class _Episodes(UnitLoop):
    """One learner's episodes on a unit's seeds, in one vector env (the module's loop)."""

    def __init__(self, task: GymnasiumTask, learner_cfg, unit: UnitRun, engine: str):
        self.task, self.cfg, self.unit, self.engine = task, learner_cfg, unit, engine

    def pieces(self):
        task, unit, start = self.task, self.unit, self.unit.start
        n_runs, first, n_trials = len(unit.seeds), unit.first, unit.n_trials
        envs = LiveEnvs(task, n_runs)
        try:
            space = envs.vec.single_action_space
            observation = Observation(envs.vec.single_observation_space, task.observation,
                                      n_actions(space))
            learner = MLRL.from_config(self.cfg, n_runs, n_actions(space))
            first_action = int(space.start)
            features = learner_features(learner.layers)
            remembers = any(f[0] in observation.memory for f in features)
            agent = (CompiledEngine(learner, features) if self.engine == "numba"
                     else NumpyEngine(learner))
            streams = unit.fresh_streams()
            unit.restore(learner)
            if unit.resumes:
                draws = Draws([unit.saved_stream(r, "policy") for r in range(n_runs)],
                              taken=[s["taken"] for s in start.streams])
            else:
                draws = Draws([g for _, g in streams])
            episode = np.full(n_runs, first, dtype=np.int64)
            length = np.zeros(n_runs, dtype=np.int64)
            total = np.zeros(n_runs)
            live = np.ones(n_runs, dtype=bool)         # runs still in their episodes
            reward, terminated, truncated = np.zeros(n_runs), np.zeros(n_runs, bool), \
                np.zeros(n_runs, bool)

            def bins_of(obs, fresh=None):
                """The bins of the live runs' observations `obs`; with memory inputs, each
                run's memory of the step before (of its own first observation in the `fresh`
                runs, whose trials begin)."""
                if remembers and fresh is None:
                    memory[envs.runs] = observation.remembered(cols[envs.runs],
                                                               agent.action[envs.runs])
                cols[envs.runs] = observation.columns(obs, len(envs.runs))
                if not remembers:
                    return observation.bins(cols, features)
                if fresh is not None:
                    memory[fresh] = observation.start(cols[fresh])
                return observation.bins(np.concatenate([cols, memory], axis=1), features)

            obs = (envs.resume([s["env"] for s in start.streams]) if unit.resumes
                   else envs.reset([env_seed for env_seed, _ in streams]))
            cols = observation.columns(obs, n_runs)
            memory = np.zeros((n_runs, len(observation.memory)), dtype=cols.dtype)
            agent.choose(bins_of(obs, live), live, draws.take(live))
            n_steps, reported = 0, 0
            while live.any():
                obs, reward[envs.runs], terminated[envs.runs], truncated[envs.runs] = \
                    envs.step(agent.action + first_action)
                n_steps += len(envs.runs)
                agent.learn(bins_of(obs), reward, terminated, draws.take(live), live)
                length += live
                total += np.where(live, reward, 0.0)
                ended = live & (terminated | truncated)
                if not ended.any():
                    continue
                r, k = np.flatnonzero(ended), episode[ended] - first
                unit.record(r, k, is_success(task.success, terminated[r], truncated[r],
                                             total[r]), length[r], total[r])
                episode[r] += 1
                length[r], total[r] = 0, 0.0
                live &= episode < n_trials
                again = ended & live
                if again.any():   # the next episode's first action, from its first observation
                    agent.choose(bins_of(envs.restart(again), again), again, draws.take(again))
                envs.keep(live)
                done = int(episode.sum()) - first * n_runs
                if done - reported >= n_runs:
                    yield done - reported
                    reported = done
            yield int(episode.sum()) - first * n_runs - reported
            self.learner, self.n_steps = learner, n_steps
            self.streams = [{"env": e, **p} for e, p in zip(envs.states(), draws.states())]
        finally:
            envs.close()

    def result(self) -> UnitResult:
        learner = self.learner
        return self.unit.result(self.streams, learner.q, learner.updates,
                                {"n_actions": learner.n_actions, "layers": layout(learner.layers)},
                                own={"env_steps": self.n_steps})


def run_unit(config, learner: str, seeds: list[int], on_trials=None,
             start: SavedAgent | None = None) -> dict:
    """One unit of an experiment config: its episodes as trials (steps and return are the
    episode's), and the agent it leaves; continued from `start` if given."""
    return run_episodes(config.task, config.learners[learner], list(seeds), config.trials,
                        on_trials, config.engine, start).tables(learner)
