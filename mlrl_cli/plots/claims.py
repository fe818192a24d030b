"""The paper's claims about the capture task, each decided by code from the results' numbers.

A verdict is one of: supported, not supported (the data cannot tell the difference from zero),
contradicted (the data shows the opposite), not testable (what the claim needs is missing).
Every decision rests on a bootstrap interval over seeds (stats.BOOTSTRAP): a difference is
"shown" when its interval excludes 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mlrl_cli.plots import stats as st
from mlrl_cli.plots.figures import display_name
from mlrl_cli.plots.load import Point, Results
from mlrl_cli.plots.summary import fmt_ci, late_rates_at, regions_of, summary_window

SUPPORTED, NOT_SUPPORTED, CONTRADICTED, UNTESTABLE = (
    "supported", "not supported", "contradicted", "not testable")
# D_1 above this means the first layer picks the system's action in most ẏ bins: it dominates.
DOMINATES = 0.5
# A cell at D_1 = 1 in every seed cannot be told from a cell never updated (spec: D_1 = 1 there).
# When more than this fraction of a region's cells are so, a claim about the region is not
# testable on these results (choice).
UNTOUCHED_MAX = 0.5


@dataclass
class Verdict:
    claim: str
    verdict: str
    evidence: str


def _sign(lo: float, hi: float) -> int:
    """+1 if the interval lies above 0, -1 if below, 0 if it holds 0 (or is undefined)."""
    return st.interval_sign(lo, hi)


def _judge(lo: float, hi: float) -> str:
    """The verdict on a claim that needs the interval [lo, hi] of a difference above 0."""
    return {1: SUPPORTED, 0: NOT_SUPPORTED, -1: CONTRADICTED}[_sign(lo, hi)]


def _e(samples, statistic=st.mean):
    return st.estimate(samples, statistic)


def higher_rate(res: Results, point: Point, a: str, b: str, measure: str, claim: str) -> Verdict:
    """Is learner a's `measure` ('last': the late capture rate; 'auc': the area under the
    learning curve) higher than learner b's? Decided on the difference of the means."""
    runs = res.success[point]
    if a not in runs or b not in runs:
        missing = a if a not in runs else b
        return Verdict(claim, UNTESTABLE, f"no learner {missing} in {res.folder}")
    window = summary_window(res)
    per_seed = {n: (st.window_rate(runs[n], window, "last") if measure == "last"
                    else st.area_under_curve(runs[n])) for n in (a, b)}
    what = f"last {window:,} trials" if measure == "last" else "AUC (mean over all trials)"
    ea, eb = _e((per_seed[a],)), _e((per_seed[b],))
    d = _e((per_seed[a], per_seed[b]), st.mean_difference)
    p = _e((per_seed[a], per_seed[b]), st.probability_of_improvement)
    A, B = display_name(a), display_name(b)
    verdict = _judge(d[1], d[2])
    evidence = (f"{what}: {A} {fmt_ci(*ea)} vs {B} {fmt_ci(*eb)}; difference {fmt_ci(*d)}; "
                f"P({A} > {B}) = {fmt_ci(*p, 2)}")
    return Verdict(claim, verdict, evidence)


def bounded_by(res: Results, point: Point, learner: str, reference: str, claim: str) -> Verdict:
    """Does `learner`'s late capture rate stay at or below the reference's rate? Contradicted
    only if it is shown above; otherwise supported, with how close it comes."""
    runs = res.success[point]
    if learner not in runs or reference not in runs:
        missing = learner if learner not in runs else reference
        return Verdict(claim, UNTESTABLE, f"no learner {missing} in {res.folder}")
    window = summary_window(res)
    late = st.window_rate(runs[learner], window, "last")
    ref = st.area_under_curve(runs[reference])
    d = _e((late, ref), st.mean_difference)
    x, curve, _ = st.learning_curve(runs[learner], window)
    L, R = display_name(learner), display_name(reference)
    verdict = CONTRADICTED if _sign(d[1], d[2]) > 0 else SUPPORTED
    evidence = (f"{L} last {window:,} trials {fmt_ci(*_e((late,)))} vs {R} {fmt_ci(*_e((ref,)))}"
                f" (all trials); difference {fmt_ci(*d)}; the highest point of {L}'s "
                f"{window:,}-trial mean curve is {curve.max():.3f} (after "
                f"{int(x[curve.argmax()]):,} trials), {curve.max() / ref.mean():.0%} of {R}")
    if verdict == SUPPORTED and d[2] < 0:
        evidence += f"; {L} is shown below {R}: the bound holds but is not reached"
    return Verdict(claim, verdict, evidence)


def _region_per_seed(res: Results, point: Point, learner: str, snap: int) -> dict[str, np.ndarray]:
    d1 = res.dominance[point][learner].d1[snap]
    return {name: st.region_mean(d1, mask) for name, mask in regions_of(res, point, learner).items()}


def untouched_fraction(d1: np.ndarray, mask: np.ndarray) -> float:
    """The fraction of the mask's cells at D_1 = 1 in every seed (d1: [seed, n_x, n_y])."""
    cells = d1[:, mask]
    return float(np.mean(np.all(cells == 1.0, axis=0))) if cells.size else float("nan")


def dominance_claims(res: Results, point: Point, learner: str | None) -> list[Verdict]:
    """Fig. 7 and section 5.1: the first layer dominates early; late it gives way near the
    robot and at the edges of sight, and keeps the middle of the sight."""
    claims = ["Early in learning the first layer dominates (D₁ > 0.5 over the half disc)",
              "The first layer's dominance falls from the early to the late snapshot",
              "Late, the first layer gives way near the robot (D₁ near the robot < middle)",
              "Late, the first layer gives way at the edges of sight (D₁ at the edges < middle)",
              "Step by step: near the robot, D₁ falls from the early to the late snapshot (5.1)"]
    if learner is None or learner not in res.dominance.get(point, {}):
        why = res.dominance_note or "no multi-layer learner's dominance in the results"
        return [Verdict(c, UNTESTABLE, why) for c in claims]
    dom = res.dominance[point][learner]
    early, late = dom.snapshots[0], dom.snapshots[-1]
    if early == late:
        return [Verdict(c, UNTESTABLE, "only one dominance snapshot") for c in claims]
    e, l = _region_per_seed(res, point, learner, early), _region_per_seed(res, point, learner, late)
    masks = regions_of(res, point, learner)
    out = []
    sight = _e((e["sight"][np.isfinite(e["sight"])],))
    out.append(Verdict(claims[0], _judge(sight[1] - DOMINATES, sight[2] - DOMINATES),
                       f"mean D₁ over the half disc after {early:,} trials: {fmt_ci(*sight)}; "
                       f"{untouched_fraction(dom.d1[early], masks['sight']):.0%} of its cells "
                       "are at D₁ = 1 in every seed (as a cell never updated would be)"))

    def paired(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
        ok = np.isfinite(a) & np.isfinite(b)
        return _e((a[ok] - b[ok],))

    fall = paired(e["sight"], l["sight"])
    out.append(Verdict(claims[1], _judge(fall[1], fall[2]),
        f"half disc: {fmt_ci(*_e((e['sight'],)))} after {early:,} trials, "
        f"{fmt_ci(*_e((l['sight'],)))} after {late:,}; early − late per seed {fmt_ci(*fall)}"))
    for claim, region in ((claims[2], "near robot"), (claims[3], "edge of sight")):
        d = paired(l["middle"], l[region])
        untouched = untouched_fraction(dom.d1[late], masks[region])
        verdict = _judge(d[1], d[2])
        if not untouched <= UNTOUCHED_MAX:
            verdict = UNTESTABLE
        out.append(Verdict(claim, verdict,
            f"after {late:,} trials: {region} {fmt_ci(*_e((l[region],)))}, middle "
            f"{fmt_ci(*_e((l['middle'],)))}; middle − {region} per seed {fmt_ci(*d)} "
            f"(after {early:,}: {region} {fmt_ci(*_e((e[region],)))}, middle "
            f"{fmt_ci(*_e((e['middle'],)))}); {untouched:.0%} of the {region} cells are at "
            f"D₁ = 1 in every seed" + (f", more than {UNTOUCHED_MAX:.0%}: they may never have "
                                       "been updated, so the region cannot be judged"
                                       if verdict == UNTESTABLE else "")))
    step = paired(e["near robot"], l["near robot"])
    out.append(Verdict(claims[4], _judge(step[1], step[2]),
                       f"near robot: {fmt_ci(*_e((e['near robot'],)))} after {early:,} trials, "
                       f"{fmt_ci(*_e((l['near robot'],)))} after {late:,}; early − late per seed "
                       f"{fmt_ci(*step)}"))
    return out


def capture_claims(res: Results, point: Point, mlrl: str | None) -> list[Verdict]:
    """Section 4.1's claims on one experiment (one sweep point)."""
    out = []
    m = mlrl or "mlrl"
    for other in ("sarsa1", "sarsa2"):
        O = display_name(other)
        out.append(higher_rate(res, point, m, other, "last",
                               f"MLRL reaches a higher capture rate than {O} (Figs. 5, 6)"))
        out.append(higher_rate(res, point, m, other, "auc",
                               f"MLRL learns faster than {O} (abstract; area under the curve)"))
    out.append(bounded_by(res, point, "sarsa1", "reference1",
                          "SARSA1 is bounded by Reference 1 (4.1: the best on (x, y) alone)"))
    out.append(higher_rate(res, point, m, "reference1", "last",
                           "MLRL exceeds Reference 1, so it uses ẏ (4.1, implied by Fig. 5)"))
    return out


def difficulty_claim(res: Results, dotted: str = "task.agent_var") -> list[Verdict]:
    """3.1: 'This capturing task is easy when σ² is small, but is difficult when σ² is large':
    per learner, the late capture rate must fall from the smallest σ² to the largest, and not be
    shown to rise between any two neighbouring values of σ² on the way."""
    if dotted not in res.swept:
        return [Verdict("The task gets harder as σ² grows (3.1)", UNTESTABLE,
                        f"{dotted} is not swept in {res.folder}")]
    values = sorted({p[res.swept.index(dotted)] for p in res.success})
    window = summary_window(res)
    out = []
    for name in res.learner_names():
        late = {v: r for v in values if len(r := late_rates_at(res, dotted, v, name, window))}
        claim = f"{display_name(name)}: the task gets harder as σ² grows (3.1)"
        if len(late) < 2:
            out.append(Verdict(claim, UNTESTABLE, "fewer than two values of σ²"))
            continue
        vs = list(late)
        d = _e((late[vs[0]], late[vs[-1]]), st.mean_difference)
        verdict = _judge(d[1], d[2])
        rises = []
        for a, b in zip(vs, vs[1:]):
            up = _e((late[b], late[a]), st.mean_difference)
            if _sign(up[1], up[2]) > 0:
                rises.append(f"it rises from σ² = {a:g} to {b:g} by {fmt_ci(*up)}")
        if rises and verdict == SUPPORTED:
            verdict = NOT_SUPPORTED
        means = ", ".join(f"{v:g}: {late[v].mean():.3f}" for v in vs)
        out.append(Verdict(claim, verdict,
                           f"last {window:,} trials, σ² = {vs[0]:g} minus σ² = {vs[-1]:g}: "
                           f"{fmt_ci(*d)}; by σ²: {means}" + "".join(f"; {r}" for r in rises)))
    return out


def observations(res: Results, point: Point) -> list[str]:
    """Plain statements of what the numbers show beside the claims: how far each learner is from
    the references at the end, and whether it was still improving then."""
    runs = res.success[point]
    window = summary_window(res)
    refs = [r for r in res.references() if r in runs]
    level = {r: float(runs[r].mean()) for r in refs}
    out = []
    for name in (n for n in res.learner_names() if n in runs and n not in refs):
        scores = runs[name]
        late = st.window_rate(scores, window, "last")
        parts = [f"{display_name(name)} ends at {late.mean():.3f} over the last {window:,} trials"]
        parts += [f"{late.mean() / level[r]:.0%} of {display_name(r)}" for r in refs if level[r] > 0]
        text = ", ".join(parts)
        if scores.shape[1] >= 2 * window:
            before = scores[:, -2 * window:-window].mean(axis=1)
            d = _e((late - before,))
            trend = {1: "still rising", 0: "flat within noise", -1: "falling"}[_sign(d[1], d[2])]
            text += (f"; against the {window:,} trials before, its rate changed by {fmt_ci(*d)}: "
                     f"{trend}")
        out.append(f"- {text}.")
    return out


# A percentile bootstrap over a handful of seeds is too narrow when successes are rare: below
# this many successes in the compared trials of the two learners together, a comparison of
# success rates is not testable (choice: e.g. 10 successes in 10 seeds x 50 trials each side).
MIN_SUCCESSES = 10
GUIDING_CLAIM = "MLRL's success rate tends to be higher than SARSA1's and SARSA2's (4.2, Fig. 8)"
GUIDING_MEASURES = ("last", "auc")


def guiding_measure(res: Results, measure: str) -> str:
    return f"last {summary_window(res):,} trials" if measure == "last" else "all trials (AUC)"


def guiding_claims(res: Results, mlrl: str | None) -> dict[tuple[str, str], Verdict]:
    """4.2: 'The success rate of the proposed system tended to be higher than those of the other
    systems (Fig. 8)', checked against SARSA1 and SARSA2 on the late window and on the area under
    the curve -> {(other, measure): verdict}. The rule is the capture claims' (higher_rate),
    except that too few successes (MIN_SUCCESSES) make a comparison not testable."""
    runs = res.success[()]
    m = mlrl or "mlrl"
    window = summary_window(res)
    out = {}
    for other in ("sarsa1", "sarsa2"):
        for measure in GUIDING_MEASURES:
            claim = (f"MLRL's success rate is higher than {display_name(other)}'s, "
                     f"{guiding_measure(res, measure)} (4.2, Fig. 8)")
            v = higher_rate(res, (), m, other, measure, claim)
            if v.verdict != UNTESTABLE:
                part = {n: runs[n][:, -window:] if measure == "last" else runs[n]
                        for n in (m, other)}
                counts = {n: int(a.sum()) for n, a in part.items()}
                told = (f"successes: {display_name(m)} {counts[m]:,} of {part[m].size:,} trials, "
                        f"{display_name(other)} {counts[other]:,} of {part[other].size:,}")
                if sum(counts.values()) < MIN_SUCCESSES:
                    v = Verdict(claim, UNTESTABLE,
                                f"{told}: fewer than {MIN_SUCCESSES} together, too few to tell; "
                                + v.evidence)
                else:
                    v = Verdict(claim, v.verdict, f"{v.evidence}; {told}")
            out[(other, measure)] = v
    return out
