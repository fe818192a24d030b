"""What a user writes about the capture task: the task's parameters (`task:`), its references
(learners of `kind: reference`) and the names it gives the observation's components."""
from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from mlrl_cli.schema import Strict
from mlrl_cli.tasks.kind import ReportInput, TaskConfig

COMPONENTS = ("x", "y", "ydot")
"""Observation components, in the order of the observation vector o = (x, y, ydot)."""

RATE = "capture rate"
"""The mean success of trials (spec: 'capture rate')."""

FIELD_LABELS = {"task.agent_var": ("σ²", "σ², variance of the agent's step [length²]"),
                "task.agent_mean_step": ("task.agent_mean_step", "u, mean step of the agent [length]"),
                "task.capture_radius": ("task.capture_radius", "R, capture radius [length]"),
                "task.robot_step": ("task.robot_step", "Δ, robot step [length]"),
                "task.sight_radius": ("task.sight_radius", "L, sight radius [length]")}
"""Swept fields as the figures name them: (short name, axis label)."""

REPORT_INPUTS = (ReportInput("paper", "mlrl train configs/capture/paper.yaml"),
                 ReportInput("sigma015", "mlrl train configs/capture/sigma015.yaml"),
                 ReportInput("sweep", "mlrl sweep configs/capture/sigma-sweep.yaml"))
"""The results the reproduction report reads (`mlrl report --paper ... --sweep ...`)."""


class CaptureTask(TaskConfig):
    """Parameters of the capture task; defaults from the spec."""

    kind: Literal["capture"] = Field("capture", description="Task name.")
    sight_radius: float = Field(
        5.0, gt=0, description="L, radius of the half disc of sight [length units]. Default 5.0 "
        "(choice: 100 bins over [-L, L] are then one capture radius wide)."
    )
    steps_per_trial: int = Field(
        10, ge=1, description="T, steps per trial [steps]; the approach speed is L / T. "
        "Default 10 (choice)."
    )
    capture_radius: float = Field(
        0.1, ge=0, description="R, the trial succeeds if |y_T| <= R [length units]. Default 0.1 (paper)."
    )
    robot_step: float = Field(
        0.2, ge=0, description="Delta, the robot's sideways displacement per move [length units]. "
        "Default 0.2 (paper)."
    )
    agent_mean_step: float = Field(
        0.2, ge=0, description="u, magnitude of the agent's mean step, whose sign flips every step "
        "[length units per step]. Default 0.2 (paper)."
    )
    agent_var: float = Field(
        0.15, ge=0, description="sigma^2, variance of the agent's step [length units^2]. "
        "Default 0.15 (paper, read literally; sigma = 0.15 is agent_var 0.0225)."
    )
    ydot_max: float = Field(
        1.0, gt=0, description="With more than 2 bins, ydot is binned uniformly over "
        "[-ydot_max, ydot_max] [length units per step]. Default 1.0 (choice)."
    )

    @property
    def agent_std(self) -> float:
        return float(np.sqrt(self.agent_var))


class ReferenceConfig(Strict):
    """A feedback controller of the capture task (paper, 4.1); not a learner."""

    kind: Literal["reference"] = Field(description="'reference': a fixed controller.")
    target: Literal["position", "position_plus_mean_step"] = Field(
        description="'position': Reference 1, aims at y_t. 'position_plus_mean_step': "
        "Reference 2, aims at y_t + s_t u, being told the sign of u (paper, 4.1)."
    )


