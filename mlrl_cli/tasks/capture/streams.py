"""Each run's random streams, and how a block of trials draws from them.

A run (one seed) owns three generators spawned from `numpy.random.SeedSequence(seed)`, one per
kind of draw, so that drawing a block of K trials consumes each stream in the same order
whatever K is: results do not depend on how trials are chunked, nor on which runs share a
batch. Per trial the task draws a fixed number of values, used or not:

- sign:   1 uniform, s_0 = +1 if < 0.5 else -1
- noise:  T + 1 standard normals: column 0 gives ydot_0, column t + 1 the agent's step t
- policy: T pairs of uniforms (u_explore, u_choice) for the action chosen at o_t

The environment's draws do not depend on the learner, so every learner with the same seed
meets the same agent (common random numbers: paired comparisons between learners are fair).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

STREAMS = ("sign", "noise", "policy")


def run_generators(seed: int) -> dict[str, np.random.Generator]:
    children = np.random.SeedSequence(seed).spawn(len(STREAMS))
    return {name: np.random.Generator(np.random.PCG64(c)) for name, c in zip(STREAMS, children)}


class Draws(NamedTuple):
    """Draws for a block of K trials of R runs (a named tuple: the compiled loops take it)."""

    sign_u: np.ndarray  # [run, trial]
    noise: np.ndarray  # [run, trial, T + 1]
    policy: np.ndarray  # [run, trial, T, 2]


def draw_block(generators: list[dict[str, np.random.Generator]], n_trials: int, steps: int) -> Draws:
    """The next `n_trials` trials' draws of every run, each run's drawn into its own row (no
    copies: the block is drawn in place)."""
    n_runs = len(generators)
    draws = Draws(sign_u=np.empty((n_runs, n_trials)), noise=np.empty((n_runs, n_trials, steps + 1)),
                  policy=np.empty((n_runs, n_trials, steps, 2)))
    for r, g in enumerate(generators):
        g["sign"].random(out=draws.sign_u[r])
        g["noise"].standard_normal(out=draws.noise[r])
        g["policy"].random(out=draws.policy[r])
    return draws
