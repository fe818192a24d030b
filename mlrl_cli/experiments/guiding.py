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
from mlrl_cli.core.learner import MLRL, Layer
from mlrl_cli.core.predictor import MeshPredictor
from mlrl_cli.core.spec import TDLearnerConfig
from mlrl_cli.envs.guiding.config import GuidingTask
from mlrl_cli.envs.guiding.env import N_ACTIONS, GuidingEnv
from mlrl_cli.envs.guiding.perception import OBSERVATION
from mlrl_cli.experiments.runner import atomic_path, write_text_atomic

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
    layer = Layer(tuple(inputs), tuple(inputs.values()), 1.0, 1.0)
    index = {(c, n): np.array([bin_index(c, obs[OBSERVATION.index(c)], n, output_range)])
             for c, n in inputs.items()}
    return int(layer.cell(index)[0])


# -- the predictor -------------------------------------------------------------------------------

def lateral_velocity(env: GuidingEnv, before: tuple[float, float], camera_yaw: float, dt: float):
    """The guided robot's mean velocity across the camera's line of sight over the last
    primitive [m/s], positive toward the image's right (the training target, from the
    simulator: a choice, as the paper does not say how its predictor measured it)."""
    g = env.world.guided.pose
    dx, dy = g.x - before[0], g.y - before[1]
    # image right is the camera's yaw turned clockwise by 90 degrees
    return (dx * math.sin(camera_yaw) - dy * math.cos(camera_yaw)) / dt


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


def train_predictor(task: GuidingTask, cfg: PredictorConfig, on_time=None):
    """Random primitives for cfg.training_time simulated seconds; returns (cells, targets)."""
    env = GuidingEnv(task)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([cfg.seed, 1])))
    obs, _ = env.reset(seed=int(np.random.SeedSequence([cfg.seed, 0]).generate_state(1)[0]))
    cells, targets, elapsed = [], [], 0.0
    n_cells = int(np.prod(list(cfg.inputs.values())))
    while elapsed < cfg.training_time:
        before = (env.world.guided.pose.x, env.world.guided.pose.y)
        yaw = env.world.camera_pose()[2]
        seen = obs[OBSERVATION.index("guided_u")] != NOT_DETECTED
        cell = mesh_cell(cfg.inputs, obs, cfg.output_range)
        action = cfg.training_primitives[int(rng.integers(len(cfg.training_primitives)))]
        obs, _, terminated, truncated, info = env.step(action)
        if seen:  # a prediction is only of use, and only trained, while the robot is in view
            cells.append(cell)
            targets.append(lateral_velocity(env, before, yaw, info["dt"]))
        elapsed += info["dt"]
        if on_time:
            on_time(info["dt"])
        if terminated or truncated:
            obs, _ = env.reset()
    return n_cells, np.array(cells), np.array(targets)


def get_predictor(task: GuidingTask, cfg: PredictorConfig, on_time=None) -> TrainedPredictor:
    """The trained predictor for this world and mesh: loaded if its artefact exists, else
    trained, evaluated on held-out samples, and saved atomically."""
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


def _bins(learner: MLRL, obs: np.ndarray, predictor: MeshPredictor | None,
          pcfg: PredictorConfig | None) -> dict:
    values = dict(zip(OBSERVATION, obs))
    if predictor is not None:
        values[PREDICTED] = float(predictor.predict([mesh_cell(pcfg.inputs, obs, pcfg.output_range)])[0])
    rng = pcfg.output_range if pcfg else 1.0
    out = {}
    for layer in learner.layers:
        for c, n in zip(layer.components, layer.bins):
            out[(c, n)] = np.array([bin_index(c, float(values[c]), n, rng)])
    return out


def run_guiding(task: GuidingTask, learner_cfg: TDLearnerConfig, seeds: list[int], n_trials: int,
                predictor: MeshPredictor | None = None, pcfg: PredictorConfig | None = None,
                on_trials=None) -> GuidingResult:
    """Each seed: one learner, n_trials trials; the TD target of a primitive lasting dt is
    r + gamma ** dt * Q(o', a') (eq. 14), r alone on success. A trial cut by the time limit
    bootstraps from Q(o', a') like any other step (the limit is not part of the task)."""
    shape = (len(seeds), n_trials)
    success = np.zeros(shape, dtype=bool)
    steps = np.zeros(shape, dtype=np.int64)
    returns = np.zeros(shape)
    duration = np.zeros(shape)
    for r, seed in enumerate(seeds):
        env_ss, policy_ss = np.random.SeedSequence(seed).spawn(2)
        policy = np.random.Generator(np.random.PCG64(policy_ss))
        env = GuidingEnv(task)
        learner = MLRL.from_config(learner_cfg, 1, N_ACTIONS)
        ones = np.ones(1, dtype=bool)
        for k in range(n_trials):
            obs, _ = env.reset(seed=int(env_ss.generate_state(1)[0]) if k == 0 else None)
            cells = learner.cells(_bins(learner, obs, predictor, pcfg))
            action = learner.select(learner.q_values(cells), *policy.random((2, 1)))
            total, n = 0.0, 0
            while True:
                obs, reward, terminated, truncated, info = env.step(int(action[0]))
                total += reward
                n += 1
                cells_next = learner.cells(_bins(learner, obs, predictor, pcfg))
                discount = learner.gamma ** info["dt"]
                action = learner.learn(cells, action, reward, cells_next, discount,
                                       np.array([terminated]), policy.random((2, 1)), ones)
                cells = cells_next
                if terminated or truncated:
                    break
            success[r, k], steps[r, k], returns[r, k] = terminated, n, total
            duration[r, k] = info["time"]
            if on_trials:
                on_trials(1)
    return GuidingResult(list(seeds), success, steps, returns, duration)
