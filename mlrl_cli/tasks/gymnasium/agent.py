"""MLRLAgent: the learner of `mlrl train` in a user's own loop over a Gymnasium env.

    agent = MLRLAgent(env, layers=[{"inputs": {"row": 4}}, {"inputs": {"row": 4, "col": 12}}],
                      observation={"row": 4, "col": 12}, seed=0)
    obs, _ = env.reset(seed=agent.env_seed)
    action = agent.act(obs)                                  # the episode's first action
    while True:
        obs, reward, terminated, truncated, _ = env.step(action)
        action = agent.learn(reward, obs, terminated, truncated)   # eq. 13, then a'
        if terminated or truncated:
            break

It is the runner's learner, decision for decision: the same rule (SingleMLRL, MLRL's scalar
twin), the same binning (`Observation`) and the same stream of uniforms for a seed, so a loop
like the one above with `env.reset(seed=agent.env_seed)` repeats `mlrl train`'s run of that
seed exactly (tested).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, TypeAdapter, ValidationError

from mlrl_cli.core.learner import SingleMLRL, components, layers_from_config
from mlrl_cli.core.spec import TDLearnerConfig
from mlrl_cli.errors import ConfigError
from mlrl_cli.schema import format_validation_error, read_yaml, validate
from mlrl_cli.tasks.gymnasium.binning import Observation
from mlrl_cli.tasks.gymnasium.config import GymnasiumTask
from mlrl_cli.tasks.gymnasium.envs import Draws, make_env, n_actions, run_streams

_OBSERVATION = TypeAdapter(GymnasiumTask.model_fields["observation"].annotation)
_ONE = np.ones(1, dtype=bool)


class _ConfigFile(BaseModel):
    """The parts of an experiment config an agent reads (the rest is `mlrl train`'s)."""

    model_config = ConfigDict(extra="ignore")
    task: GymnasiumTask
    learners: dict[str, Any]


class MLRLAgent:
    """A multi-layered SARSA / Q-learning agent (paper, 2.4) over a Gymnasium env's spaces.

    `layers` are the config's (`[{"inputs": {component: bins}, "weight": w, "step_size": a}]`),
    over the components `observation` names (task.observation's format; default one component
    per element: `s` for a Discrete observation). `target`, `epsilon`, `gamma` and `bias` are
    TDLearnerConfig's, with its defaults when not given. The number of actions is the env's
    (a Discrete action space). `seed` gives the agent's stream of uniforms and `env_seed`, the
    seed of the env's first reset under which `mlrl train` runs that seed.
    """

    def __init__(self, env, *, layers: list[dict], observation: dict | None = None,
                 target: str | None = None, epsilon: float | None = None,
                 gamma: float | None = None, bias: float | None = None, seed: int = 0):
        given = dict(target=target, epsilon=epsilon, gamma=gamma, bias=bias)
        cfg = validate(TDLearnerConfig, {"kind": "td", "layers": layers,
                                         **{k: v for k, v in given.items() if v is not None}},
                       "MLRLAgent")
        try:
            spec = _OBSERVATION.validate_python(observation)
        except ValidationError as e:
            raise ConfigError(format_validation_error("MLRLAgent: observation", e)) from None
        self._build(env.observation_space, env.action_space, spec, cfg, seed)
        self.env = env

    @classmethod
    def from_config(cls, config: str | Path | dict, learner: str, *, seed: int = 0,
                    env=None) -> "MLRLAgent":
        """The agent of learner `learner` of an experiment config (a YAML file or its mapping)
        on its task; `env` defaults to a new env of the task (`agent.env`)."""
        source = str(config) if not isinstance(config, dict) else "config"
        data = dict(config) if isinstance(config, dict) else read_yaml(Path(config))
        parts = validate(_ConfigFile, data, source)
        if learner not in parts.learners:
            raise ConfigError(f"{source}: learners: no learner {learner!r} (there are "
                              f"{', '.join(parts.learners)})")
        cfg = validate(TDLearnerConfig, parts.learners[learner], f"{source}: learners.{learner}")
        agent = cls.__new__(cls)
        agent.env = env if env is not None else _made(parts.task)
        agent._build(agent.env.observation_space, agent.env.action_space,
                     parts.task.observation, cfg, seed)
        return agent

    def _build(self, observation_space, action_space, spec, cfg: TDLearnerConfig, seed: int):
        try:
            self.n_actions = n_actions(action_space)
            self.observation = Observation(observation_space, spec)
        except ValueError as e:
            raise ConfigError(f"MLRLAgent: {e}") from None
        self.config = cfg
        self.learner = SingleMLRL.from_config(cfg, self.n_actions)
        self._features = list(components(layers_from_config(cfg)).items())
        for name, n in self._features:
            if name not in self.observation.components:
                raise ConfigError(f"MLRLAgent: a layer sees {name!r}, not a component of the "
                                  f"observation ({', '.join(self.observation.names)})")
            wrong = self.observation.check_bins(name, n)
            if wrong:
                raise ConfigError(f"MLRLAgent: {wrong}")
        self._start = int(action_space.start)
        self.env_seed, policy = run_streams(seed)
        self._draws = Draws([policy])
        self._cells: list[int] | None = None     # where the pending action was chosen
        self._action = 0

    # -- what a loop calls ------------------------------------------------------------------------
    def act(self, obs, greedy: bool = False) -> int:
        """The action at `obs`, the first of an episode (epsilon-greedy from the agent's stream;
        `greedy`: the greedy action, ties toward the lowest, no draw); `learn` learns from it."""
        self._cells = self._cells_of(obs)
        q = self.learner.q_values(self._cells)
        self._action = int(np.argmax(q)) if greedy else self.learner.select(q, *self._u())
        return self._action + self._start

    def learn(self, reward: float, next_obs, terminated: bool, truncated: bool = False) -> int:
        """One step of learning from (o, a, r, o'): the TD error, eq. 13 on every layer, and
        the next action a' at o' (SARSA chooses it before the update, Q-learning after). A
        terminated episode's target is r alone; a truncated one bootstraps from Q(o', a').
        After the episode's last step, start the next with `act`."""
        if self._cells is None:
            raise RuntimeError("MLRLAgent.learn: no action to learn from; call act(obs) at the "
                               "start of each episode")
        cells = self._cells_of(next_obs)
        self._action = self.learner.learn(self._cells, self._action, float(reward), cells,
                                          self.learner.gamma, bool(terminated), self._u())
        self._cells = None if (terminated or truncated) else cells
        return self._action + self._start

    def q_values(self, obs) -> np.ndarray:
        """Q(o, .) = b + sum_k w_k Q_k(phi_k(o), .) (eq. 12), one value per action."""
        return np.asarray(self.learner.q_values(self._cells_of(obs)))

    @property
    def q(self) -> np.ndarray:
        """Every layer's table, q[cell, action], layer k from its offset on (as MLRL's q[run])."""
        return self.learner.q

    def _cells_of(self, obs) -> list[int]:
        cols = self.observation.columns(obs, 1)
        bins = self.observation.bins(cols, self._features)
        return self.learner.cells({name: int(b[0]) for (name, _), b in bins.items()})

    def _u(self) -> tuple[float, float]:
        u_explore, u_choice = self._draws.take(_ONE)
        return float(u_explore[0]), float(u_choice[0])


def _made(task: GymnasiumTask):
    try:
        return make_env(task)
    except ValueError as e:
        raise ConfigError(str(e)) from None
