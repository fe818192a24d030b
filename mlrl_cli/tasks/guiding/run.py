"""The guiding experiment (paper, 3.2 and 4.2): the mesh predictor, then learners on the
guiding robot's observation, one primitive per decision, discounted by gamma ** dt (eq. 14).

Each run owns its streams, spawned from `SeedSequence(seed)`: the environment's (its pymunk
world, start poses and the guided robot's random turns, via `reset(seed=...)` once) and the
learner's (two uniforms per decision). The learner is the same `MLRL` as the capture task's.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlrl_cli.config import PREDICTED, PredictorConfig
from mlrl_cli.core.learner import Layer, SingleMLRL
from mlrl_cli.core.predictor import MeshPredictor
from mlrl_cli.core.spec import TDLearnerConfig
from mlrl_cli.tasks.guiding.config import GuidingTask
from mlrl_cli.tasks.guiding.env import N_ACTIONS, GuidingEnv
from mlrl_cli.tasks.guiding.perception import OBSERVATION
from mlrl_cli.tasks.guiding.references import (SEARCH_GUIDED, TOWARD, Oracle, OracleReference,
                                              RandomReference)
from mlrl_cli.results import atomic_path, write_text_atomic

NOT_DETECTED = -1.0


def bin_index(component: str, value: float, n_bins: int, output_range: float) -> int:
    """A guiding component's bin (choice). neck: uniform over [-1, 1]. predicted: uniform over
    [-output_range, output_range]. Image quantities: bin 0 is 'not detected' (-1), the other
    n_bins - 1 bins split [0, 1] uniformly (one bin only: everything is bin 0)."""
    if component == "neck":
        raw = math.floor((value + 1) / 2 * n_bins)
        return min(max(raw, 0), n_bins - 1)
    if component == PREDICTED:
        raw = math.floor((value + output_range) / (2 * output_range) * n_bins)
        return min(max(raw, 0), n_bins - 1)
    if n_bins == 1:
        return 0
    if value == NOT_DETECTED:
        return 0
    raw = math.floor(value * (n_bins - 1))
    return 1 + min(max(raw, 0), n_bins - 2)


def mesh_cell(inputs: dict[str, int], obs: np.ndarray, output_range: float) -> int:
    """The predictor's mesh cell of an observation: its inputs' bins, row-major (as a Layer)."""
    layer = Layer(tuple(inputs), tuple(inputs.values()), 1.0, 1.0)
    cell = 0
    for (c, n), stride in zip(inputs.items(), layer.strides):
        cell += bin_index(c, float(obs[OBSERVATION.index(c)]), n, output_range) * stride
    return cell


# -- the predictor -------------------------------------------------------------------------------

def lateral_velocity(before: tuple[float, float], after: tuple[float, float], camera_yaw: float,
                     dt: float) -> float:
    """The velocity [m/s] across the line of sight of a camera looking along camera_yaw,
    positive toward the image's right, of a point that moved from `before` to `after` (world
    coordinates [m]) in dt seconds."""
    dx, dy = after[0] - before[0], after[1] - before[1]
    # image right is the camera's yaw turned clockwise by 90 degrees
    return (dx * math.sin(camera_yaw) - dy * math.cos(camera_yaw)) / dt


def training_action(env: GuidingEnv, cfg: PredictorConfig, rng: np.random.Generator) -> int:
    """The training behaviour (paper: random primitives 'around the guided robot'), on what the
    guiding robot itself knows: search (A5) when the last image did not show the guided robot,
    close in (A1) when its estimate is farther than cfg.stay_within, else a uniformly random
    primitive of cfg.training_primitives. One draw of rng per decision, whichever is taken."""
    pick = cfg.training_primitives[int(rng.integers(len(cfg.training_primitives)))]
    est, me = env.estimates.guided, env.world.guiding.pose
    if env.percept.body is None or est is None:
        return SEARCH_GUIDED
    if math.hypot(est[0] - me.x, est[1] - me.y) > cfg.stay_within:
        return TOWARD
    return pick


def train_predictor(task: GuidingTask, cfg: PredictorConfig, on_time=None):
    """cfg.training_time simulated seconds of the training behaviour; returns (n_cells, cells,
    targets). A sample pairs the observation at the end of a primitive with the guided robot's
    velocity over that primitive as the guiding robot measures it: the change of its camera
    estimate of the guided robot's position (depth and bearing from the image, carried in the
    world frame by odometry) over the primitive, across the line of sight of the closing image.
    Only primitives that began and ended with the guided robot in view give a sample."""
    env = GuidingEnv(task)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([cfg.seed, 1])))
    obs, _ = env.reset(seed=int(np.random.SeedSequence([cfg.seed, 0]).generate_state(1)[0]))
    cells, targets, elapsed = [], [], 0.0
    n_cells = int(np.prod(list(cfg.inputs.values())))
    while elapsed < cfg.training_time:
        seen = env.percept.body is not None
        before = env.estimates.guided
        obs, _, terminated, truncated, info = env.step(training_action(env, cfg, rng))
        if seen and env.percept.body is not None:
            cells.append(mesh_cell(cfg.inputs, obs, cfg.output_range))
            targets.append(lateral_velocity(before, env.estimates.guided,
                                            env.world.camera_pose()[2], info["dt"]))
        elapsed += info["dt"]
        if on_time:
            on_time(info["dt"])
        if terminated or truncated:
            obs, _ = env.reset()
    return n_cells, np.array(cells, dtype=np.int64), np.array(targets, dtype=np.float64)


def predictor_key(task: GuidingTask, cfg: PredictorConfig) -> str:
    blob = json.dumps({"task": task.model_dump(mode="json"),
                       **cfg.model_dump(mode="json", exclude={"cache_dir", "output_range"})},
                      sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


@dataclass(frozen=True)
class TrainedPredictor:
    predictor: MeshPredictor
    explained_variance: float
    samples: int
    path: Path

    def fit(self, cfg: PredictorConfig) -> dict:
        """What `predictor.json` says of the fit: the held-out share of variance explained
        (a fraction), the samples, the cells visited, the training time and the artefact."""
        return {"explained_variance": self.explained_variance, "samples": self.samples,
                "cells": int(self.predictor.count.size),
                "cells_visited": int((self.predictor.count > 0).sum()),
                "holdout": cfg.holdout, "training_time": cfg.training_time,
                "target": "the guided robot's velocity across the camera's line of sight over "
                          "the primitive that ended at the observation, measured from the camera "
                          "and odometry [m/s]",
                "artefact": self.path.name}


def get_predictor(task: GuidingTask, cfg: PredictorConfig, on_time=None) -> TrainedPredictor:
    """The trained predictor for this world and mesh: loaded if its artefact exists, else
    trained, evaluated on held-out samples (the last cfg.holdout of them), and saved atomically."""
    path = Path(cfg.cache_dir) / f"predictor-{predictor_key(task, cfg)}.npz"
    meta = path.with_suffix(".json")
    if path.is_file() and meta.is_file():
        info = json.loads(meta.read_text())
        return TrainedPredictor(MeshPredictor.load(path), info["explained_variance"],
                                info["samples"], path)
    n_cells, cells, targets = train_predictor(task, cfg, on_time)
    split = int(len(cells) * (1 - cfg.holdout))
    fitted = MeshPredictor.fit(n_cells, cells[:split], targets[:split])
    r2 = fitted.explained_variance(cells[split:], targets[split:])
    predictor = MeshPredictor.fit(n_cells, cells, targets)  # frozen on all the data
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        predictor.save(f)  # a file object: np.savez would add .npz to a name
    write_text_atomic(meta, json.dumps({"explained_variance": r2, "samples": int(len(cells)),
                                        "training_time": cfg.training_time}))
    return TrainedPredictor(predictor, r2, int(len(cells)), path)


# -- the learners ---------------------------------------------------------------------------------

@dataclass
class GuidingResult:
    seeds: list[int]
    success: np.ndarray  # [run, trial]
    steps: np.ndarray  # primitives taken
    returns: np.ndarray  # undiscounted sum of rewards
    duration: np.ndarray  # simulated seconds


class LearnerAgent:
    """A learner's whole view of the task: the observation, the predictor's output of it, the
    reward and each primitive's duration; never the environment itself."""

    def __init__(self, cfg: TDLearnerConfig, policy: np.random.Generator,
                 predictor: MeshPredictor | None, pcfg: PredictorConfig | None):
        self.learner = SingleMLRL.from_config(cfg, N_ACTIONS)
        self.policy, self.predictor, self.pcfg = policy, predictor, pcfg
        self.output_range = pcfg.output_range if pcfg else 1.0
        self.components = [(c, n, OBSERVATION.index(c) if c != PREDICTED else None)
                           for c, n in cfg.components.items()]

    def _cells(self, obs: np.ndarray) -> list[int]:
        bins = {}
        for c, n, i in self.components:
            value = float(obs[i]) if i is not None else float(self.predictor.mean[
                mesh_cell(self.pcfg.inputs, obs, self.pcfg.output_range)])
            bins[c] = bin_index(c, value, n, self.output_range)
        return self.learner.cells(bins)

    def _draws(self) -> tuple[float, float]:
        u = self.policy.random(2)
        return float(u[0]), float(u[1])

    def begin(self, obs: np.ndarray) -> int:
        self.cells = self._cells(obs)
        self.action = self.learner.select(self.learner.q_values(self.cells), *self._draws())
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
                on_trials=None) -> GuidingResult:
    """Each seed: one learner (or reference), n_trials trials. A learner learns by eq. 13 with
    gamma ** dt per primitive (eq. 14); a trial cut by the time limit bootstraps from Q(o', a')
    like any other step (the limit is not part of the task)."""
    shape = (len(seeds), n_trials)
    success = np.zeros(shape, dtype=bool)
    steps = np.zeros(shape, dtype=np.int64)
    returns = np.zeros(shape)
    duration = np.zeros(shape)
    learns = isinstance(learner_cfg, TDLearnerConfig)
    for r, seed in enumerate(seeds):
        env_ss, policy_ss = np.random.SeedSequence(seed).spawn(2)
        policy = np.random.Generator(np.random.PCG64(policy_ss))
        env = GuidingEnv(task)
        agent = LearnerAgent(learner_cfg, policy, predictor, pcfg) if learns \
            else ReferenceAgent(learner_cfg, policy)
        for k in range(n_trials):
            obs, _ = env.reset(seed=int(env_ss.generate_state(1)[0]) if k == 0 else None)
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
            success[r, k], steps[r, k], returns[r, k] = terminated, n, total
            duration[r, k] = info["time"]
            if on_trials:
                on_trials(1)
    return GuidingResult(list(seeds), success, steps, returns, duration)
