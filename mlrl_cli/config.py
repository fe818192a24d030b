"""Experiment configs: YAML files validated by pydantic, with `--set dotted.key=value` overrides.

Every error a user can cause surfaces as `ConfigError`, whose message is one line naming the
file and the field; the CLI prints it and exits with code 2.
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import Field, field_validator, model_validator

from mlrl_cli.core.spec import TDLearnerConfig
from mlrl_cli.tasks.capture.env import COMPONENTS as CAPTURE_COMPONENTS
from mlrl_cli.tasks.capture.env import CaptureTask
from mlrl_cli.tasks.guiding.config import GuidingTask
from mlrl_cli.tasks.guiding.perception import OBSERVATION as GUIDING_OBSERVATION
from mlrl_cli.tasks.guiding.references import OracleReference, RandomReference
from mlrl_cli.schema import Strict, apply_overrides, read_yaml, validate

class ReferenceConfig(Strict):
    """A feedback controller of the capture task (paper, 4.1); not a learner."""

    kind: Literal["reference"] = Field(description="'reference': a fixed controller.")
    target: Literal["position", "position_plus_mean_step"] = Field(
        description="'position': Reference 1, aims at y_t. 'position_plus_mean_step': "
        "Reference 2, aims at y_t + s_t u, being told the sign of u (paper, 4.1)."
    )


Reference = Annotated[Union[ReferenceConfig, OracleReference, RandomReference],
                      Field(discriminator="target")]
"""A reference (kind: reference), told apart by its target: the capture task's Reference 1 and
2, the guiding task's oracle and random."""
REFERENCE_TASK = {ReferenceConfig: "capture", OracleReference: "guiding", RandomReference: "guiding"}
Learner = Annotated[Union[TDLearnerConfig, Reference], Field(discriminator="kind")]
Task = Annotated[Union[CaptureTask, GuidingTask], Field(discriminator="kind")]
PREDICTED = "predicted"
"""The guiding learners' extra component: the mesh predictor's output (paper, 3.2)."""
TASK_COMPONENTS = {"capture": CAPTURE_COMPONENTS, "guiding": GUIDING_OBSERVATION + (PREDICTED,)}


class PredictorConfig(Strict):
    """The guiding task's mesh predictor of the guided robot's velocity (paper, 3.2): trained on
    the guided robot's velocity across the camera's line of sight over each primitive, as the
    guiding robot measures it (camera estimates and odometry), paired with the observation that
    ends the primitive."""

    inputs: dict[str, Annotated[int, Field(ge=1)]] = Field(
        {"guided_u": 6, "guided_cos": 5, "guided_sin": 5, "cage_u": 4},
        min_length=1,
        description="The mesh: observation components and their bins (image quantities: one "
        "bin of the count is 'not detected'). Default guided_u 6, guided_cos 5, guided_sin 5, "
        "cage_u 4 (choice: where the robot is in view, which way it faces, and where the cage "
        "is, which tells the half of the field).")
    training_time: float = Field(
        36000.0, gt=0,
        description="Simulated time of random primitives to train on [s]. Default 36,000 "
        "(paper: 10 hours).")
    training_primitives: list[Annotated[int, Field(ge=0, le=7)]] = Field(
        [0, 1, 2, 3, 4], min_length=1,
        description="The primitives drawn uniformly at random during training (indices into "
        "Table 3). Default A0-A4 (paper: the guiding robot moves randomly 'around the guided "
        "robot'; choice: the primitives that move relative to it).")
    stay_within: float = Field(
        0.6, gt=0,
        description="During training the guiding robot closes in (A1) whenever its estimate of "
        "the guided robot is farther than this, centre to centre, and searches (A5) whenever "
        "the last image did not show it; otherwise it takes a random training primitive [m]. "
        "Default 0.6 (choice: just beyond where the guided robot flees at the default reach, "
        "about 0.49 m centre to centre, so the training stays 'around the guided robot' "
        "(paper), where its motion answers the guiding robot's).")
    holdout: float = Field(
        0.2, gt=0, lt=1,
        description="Share of the training samples (the last ones) held out to report the fit "
        "(unitless). Default 0.2 (choice).")
    seed: int = Field(0, ge=0, description="Seed of the training run. Default 0 (choice).")
    output_range: float = Field(
        0.2, gt=0,
        description="The 'predicted' component is binned uniformly over [-output_range, "
        "output_range] [m/s]. Default 0.2, the top speed (choice).")
    cache_dir: str = Field(
        "results/.artefacts",
        description="Where trained predictors are kept, named by a hash of the world config, "
        "the mesh and the seed. Default results/.artefacts (choice).")


class ExperimentConfig(Strict):
    """One experiment: a task, named learners, seeds and a trial budget."""

    name: str = Field(
        min_length=1, pattern=r"^[A-Za-z0-9_.-]+$",
        description="Experiment name; results go to results/<name>/ by default (choice)."
    )
    task: Task = Field(description="The task and its parameters.")
    learners: dict[str, Learner] = Field(
        min_length=1,
        description="Learners by name (sarsa1, sarsa2, mlrl, reference1, reference2 in the "
        "shipped configs); each runs on every seed.",
    )
    seeds: int | list[int] = Field(
        100,
        description="N means the seeds 0 ... N-1; a list gives the seeds themselves (each >= 0). "
        "Default 100 (paper: 100 runs per learner).",
    )
    trials: int = Field(20000, ge=1, description="Trials per run. Default 20,000 (paper: one set).")
    dominance_snapshots: list[int] = Field(
        [2000, 20000],
        description="Take D_1 (eq. 15) after these many trials [trials]. Default 2,000 and "
        "20,000 (spec: early and late).",
    )
    summary_window: int = Field(
        2000, ge=1,
        description="Trials at the start and at the end over which the summary's capture rate "
        "is taken [trials]. Default 2,000 (paper's moving-average window).",
    )
    seeds_per_unit: int = Field(
        10, ge=1,
        description="Seeds run together as one unit of work; changes speed and resumption "
        "granularity, never results. Default 10 (choice).",
    )
    predictor: PredictorConfig | None = Field(
        None,
        description="Guiding task only: the mesh predictor whose binned output is the "
        "'predicted' component. Default none (needed when a layer sees 'predicted').")
    engine: Literal["numba", "numpy"] = Field(
        "numba",
        description="'numba': the compiled loop; 'numpy': the reference implementation it is "
        "tested against (same results, slower). Default numba (choice).",
    )

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v):
        if isinstance(v, int):
            if v < 1:
                raise ValueError("must be at least 1")
            return v
        if not v:
            raise ValueError("the list of seeds is empty")
        if any(s < 0 for s in v):
            raise ValueError(f"seeds must be >= 0, one is {min(v)}")
        if len(set(v)) != len(v):
            raise ValueError("seeds must be distinct")
        return v

    @model_validator(mode="after")
    def _cross_checks(self):
        known = TASK_COMPONENTS[self.task.kind]
        for name, learner in self.learners.items():
            if isinstance(learner, TDLearnerConfig):
                for k, layer in enumerate(learner.layers):
                    for c in layer.inputs:
                        if c not in known:
                            raise ValueError(
                                f"learners.{name}.layers.{k}.inputs: unknown component {c!r} "
                                f"(the {self.task.kind} task has {', '.join(known)})"
                            )
            elif REFERENCE_TASK[type(learner)] != self.task.kind:
                raise ValueError(f"learners.{name}: target {learner.target!r} is a reference of "
                                 f"the {REFERENCE_TASK[type(learner)]} task, not of the "
                                 f"{self.task.kind} task")
        uses_prediction = any(
            PREDICTED in layer.inputs for learner in self.learners.values()
            if isinstance(learner, TDLearnerConfig) for layer in learner.layers)
        if uses_prediction and self.predictor is None:
            raise ValueError("predictor: a layer sees 'predicted', so a predictor section is needed")
        if self.predictor is not None:
            if self.task.kind != "guiding":
                raise ValueError("predictor: only the guiding task has a predictor")
            for c in self.predictor.inputs:
                if c not in GUIDING_OBSERVATION:
                    raise ValueError(f"predictor.inputs: unknown component {c!r} (the guiding "
                                     f"observation has {', '.join(GUIDING_OBSERVATION)})")
        if self.task.kind == "guiding":
            return self
        for s in self.dominance_snapshots:
            if not 1 <= s <= self.trials:
                raise ValueError(f"dominance_snapshots: {s} is not within 1 ... trials ({self.trials})")
        return self

    @property
    def seed_list(self) -> list[int]:
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)


def load_experiment(path: Path, overrides: list[str] = ()) -> ExperimentConfig:
    data = apply_overrides(read_yaml(path), list(overrides), str(path))
    return validate(ExperimentConfig, data, str(path))
