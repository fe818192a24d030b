"""The collector's pause during a CLI run's start-up (mlrl_cli.heap)."""
import gc

import pytest

from mlrl_cli import heap


@pytest.fixture
def collector():
    """The collector as the test found it, restored whatever the test did."""
    was_on = gc.isenabled()
    yield
    heap._paused = False
    gc.unfreeze()
    (gc.enable if was_on else gc.disable)()


def test_resume_freezes_what_the_pause_built_and_turns_the_collector_back_on(collector):
    gc.enable()
    frozen = gc.get_freeze_count()
    heap.pause()
    assert not gc.isenabled()
    built = [[i] for i in range(1000)]  # long-lived containers made during start-up
    heap.resume()
    assert gc.isenabled()
    assert gc.get_freeze_count() >= frozen + len(built)
    heap.resume()  # a second resume changes nothing
    assert gc.isenabled()


def test_without_a_pause_resume_leaves_a_callers_collector_alone(collector):
    frozen = gc.get_freeze_count()
    gc.disable()  # a caller's own choice: not ours to undo, nothing to freeze
    heap.resume()
    assert not gc.isenabled() and gc.get_freeze_count() == frozen
    gc.enable()
    heap.resume()
    assert gc.isenabled() and gc.get_freeze_count() == frozen


def test_start_up_never_leaves_the_collector_off(collector):
    gc.enable()
    with pytest.raises(ValueError):
        with heap.start_up():
            assert not gc.isenabled()
            raise ValueError("a bad config, before any unit ran")
    assert gc.isenabled()
