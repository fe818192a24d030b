"""Before workers fork: compile the numba kernels on tiny inputs (or load them from numba's
on-disk cache), and solve the optimal references the units will ask for."""
from __future__ import annotations

from mlrl_cli.core.spec import LayerSpec, TDLearnerConfig
from mlrl_cli.tasks.capture.config import CaptureTask, OptimalReferenceConfig, ReferenceConfig
from mlrl_cli.tasks.capture import optimal
from mlrl_cli.tasks.capture.run import run_capture


def warm_up() -> None:
    task = CaptureTask(steps_per_trial=2)
    two = TDLearnerConfig(kind="td", layers=[LayerSpec(inputs={"x": 2}), LayerSpec(inputs={"x": 2, "ydot": 2})])
    for target in ("sarsa", "q_learning"):
        run_capture(task, two.model_copy(update={"target": target}), [0], 2, [], "numba")
    run_capture(task, ReferenceConfig(kind="reference", target="position"), [0], 2, [], "numba")
    for target in ("optimal_full", "optimal_belief"):     # the DP and the policy's loop
        run_capture(task, OptimalReferenceConfig(kind="reference", target=target, grid_step=0.1,
                                                 belief_step=4.0), [0], 2, [], "numba")


def solve_optimal(configs) -> None:
    """Each optimal reference of these configs solved once, here: forked workers inherit the
    solutions (`optimal.solved` keeps them) instead of each solving them again."""
    for cfg in configs:
        for ref in cfg.learners.values():
            if isinstance(ref, OptimalReferenceConfig):
                optimal.solved(cfg.task, ref)
