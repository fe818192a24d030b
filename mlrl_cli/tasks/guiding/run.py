"""The guiding experiment (paper, 4.2): learners on the guiding robot's observation, one
primitive per decision, discounted by gamma ** dt (eq. 14), beside the references.

A unit runs on tasks/unit.py's skeleton (`run_loops`; its `UnitLoop`, `_Trials`, runs one run
at a time, a trial a piece). Each run owns its streams, core.generators.run_streams(seed)
(the unit's UnitRun keeps them, the outcomes and the saved agent, as for every kind): the
environment's (its pymunk
world, start poses and the guided robot's random turns, via `reset(seed=...)` once) and the
learner's (two uniforms per decision). The learner is the capture task's, decided one run at a
time through `SingleMLRL` (core/single.py: the compiled rule, one call a decision).
"""
from __future__ import annotations

import numpy as np

from mlrl_cli.core.generators import state_of
from mlrl_cli.core.learner import features, layout
from mlrl_cli.core.single import SingleMLRL
from mlrl_cli.core.predictor import MeshPredictor
from mlrl_cli.core.spec import TDLearnerConfig
from mlrl_cli.results import SavedAgent
from mlrl_cli.tasks.guiding.binning import ObservationBins
from mlrl_cli.tasks.guiding.config import (GuidingTask, OracleReference, PredictorConfig,
                                           RandomReference)
from mlrl_cli.tasks.guiding.env import N_ACTIONS, GuidingEnv
from mlrl_cli.tasks.guiding.predictor import get_predictor
from mlrl_cli.tasks.guiding.references import Oracle
from mlrl_cli.tasks.unit import UnitLoop, UnitResult, UnitRun, run_loops


class LearnerAgent:
    """A learner's whole view of the task: the observation, the predictor's output of it, the
    reward and each primitive's duration; never the environment itself."""

    def __init__(self, cfg: TDLearnerConfig, policy: np.random.Generator,
                 predictor: MeshPredictor | None, pcfg: PredictorConfig | None):
        self.learner = SingleMLRL.from_config(cfg, N_ACTIONS)
        self.policy = policy
        self.bins = ObservationBins(features(self.learner.layers), predictor, pcfg)

    def _cells(self, obs: np.ndarray) -> list[int]:
        return self.learner.cells(self.bins(obs))

    def _draws(self) -> tuple[float, float]:
        u = self.policy.random(2)
        return float(u[0]), float(u[1])

    def begin(self, obs: np.ndarray) -> int:
        self.cells = self._cells(obs)
        self.action = self.learner.choose(self.cells, *self._draws())
        return self.action

    def learn(self, obs: np.ndarray, reward: float, terminated: bool, dt: float) -> int:
        """eq. 13 with the TD target r + gamma ** dt Q(o', a') (eq. 14), r alone on success."""
        cells = self._cells(obs)
        self.action = self.learner.learn(self.cells, self.action, reward, cells,
                                         self.learner.gamma ** dt, terminated, self._draws())
        self.cells = cells
        return self.action


class ReferenceAgent:
    """A reference's decisions: the oracle reads the environment's true state, random draws
    one uniform of the policy stream per decision."""

    def __init__(self, cfg: OracleReference | RandomReference, policy: np.random.Generator):
        self.oracle = Oracle(cfg) if isinstance(cfg, OracleReference) else None
        self.policy = policy

    def begin(self, env: GuidingEnv) -> int:
        if self.oracle is not None:
            self.oracle.reset()
        return self.act(env)

    def act(self, env: GuidingEnv) -> int:
        if self.oracle is not None:
            return self.oracle.act(env)
        return min(int(self.policy.random() * N_ACTIONS), N_ACTIONS - 1)


def run_guiding(task: GuidingTask, learner_cfg, seeds: list[int], n_trials: int,
                predictor: MeshPredictor | None = None, pcfg: PredictorConfig | None = None,
                on_trials=None, start: SavedAgent | None = None) -> UnitResult:
    """Each seed: one learner (or reference), n_trials trials, run by run. A learner learns by
    eq. 13 with gamma ** dt per primitive (eq. 14); a trial cut by the time limit bootstraps
    from Q(o', a') like any other step (the limit is not part of the task). From `start` (a
    saved agent of fewer trials) if given: the outcomes then hold the trials from start.trials
    on. Each trial's simulated duration is a column of its own."""
    unit = UnitRun(seeds, n_trials, start, on_trials, columns=("duration",))
    return run_loops({"": _Trials(task, learner_cfg, unit, predictor, pcfg)})[""]


class _Trials(UnitLoop):
    """One learner's (or reference's) trials on a unit's seeds, run by run (run_guiding)."""

    def __init__(self, task: GuidingTask, learner_cfg, unit: UnitRun,
                 predictor: MeshPredictor | None, pcfg: PredictorConfig | None):
        self.task, self.cfg, self.unit = task, learner_cfg, unit
        self.predictor, self.pcfg = predictor, pcfg
        self.learns = isinstance(learner_cfg, TDLearnerConfig)
        self.streams, self.tables, self.layers = [], [], None

    def pieces(self):
        unit, learns = self.unit, self.learns
        for r, (env_seed, policy) in enumerate(unit.fresh_streams()):
            env = GuidingEnv(self.task)
            if unit.resumes:
                policy, env.np_random = unit.saved_stream(r, "policy"), unit.saved_stream(r, "env")
            agent = LearnerAgent(self.cfg, policy, self.predictor, self.pcfg) if learns \
                else ReferenceAgent(self.cfg, policy)
            if learns:
                unit.restore(agent.learner, r)
            for k in range(unit.trials):
                obs, _ = env.reset(seed=env_seed if k == 0 and not unit.resumes else None)
                action = agent.begin(obs) if learns else agent.begin(env)
                total, n = 0.0, 0
                while True:
                    obs, reward, terminated, truncated, info = env.step(action)
                    total += reward
                    n += 1
                    done = terminated or truncated
                    if learns:     # the last update too, from the trial's last observation
                        action = agent.learn(obs, reward, terminated, info["dt"])
                    elif not done:
                        action = agent.act(env)
                    if done:
                        break
                unit.record(r, k, terminated, n, total, duration=info["time"])
                yield 1
            self.streams.append({"env": state_of(env.np_random), "policy": state_of(policy)})
            if learns:
                self.tables.append((agent.learner.q, agent.learner.updates))
                self.layers = agent.learner.layers
            env.close()

    def result(self) -> UnitResult:
        meta = {"n_actions": N_ACTIONS}
        if not self.learns:
            return self.unit.result(self.streams, None, None, meta)
        meta["layers"] = layout(self.layers)
        return self.unit.result(self.streams, np.stack([q for q, _ in self.tables]),
                                np.stack([n for _, n in self.tables]), meta)


def run_unit(config, learner: str, seeds: list[int], on_trials=None,
             start: SavedAgent | None = None) -> dict:
    """One unit of an experiment config: its trials, with each trial's simulated duration,
    and the agent it leaves (with which predictor it saw); continued from `start` if given."""
    trained = get_predictor(config.task, config.predictor) if config.predictor else None
    result = run_guiding(config.task, config.learners[learner], list(seeds), config.trials,
                         trained.predictor if trained else None, config.predictor, on_trials,
                         start)
    if trained is not None:
        result.agent.meta["predictor"] = trained.path.name
    return result.tables(learner)


def warm_up(task: GuidingTask) -> None:
    """Compile (or load from numba's cache) the world's kernels: one step of each primitive."""
    env = GuidingEnv(task)
    env.reset(seed=0)
    for action in range(N_ACTIONS):
        env.step(action)
