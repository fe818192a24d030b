"""A run's random streams: spawned from its seed, kept and taken up again.

A run (one seed) of the gymnasium and guiding tasks and of an MLRLAgent owns two streams
spawned from `numpy.random.SeedSequence(seed)` (`run_streams`): the env's, which seeds the
run's own env by `reset(seed=...)` once (its later resets continue that stream), and the
learner's, two uniforms (u_explore, u_choice) per decision, read in blocks (`Draws` for a batch
of runs, `RunDraws` for one). What one run draws depends on nothing but its seed. A stream is
kept as its bit generator's state, plain data (what a saved agent holds, JSON-able), and a
Generator rebuilt from it goes on drawing exactly where the first one stopped.
"""
from __future__ import annotations

import numpy as np


def state_of(generator: np.random.Generator) -> dict:
    """The generator's bit generator state (a dict of ints and strings)."""
    return generator.bit_generator.state


def generator_from(state: dict) -> np.random.Generator:
    """A Generator whose next draws are those the generator of `state` would have made."""
    bit_generator = getattr(np.random, state["bit_generator"])()
    bit_generator.state = state
    return np.random.Generator(bit_generator)


DRAWS_PER_BLOCK = 1024
"""Decisions whose uniforms a run draws at once; results do not depend on it (a run's stream
yields the same numbers in blocks of any size)."""


def run_streams(seed: int) -> tuple[int, np.random.Generator]:
    """A run's env seed (for its env's first reset) and its learner's generator."""
    env_ss, policy_ss = np.random.SeedSequence(seed).spawn(2)
    return int(env_ss.generate_state(1)[0]), np.random.Generator(np.random.PCG64(policy_ss))


class Draws:
    """The learner's uniforms of a batch of runs: a decision of run r takes the next pair
    (u_explore, u_choice) of r's own stream, whichever runs decide beside it."""

    def __init__(self, generators: list[np.random.Generator], block: int = DRAWS_PER_BLOCK,
                 taken: list[int] | None = None):
        """`taken`: how many pairs of each generator's first block are used up already (a
        continued run's; the generators then stand where that block was drawn)."""
        self.generators, self.block = generators, block
        self.drawn_from = [state_of(g) for g in generators]   # each block's start, to go on
        self.buffer = np.stack([g.random((block, 2)) for g in generators])
        self.next = np.asarray(taken or [0] * len(generators), dtype=np.int64)
        self._runs = np.arange(len(generators))

    def states(self) -> list[dict]:
        """Each run's stream as a continued run takes it up: {"policy", "taken"}."""
        return [{"policy": s, "taken": int(n)} for s, n in zip(self.drawn_from, self.next)]

    def take(self, deciding: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A pair for every run, arrays [run]; only the `deciding` runs use theirs up."""
        u = self.buffer[self._runs, self.next]
        self.next += deciding
        for r in np.flatnonzero(self.next == self.block):
            self.drawn_from[r] = state_of(self.generators[r])
            self.buffer[r] = self.generators[r].random((self.block, 2))
            self.next[r] = 0
        # two contiguous rows, whatever the count of runs: a compiled loop that takes them
        # is compiled for one array layout (u[:, 0] is strided but for one run)
        explore, choice = np.ascontiguousarray(u.T)
        return explore, choice


class RunDraws:
    """One run's uniforms exactly as Draws gives them to that run (the same blocks, the same
    state to go on from), as plain floats: an agent deciding alone pays no array indexing,
    which would cost more than its decision (tested equal to Draws)."""

    def __init__(self, generator: np.random.Generator, block: int = DRAWS_PER_BLOCK,
                 taken: int = 0):
        """`taken`: pairs of the first block used up already (Draws' `taken` of one run)."""
        self.generator, self.block = generator, block
        self._draw()
        self.next = taken

    def _draw(self) -> None:
        self.drawn_from = state_of(self.generator)
        self.pairs = self.generator.random((self.block, 2)).tolist()
        self.next = 0

    def state(self) -> dict:
        """The stream as Draws.states gives a run's: {"policy", "taken"}."""
        return {"policy": self.drawn_from, "taken": self.next}

    def take(self) -> list[float]:
        """The next pair [u_explore, u_choice]."""
        pair = self.pairs[self.next]
        self.next += 1
        if self.next == self.block:
            self._draw()
        return pair
