"""Eligibility traces (issue 35): Sarsa(lambda) and Watkins's Q(lambda), replacing and
accumulating, on every layer, against a step-by-step reference written here; the compiled rule
in every kind's loop equal to the numpy one; the cut of small traces; lambda = 0 unwritten."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mlrl_cli.config import SweepConfig, load_experiment
from mlrl_cli.core import kernels
from mlrl_cli.core.learner import MLRL
from mlrl_cli.core.single import SingleMLRL
from mlrl_cli.core.spec import TDLearnerConfig
from mlrl_cli.errors import ConfigError
from mlrl_cli.experiments.sweep import load_sweep
from mlrl_cli.schema import validate
from mlrl_cli.tasks.capture.config import CaptureTask
from mlrl_cli.tasks.capture.run import run_capture
from mlrl_cli.tasks.gymnasium.run import run_episodes
from tests.test_cli_train import ROOT

N_STATES, GOAL = 6, 5     # the chain: s = 0 ... 5, action 1 right, 0 left; r = 1 at s = 5
BIAS, GAMMA, LAMBDA, W2 = 0.007, 0.9, 0.8, 0.5
ALPHA1, ALPHA2 = 0.2, 0.1


def chain_config(target, traces, epsilon=0.3, threshold=1e-4) -> TDLearnerConfig:
    """Two layers: the state alone, and the state with the step's parity (a second table
    reading another component), weight 0.5."""
    return TDLearnerConfig(kind="td", target=target, traces=traces, trace_decay=LAMBDA,
                           trace_threshold=threshold, epsilon=epsilon, gamma=GAMMA, bias=BIAS,
                           layers=[{"inputs": {"s": N_STATES}, "step_size": ALPHA1},
                                   {"inputs": {"s": N_STATES, "odd": 2}, "step_size": ALPHA2,
                                    "weight": W2}])


def chain_step(s, a):
    s2 = min(s + 1, GOAL) if a == 1 else max(s - 1, 0)
    return s2, (1.0 if s2 == GOAL else 0.0), s2 == GOAL


class Reference:
    """Sarsa(lambda) / Watkins's Q(lambda) with two tabular layers, one TD error for both,
    written from Sutton & Barto (2nd ed., 12.7 and 12.10) and the paper's eq. 12-13 alone:
    dense tables and traces, e <- gamma lambda e after each update (0 after a non-greedy a'
    for Q-learning), traces at or below the threshold cut, 0 at an episode's start."""

    def __init__(self, target, traces, epsilon, threshold):
        self.target, self.traces, self.epsilon, self.threshold = target, traces, epsilon, \
            threshold
        self.q1, self.q2 = np.zeros((N_STATES, 2)), np.zeros((N_STATES, 2, 2))
        self.e1, self.e2 = np.zeros_like(self.q1), np.zeros_like(self.q2)
        self.n1, self.n2 = np.zeros(self.q1.shape, int), np.zeros(self.q2.shape, int)

    def values(self, s, odd):
        return [BIAS + 1.0 * self.q1[s, a] + W2 * self.q2[s, odd, a] for a in range(2)]

    def choose(self, s, odd, u):
        qv = self.values(s, odd)
        if u[0] < self.epsilon:
            return math.floor(u[1] * 2)
        tied = [a for a in range(2) if qv[a] == max(qv)]
        return tied[math.floor(u[1] * len(tied))]

    def begin(self):
        self.e1[...] = 0.0
        self.e2[...] = 0.0

    def learn(self, s, odd, a, r, s2, odd2, terminal, u):
        q_now = self.values(s, odd)[a]
        qv2 = self.values(s2, odd2)
        if self.target == "sarsa":
            a2 = self.choose(s2, odd2, u)
            bootstrap = qv2[a2]
        else:
            bootstrap = max(qv2)
        delta = (r if terminal else r + GAMMA * bootstrap) - q_now
        for e, index in ((self.e1, (s, a)), (self.e2, (s, odd, a))):
            e[index] = e[index] + 1.0 if self.traces == "accumulating" else 1.0
        for q, e, n, alpha in ((self.q1, self.e1, self.n1, ALPHA1),
                               (self.q2, self.e2, self.n2, ALPHA2)):
            traced = e > 0
            q[traced] += alpha * delta * e[traced]
            n[traced] += 1
        keep = True
        if self.target == "q_learning":
            a2 = self.choose(s2, odd2, u)
            qv_after = self.values(s2, odd2)
            keep = qv_after[a2] == max(qv_after)
        for e in (self.e1, self.e2):
            e *= GAMMA * LAMBDA if keep else 0.0
            e[e <= self.threshold] = 0.0
        return a2

    def tables(self):
        """The two layers in the learners' layout: q[cell, action], layer 1 first."""
        return (np.concatenate([self.q1, self.q2.reshape(-1, 2)]),
                np.concatenate([self.n1, self.n2.reshape(-1, 2)]))


def run_chain(learner, steps, seed, limit=12):
    """`steps` steps on the chain (episodes of at most `limit` steps, then truncated), the
    learner one of: Reference, SingleMLRL, MLRL (one run). Returns its tables."""
    rng = np.random.default_rng(seed)

    def cells(s, odd):
        if isinstance(learner, SingleMLRL):
            return learner.cells({"s": s, "odd": odd})
        if isinstance(learner, MLRL):
            return learner.cells({("s", N_STATES): np.array([s]), ("odd", 2): np.array([odd])})
        return (s, odd)

    def begin(c, u):
        if isinstance(learner, SingleMLRL):
            return learner.choose(c, *u)
        if isinstance(learner, MLRL):
            learner.begin(np.ones(1, bool))
            return int(learner.select(learner.q_values(c), *(np.array([x]) for x in u))[0])
        learner.begin()
        return learner.choose(*c, u)

    def learn(c, a, r, c2, terminal, u):
        if isinstance(learner, SingleMLRL):
            return learner.learn(c, a, r, c2, GAMMA, terminal, u)
        if isinstance(learner, MLRL):
            return int(learner.learn(c, np.array([a]), np.array([r]), c2, GAMMA,
                                     np.array([terminal]), tuple(np.array([x]) for x in u),
                                     np.ones(1, bool))[0])
        return learner.learn(*c, a, r, *c2, terminal, u)

    s, t = 0, 0
    c = cells(s, 0)
    a = begin(c, rng.random(2))
    for _ in range(steps):
        s2, r, terminal = chain_step(s, a)
        t += 1
        c2 = cells(s2, t % 2)
        a = learn(c, a, r, c2, terminal, rng.random(2))
        s, c = s2, c2
        if terminal or t == limit:
            s, t = 0, 0
            c = cells(s, 0)
            a = begin(c, rng.random(2))
    if isinstance(learner, Reference):
        return learner.tables()
    q, n = learner.q, learner.updates
    return (q[0], n[0]) if isinstance(learner, MLRL) else (q, n)


CASES = [(target, traces) for target in ("sarsa", "q_learning")
         for traces in ("replacing", "accumulating")]


@pytest.mark.parametrize("target,traces", CASES)
def test_the_learners_equal_a_step_by_step_reference(target, traces):
    """400 steps (about 40 episodes, epsilon 0.3: Watkins's cuts happen), two layers: the
    compiled rule (SingleMLRL) and the numpy one (MLRL) hold the reference's tables and
    counts, bit for bit (each written in the same floating-point order)."""
    cfg = chain_config(target, traces)
    want_q, want_n = run_chain(Reference(target, traces, cfg.epsilon, cfg.trace_threshold),
                               400, seed=3)
    assert (want_q != 0).sum() > 10      # it learned beyond the goal's neighbour
    for learner in (SingleMLRL.from_config(cfg, 2), MLRL.from_config(cfg, 1, 2)):
        q, n = run_chain(learner, 400, seed=3)
        np.testing.assert_array_equal(q, want_q)
        np.testing.assert_array_equal(n, want_n)


def test_traces_do_what_one_step_learning_does_not():
    """The reference is not the one-step rule: after one episode walking right to the goal,
    Sarsa(0.8) has credited the goal's reward to every state before the goal's neighbour
    (layer 1's Q(s, right) above the one-step learner's, which moved them only by the bias's
    small errors)."""
    cfg = chain_config("sarsa", "replacing")
    traced = SingleMLRL.from_config(cfg, 2)
    one_step = SingleMLRL.from_config(cfg.model_copy(update={"trace_decay": 0.0}), 2)
    for learner in (traced, one_step):
        c = learner.cells({"s": 0, "odd": 0})
        a = learner.choose(c, 0.0, 0.99)            # explore: right
        for s in range(GOAL):
            s2, r, terminal = chain_step(s, a)
            c2 = learner.cells({"s": s2, "odd": 0})
            a = learner.learn(c, a, r, c2, GAMMA, terminal, (0.0, 0.99))
            c = c2
    assert (traced.q[:GOAL - 1, 1] > one_step.q[:GOAL - 1, 1] + 1e-3).all()
    assert np.abs(one_step.q[:GOAL - 1]).max() < 1e-3


def test_the_cut_changes_the_tables_by_the_thresholds_effect_alone():
    """epsilon = 1 (the actions do not depend on Q: the same trajectory with and without the
    cut), 2,000 steps in episodes of up to 200 (a random walk's, long enough for traces to
    fall below it: 0.72^28 < 1e-4): threshold 1e-4 against none. A cut trace would have moved its value by
    at most alpha |delta| threshold / (1 - gamma lambda) over the rest of its episode; the
    bound is that times the traces cut (<= the cells marked: 2 a step) at the largest
    |delta| (<= 1 + 2 max |Q|), doubled for the deltas' own changes (second order)."""
    steps = 2000
    cut, exact = (run_chain(SingleMLRL.from_config(
        chain_config("sarsa", "accumulating", 1.0, threshold), 2), steps, 7, limit=200)
        for threshold in (1e-4, 0.0))
    diff = np.abs(cut[0] - exact[0]).max()
    delta_max = 1 + 2 * np.abs(exact[0]).max() * (1 + W2) + BIAS
    bound = 2 * steps * 2 * ALPHA1 * delta_max * 1e-4 / (1 - GAMMA * LAMBDA)
    assert 0 < diff <= bound, (diff, bound)


def test_a_step_costs_the_cells_traced_not_the_table():
    """gamma lambda = 0.72: a trace is cut after n steps, 0.72^n <= 1e-4, n = 29; the list
    holds at most 29 marks of 2 cells (2 tables), however large the table (here 2 x 202)."""
    big = TDLearnerConfig(kind="td", trace_decay=LAMBDA, epsilon=1.0, gamma=GAMMA,
                          layers=[{"inputs": {"s": 101}}, {"inputs": {"s": 101}}])
    learner = SingleMLRL.from_config(big, 2)
    rng = np.random.default_rng(0)
    n = math.ceil(math.log(1e-4) / math.log(GAMMA * LAMBDA))
    most, s = 0, 50
    c = learner.cells({"s": s})
    a = learner.choose(c, *rng.random(2))
    for _ in range(3000):
        s = min(max(s + (1 if a else -1), 0), 100)
        c2 = learner.cells({"s": s})
        a = learner.learn(c, a, 0.0, c2, GAMMA, False, tuple(rng.random(2)))
        c = c2
        most = max(most, int(learner._traces.count[0]))
    assert 2 * 5 < most <= 2 * n       # a random walk revisits cells: fewer than 2n traced


@pytest.mark.parametrize("target", ["sarsa", "q_learning"])
def test_the_gymnasium_runner_with_traces_gives_the_numpy_references_bytes(target):
    cfg = load_experiment(ROOT / "configs/gym/cliffwalking.yaml",
                          ["task.max_episode_steps=40", f"learners.mlrl.target={target}",
                           "learners.mlrl.trace_decay=0.9"])
    a, b = (run_episodes(cfg.task, cfg.learners["mlrl"], [0, 1, 5], 15, engine=engine)
            for engine in ("numpy", "numba"))
    for x, y in ((a.q, b.q), (a.agent.updates, b.agent.updates), (a.steps, b.steps)):
        np.testing.assert_array_equal(x, y)
    plain = run_episodes(cfg.task, cfg.learners["mlrl"].model_copy(update={"trace_decay": 0.0}),
                         [0, 1, 5], 15)
    assert not np.array_equal(plain.q, b.q)


def test_the_capture_loop_with_traces_gives_the_numpy_references_bytes():
    cfg = TDLearnerConfig(kind="td", target="q_learning", trace_decay=0.9, epsilon=0.2,
                          layers=[{"inputs": {"x": 4, "y": 20}},
                                  {"inputs": {"x": 4, "y": 20, "ydot": 2}}])
    task = CaptureTask(steps_per_trial=12)
    a, b = (run_capture(task, cfg, [0, 3], 30, [], engine) for engine in ("numpy", "numba"))
    for x, y in ((a.q, b.q), (a.agent.updates, b.agent.updates), (a.success, b.success)):
        np.testing.assert_array_equal(x, y)
    assert (b.agent.updates > 1).sum() > (run_capture(
        task, cfg.model_copy(update={"trace_decay": 0.0}), [0, 3], 30, [], "numba").agent.updates
        > 1).sum()


def test_no_traces_dump_as_before_and_bad_values_are_one_line():
    plain = TDLearnerConfig(kind="td", layers=[{"inputs": {"s": 2}}])
    assert not {"trace_decay", "traces", "trace_threshold"} & set(plain.model_dump())
    traced = plain.model_copy(update={"trace_decay": 0.9, "traces": "accumulating"})
    assert traced.model_dump()["trace_decay"] == 0.9
    assert isinstance(kernels.trace_rule_of(plain), kernels.NoTraceRule)
    for field, value in (("trace_decay", 1.5), ("traces", "dutch"), ("trace_threshold", -1)):
        with pytest.raises(ConfigError) as err:
            validate(TDLearnerConfig, {"kind": "td", "layers": [{"inputs": {"s": 2}}],
                                       field: value}, "here.yaml")
        assert field in str(err.value) and "\n" not in str(err.value)


def test_a_learners_trace_decay_is_swept_by_the_grid():
    """The mountain car sweep (Fig. 12.10's): lambda x alpha, a learner's fields, 15 points;
    a grid key replacing a whole learner or the learners stays refused."""
    _, _, points = load_sweep(ROOT / "configs/gym/mountaincar-traces-sweep.yaml", [])
    got = {(p.config.learners["sarsa_lambda"].trace_decay,
            p.config.learners["sarsa_lambda"].layers[0].step_size) for p in points}
    assert got == {(lam, a) for lam in (0.0, 0.9, 0.95) for a in (0.2, 0.4, 0.6, 0.8, 1.0)}
    for key in ("learners", "learners.sarsa_lambda"):
        with pytest.raises(ConfigError, match="their own sweep fields"):
            validate(SweepConfig, {"name": "s", "base": "b.yaml", "grid": {key: [1]}}, "s.yaml")


def test_the_sweeps_figure_draws_the_early_steps_against_alpha_a_line_per_lambda(tmp_path):
    """Fig. 12.10's form on a 2 x 2 sweep of the mountain car (1 seed, 1 episode of at most 20
    steps, every one cut at 20): a line per lambda over both step sizes, at 20 steps."""
    from mlrl_cli.analysis.load import load_results
    from mlrl_cli.tasks.gymnasium.figures import steps_against_swept
    from tests.test_cli_train import mlrl

    sweep = tmp_path / "s.yaml"
    sweep.write_text(f"name: s\nbase: {ROOT / 'configs/gym/mountaincar-traces.yaml'}\n"
                     "grid:\n  learners.sarsa_lambda.trace_decay: [0.0, 0.9]\n"
                     "  learners.sarsa_lambda.layers.0.step_size: [0.5, 1.0]\n")
    out = tmp_path / "out"
    done = mlrl("sweep", sweep, "--out", out, "--set", "seeds=1", "--set", "trials=1",
                "--set", "task.max_episode_steps=20", "--set", "summary_window=1",
                "--workers", "1")
    assert done.returncode == 0, done.stderr
    drawn = steps_against_swept(load_results(out), tmp_path / "fig")
    assert drawn.paths and drawn.paths[0].exists()
    assert sorted(drawn.lines) == ["sarsa_lambda, trace_decay 0.0", "sarsa_lambda, trace_decay 0.9"]
    for x, m in drawn.lines.values():
        np.testing.assert_array_equal(x, [0.5, 1.0])
        np.testing.assert_array_equal(m, [20.0, 20.0])


def test_a_continued_run_with_traces_equals_a_straight_one():
    """A trial boundary holds no traces: 6 episodes then 6 more from the saved agent (its
    tables and streams) are the 12 episodes of one run, bit for bit."""
    cfg = load_experiment(ROOT / "configs/gym/cliffwalking.yaml",
                          ["task.max_episode_steps=40", "learners.mlrl.trace_decay=0.9",
                           "learners.mlrl.traces=accumulating"])
    learner, seeds = cfg.learners["mlrl"], [0, 4]
    straight = run_episodes(cfg.task, learner, seeds, 12)
    half = run_episodes(cfg.task, learner, seeds, 6)
    rest = run_episodes(cfg.task, learner, seeds, 12, start=half.agent)
    np.testing.assert_array_equal(rest.q, straight.q)
    np.testing.assert_array_equal(rest.steps, straight.steps[:, 6:])


def test_the_guiding_task_learns_with_traces_per_second():
    """The guiding task's learner with traces (SingleMLRL, gamma ** dt a primitive), two trials
    of the smoke config: without traces each decision moves one value a table; with them more
    (a trace decays by (gamma ** dt) lambda, far above the cut after a primitive's seconds)."""
    from mlrl_cli.core.learner import layers_from_config, tables
    from mlrl_cli.tasks.guiding.run import run_guiding

    cfg = load_experiment(ROOT / "configs/guiding/smoke.yaml", [])
    learner = next(ln for ln in cfg.learners.values() if isinstance(ln, TDLearnerConfig))
    n_tables = len(tables(layers_from_config(learner)))
    for lam in (0.0, 0.9):
        run = run_guiding(cfg.task, learner.model_copy(update={"trace_decay": lam}), [0], 2)
        per_decision = run.agent.updates.sum() / (n_tables * run.steps.sum())
        assert per_decision == 1.0 if lam == 0 else per_decision > 1.5, (lam, per_decision)


def test_the_memory_check_counts_the_traces_lists(monkeypatch):
    """A plan that fits without traces but not with them is refused before anything is
    written: the traced cells' lists (core.kernels.trace_arrays) are counted with the tables."""
    from mlrl_cli.experiments import plan
    from mlrl_cli.experiments.runner import Point, plan_units
    smoke = ROOT / "configs/capture/smoke.yaml"
    plain = plan_units([Point(load_experiment(smoke, []))])
    traced = plan_units([Point(load_experiment(smoke, [f"learners.{u.learner}.trace_decay=0.9"
                                                        for u in plain[:1]]))])
    unit, traced_unit = plain[0], traced[0]
    assert traced_unit.learner == unit.learner
    arrays = kernels.trace_arrays(kernels.trace_rule_of(traced_unit.point.config.learners[
        unit.learner]), len(unit.seeds), 1, 1)
    per_cell = sum(a.nbytes for a in arrays[:3]) // len(unit.seeds)
    assert per_cell == plan.BYTES_PER_TRACE       # one cell, one action: what the plan counts
    need, traced_need = plan.unit_memory(unit), plan.unit_memory(traced_unit)
    assert traced_need > need
    monkeypatch.setattr(plan, "machine_memory", lambda: (need + traced_need) // 2)
    plan.check_memory([unit], 1)
    with pytest.raises(ConfigError, match="needs at least"):
        plan.check_memory([traced_unit], 1)
