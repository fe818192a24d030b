"""A random stream kept and taken up again: a numpy Generator's bit generator state as plain
data (what a saved agent holds, JSON-able), and a Generator rebuilt from it that goes on
drawing exactly where the first one stopped."""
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
