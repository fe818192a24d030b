"""The collector's pause during a CLI run's start-up, and the exit without teardown
(mlrl_cli.heap)."""
import gc
import subprocess
import sys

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


EXIT = """
import atexit, sys, threading, time
from mlrl_cli import heap
atexit.register(lambda: print("handler ran", flush=False))
def late():
    time.sleep(0.3)
    print("thread done")
threading.Thread(target=late).start()   # not a daemon: joined before the exit
print("x" * 200_000)                    # more than a pipe's buffer, still buffered at exit
heap.exit_now(CODE)
"""


@pytest.mark.parametrize("code, expected", [(None, 0), (0, 0), (2, 2), ("a message", 1)])
def test_exit_now_keeps_the_code_the_threads_the_handlers_and_the_output(code, expected):
    res = subprocess.run([sys.executable, "-c", EXIT.replace("CODE", repr(code))],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == expected
    assert res.stdout.splitlines() == ["x" * 200_000, "thread done", "handler ran"]
    assert res.stderr == ("a message\n" if expected == 1 else "")


def test_the_mlrl_entry_point_exits_with_the_commands_code():
    """main() is the console script: its exit is heap.exit_now with the app's code."""
    run = lambda *args: subprocess.run(  # noqa: E731
        [sys.executable, "-c", "import sys; from mlrl_cli.cli import main; "
         "sys.argv = ['mlrl', *sys.argv[1:]]; main()", *args],
        capture_output=True, text=True, timeout=120)
    ok, bad = run("--help"), run("train", "no-such.yaml")
    assert ok.returncode == 0 and "train" in ok.stdout
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "no-such.yaml" in bad.stderr


def test_exit_now_shuts_down_an_executor_left_open_as_the_interpreter_would():
    """concurrent.futures joins its idle workers through threading's exit callbacks: without
    them, joining the (non-daemon) worker threads would wait forever."""
    code = ("import concurrent.futures as cf; from mlrl_cli import heap; "
            "pool = cf.ThreadPoolExecutor(2); print(pool.submit(sum, [1, 2]).result()); "
            "heap.exit_now(0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and res.stdout == "3\n"
