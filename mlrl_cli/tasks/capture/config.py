"""What a user writes about the capture task: the task's parameters (`task:`), its references
(learners of `kind: reference`), the fields its experiments have beside them (the dominance
snapshots) and the names it gives the observation's components and its datasets."""
from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from mlrl_cli.schema import Strict
from mlrl_cli.tasks.kind import ReportInput, TaskConfig

COMPONENTS = ("x", "y", "ydot")
"""Observation components, in the order of the observation vector o = (x, y, ydot)."""

SIGN_UNTILED = ("ydot with 2 bins is binned by its sign (spec), a line at 0 that offset tilings "
                "would move; give ydot 3 bins or more, or the layer one tiling")
"""Why a layer of offset tilings may not see ydot's 2 bins (mlrl_cli/core/tiles.py)."""

RATE = "capture rate"
# The paper's moving-average windows [trials]: Fig. 5 (2,000) and Fig. 6 (200).
PAPER_WINDOWS = (2000, 200)
"""The mean success of trials (spec: 'capture rate')."""

FIELD_LABELS = {"task.agent_var": ("σ²", "σ², variance of the agent's step [length²]"),
                "task.agent_mean_step": ("task.agent_mean_step", "u, mean step of the agent [length]"),
                "task.capture_radius": ("task.capture_radius", "R, capture radius [length]"),
                "task.robot_step": ("task.robot_step", "Δ, robot step [length]"),
                "task.sight_radius": ("task.sight_radius", "L, sight radius [length]")}
"""Swept fields as the figures name them: (short name, axis label)."""

REPORT_INPUTS = (
    ReportInput("paper", "mlrl train configs/capture/paper.yaml", "results/capture-paper"),
    ReportInput("sigma015", "mlrl train configs/capture/sigma015.yaml",
                "results/capture-sigma015"),
    ReportInput("sweep", "mlrl sweep configs/capture/sigma-sweep.yaml",
                "results/capture-sigma-sweep"))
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



class OptimalReferenceConfig(Strict):
    """The best possible policy, by dynamic programming (tasks/capture/optimal.py); not a
    learner. It bounds what any policy on the same information can reach, which References 1
    and 2 (heuristics) cannot."""

    kind: Literal["reference"] = Field(description="'reference': a fixed controller.")
    target: Literal["optimal_full", "optimal_belief"] = Field(
        description="'optimal_full': the optimal policy told the agent's sign s_t, as "
        "Reference 2 is. 'optimal_belief': the Bayes-optimal policy on what the robot observes "
        "(y_t and the observed ydot_t; its belief over s_0 from their likelihoods)."
    )
    grid_step: float = Field(
        0.01, gt=0, description="The y grid's step of the dynamic programme [length units]; "
        "must divide the robot's step. Default 0.01: halving it changes the capture rate by at "
        "most 0.0003 over sigma^2 = 0.01 ... 0.15 (choice; tests/test_capture_optimal.py).")
    belief_step: float = Field(
        0.5, gt=0, description="optimal_belief: the step of its grid over the log-odds of "
        "s_t = +1 [log-odds, no unit]. Default 0.5: the rate agrees with step 0.1 to 0.0001 "
        "(choice).")
    belief_max: float = Field(
        12.0, gt=0, description="optimal_belief: that grid spans [-belief_max, belief_max] "
        "[log-odds, no unit]. Default 12 (P(s = +1) within 6e-6 of 0 and 1 at its ends; choice).")


def robot_cells(robot_step: float, grid_step: float) -> int | None:
    """The robot's step in cells of an optimal reference's y grid, or None when the grid step
    does not divide it into a whole number of cells (at least one)."""
    cells = robot_step / grid_step
    return round(cells) if abs(cells - round(cells)) <= 1e-9 and round(cells) >= 1 else None


class CaptureExperiment(Strict):
    """The fields an experiment config of the capture task has beside those of every
    experiment (at the top level, beside `task`): when D_1 (eq. 15) is taken, and which of
    those snapshots the figures and claims read."""

    dominance_snapshots: list[int] = Field(
        [2000, 20000],
        description="Take D_1 (eq. 15) after these many trials [trials]; those past `trials` "
        "are taken when a continued run gets there. Default 2,000 and "
        "20,000 (spec: early and late); the paper configs take a log grid from 50 trials on, "
        "for D_1 against trials.",
    )
    dominance_maps: list[int] = Field(
        [2000, 20000],
        description="The snapshots Fig. 7 draws as maps, and the early and late of the "
        "dominance claims [trials]; each one of dominance_snapshots (those that are not are "
        "left out). Default 2,000 and 20,000 (spec: early and late).",
    )


DOMINANCE = "dominance.parquet"
"""The results dataset of D_1 snapshots (learners of two or more layers), one part per unit."""
UPDATED = "updated"
"""dominance.parquet's column beside d1: whether any value of the cell was ever moved from 0."""
