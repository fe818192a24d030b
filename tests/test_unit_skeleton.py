"""tasks/unit.py's run_loops, the one skeleton every kind runs its units on: each unit's next
piece in turn (the capture task's learners step through each shared block of draws together),
each piece's trials to its unit's progress, then each unit's result."""
from __future__ import annotations

import pytest

from mlrl_cli.tasks.unit import UnitLoop, UnitRun, run_loops


class Loop(UnitLoop):
    def __init__(self, name, pieces, log, reported):
        self.name, self._pieces, self.log = name, pieces, log
        self.unit = UnitRun([0, 1], sum(pieces) // 2, on_trials=lambda n: reported.append(
            (name, n)))

    def pieces(self):
        for k, trials in enumerate(self._pieces):
            self.log.append((self.name, k))
            yield trials

    def result(self):
        return self.unit.result(None, None, None, {"name": self.name})


def test_units_step_through_their_pieces_in_turn_and_each_piece_is_reported():
    log, reported = [], []
    out = run_loops({"a": Loop("a", [4, 4, 2], log, reported),
                     "b": Loop("b", [6, 4], log, reported)})
    # lockstep: every unit's piece k before any unit's piece k + 1
    assert log == [("a", 0), ("b", 0), ("a", 1), ("b", 1), ("a", 2)]
    assert reported == [("a", 4), ("b", 6), ("a", 4), ("b", 4), ("a", 2)]
    assert {k: v.agent.meta["name"] for k, v in out.items()} == {"a": "a", "b": "b"}


def test_a_piece_of_no_trials_reports_nothing():
    log, reported = [], []
    run_loops({"a": Loop("a", [2, 0], log, reported)})
    assert log == [("a", 0), ("a", 1)] and reported == [("a", 2)]


def test_an_error_in_one_unit_closes_every_units_pieces_at_once():
    closed = []

    class Failing(Loop):
        def pieces(self):
            try:
                yield 2
                raise RuntimeError("env broke")
            finally:
                closed.append(self.name)

    class Held(Loop):
        def pieces(self):
            try:
                yield 2
                yield 2
            finally:
                closed.append(self.name)

    log, reported = [], []
    with pytest.raises(RuntimeError):
        try:
            run_loops({"held": Held("held", [2, 2], log, reported),
                       "failing": Failing("failing", [2, 2], log, reported)})
        finally:   # the error's traceback still holds run_loops' frame: no collection yet
            assert sorted(closed) == ["failing", "held"]
