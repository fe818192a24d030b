"""The paper's claims about the capture task, each decided by code from the results' numbers
(the verdicts and the comparison of two learners: mlrl_cli.plots.verdicts)."""
from __future__ import annotations

import numpy as np

from mlrl_cli.plots import stats as st
from mlrl_cli.plots.names import display_name
from mlrl_cli.plots.load import PointKey
from mlrl_cli.plots.tables import fmt_ci, late_rates_at, summary_window
from mlrl_cli.plots.verdicts import (CONTRADICTED, NOT_SUPPORTED, SUPPORTED, UNTESTABLE, Verdict,
                                     estimate, higher_rate, judge, sign)
from mlrl_cli.tasks.capture.dominance import (CaptureResults, region_curves, region_mean,
                                              regions_of)
# D_1 above this means the first layer picks the system's action in most ẏ bins: it dominates.
DOMINATES = 0.5
# A cell at D_1 = 1 in every seed cannot be told from a cell never updated (spec: D_1 = 1 there).
# When more than this fraction of a region's cells are so, a claim about the region is not
# testable on these results (choice).
UNTOUCHED_MAX = 0.5


def bounded_by(res: CaptureResults, point: PointKey, learner: str, reference: str,
               claim: str) -> Verdict:
    """Does `learner`'s late capture rate stay at or below the reference's rate? Contradicted
    only if it is shown above; otherwise supported, with how close it comes."""
    runs = res.runs[point]
    if learner not in runs or reference not in runs:
        missing = learner if learner not in runs else reference
        return Verdict(claim, UNTESTABLE, f"no learner {missing} in {res.folder}")
    window = summary_window(res)
    late, ref = runs[learner].last, runs[reference].mean
    d = estimate((late, ref), st.mean_difference)
    x, curve, _ = runs[learner].curve(window)
    L, R = display_name(learner), display_name(reference)
    verdict = CONTRADICTED if sign(d[1], d[2]) > 0 else SUPPORTED
    evidence = (f"{L} last {window:,} trials {fmt_ci(*estimate((late,)))} vs {R} "
                f"{fmt_ci(*estimate((ref,)))}"
                f" (all trials); difference {fmt_ci(*d)}; the highest point of {L}'s "
                f"{window:,}-trial mean curve is {curve.max():.3f} (after "
                f"{int(x[curve.argmax()]):,} trials), {curve.max() / ref.mean():.0%} of {R}")
    if verdict == SUPPORTED and d[2] < 0:
        evidence += f"; {L} is shown below {R}: the bound holds but is not reached"
    return Verdict(claim, verdict, evidence)


def _region_per_seed(res: CaptureResults, point: PointKey, learner: str,
                     snap: int) -> dict[str, np.ndarray]:
    d1 = res.dominance[point][learner].d1[snap]
    return {name: region_mean(d1, mask) for name, mask in regions_of(res, point, learner).items()}


def untouched_fraction(d1: np.ndarray, mask: np.ndarray, known: bool = False) -> float:
    """The fraction of the mask's cells never updated in any seed (d1: [seed, n_x, n_y], NaN
    where never updated, when the results tell: `known`); from results that do not tell, the
    cells at D_1 = 1 in every seed, as a cell never updated would be."""
    cells = d1[:, mask]
    if not cells.size:
        return float("nan")
    return float(np.mean(np.all(~np.isfinite(cells) if known else cells == 1.0, axis=0)))


def _finite(per_seed: np.ndarray) -> tuple[float, float, float]:
    """The mean over the seeds that have a value (a region may have no updated cell in some)."""
    x = per_seed[np.isfinite(per_seed)]
    return estimate((x,)) if len(x) else (np.nan,) * 3


def untouched_text(fraction: float, whose: str, known: bool) -> str:
    if known:
        return f"{fraction:.0%} of {whose} cells were never updated in any seed (left out)"
    return (f"{fraction:.0%} of {whose} cells are at D₁ = 1 in every seed (as a cell never "
            "updated would be; these results do not record which were)")


def dominance_claims(res: CaptureResults, point: PointKey, learner: str | None) -> list[Verdict]:
    """Fig. 7 and section 5.1: the first layer dominates early; late it gives way near the
    robot and at the edges of sight, and keeps the middle of the sight."""
    claims = ["Early in learning the first layer dominates (D₁ > 0.5 over the half disc)",
              "The first layer's dominance falls from the early to the late snapshot",
              "Late, the first layer gives way near the robot (D₁ near the robot < middle)",
              "Late, the first layer gives way at the edges of sight (D₁ at the edges < middle)",
              STEP_BY_STEP]
    if learner is None or learner not in res.dominance.get(point, {}):
        why = res.dominance_note or "no multi-layer learner's dominance in the results"
        return [Verdict(c, UNTESTABLE, why) for c in claims]
    dom = res.dominance[point][learner]
    early, late = dom.maps[0], dom.maps[-1]
    if early == late:
        return [Verdict(c, UNTESTABLE, "only one dominance snapshot") for c in claims]
    e, l = _region_per_seed(res, point, learner, early), _region_per_seed(res, point, learner, late)
    masks = regions_of(res, point, learner)
    out = []
    sight = _finite(e["sight"])
    out.append(Verdict(claims[0], judge(sight[1] - DOMINATES, sight[2] - DOMINATES),
                       f"mean D₁ over the half disc after {early:,} trials: {fmt_ci(*sight)}; "
                       f"{untouched_text(untouched_fraction(dom.d1[early], masks['sight'], dom.known), 'its', dom.known)}"))

    def paired(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
        ok = np.isfinite(a) & np.isfinite(b)
        return estimate((a[ok] - b[ok],)) if ok.any() else (np.nan,) * 3

    fall = paired(e["sight"], l["sight"])
    out.append(Verdict(claims[1], judge(fall[1], fall[2]),
        f"half disc: {fmt_ci(*_finite(e['sight']))} after {early:,} trials, "
        f"{fmt_ci(*_finite(l['sight']))} after {late:,}; early − late per seed {fmt_ci(*fall)}"))
    for claim, region in ((claims[2], "near robot"), (claims[3], "edge of sight")):
        d = paired(l["middle"], l[region])
        untouched = untouched_fraction(dom.d1[late], masks[region], dom.known)
        verdict = judge(d[1], d[2])
        if not untouched <= UNTOUCHED_MAX:
            verdict = UNTESTABLE
        out.append(Verdict(claim, verdict,
            f"after {late:,} trials: {region} {fmt_ci(*_finite(l[region]))}, middle "
            f"{fmt_ci(*_finite(l['middle']))}; middle − {region} per seed {fmt_ci(*d)} "
            f"(after {early:,}: {region} {fmt_ci(*_finite(e[region]))}, middle "
            f"{fmt_ci(*_finite(e['middle']))}); "
            f"{untouched_text(untouched, f'the {region}', dom.known)}"
            + (f", more than {UNTOUCHED_MAX:.0%}: the region cannot be judged"
               if verdict == UNTESTABLE else "")))
    out.append(step_by_step(res, point, learner))
    return out


STEP_BY_STEP = ("Step by step: near the robot the first layer gives way first, and further, than "
                "in the middle of the sight (5.1; D₁ against trials)")


def half_fall_trials(curves: np.ndarray, trials: np.ndarray) -> np.ndarray:
    """When a D_1 curve has made half its fall from the first snapshot to the last: curves
    [snapshot, ...] -> trials [...], linear in log(trials) between the two snapshots around
    the crossing. A curve that does not fall counts as crossing at the last snapshot."""
    first, last = curves[0], curves[-1]
    target = first - (first - last) / 2
    below = curves <= target                       # the last snapshot is always below
    below[-1] = True
    j = np.argmax(below, axis=0)                   # the first snapshot at or below half way
    logt = np.log(trials.astype(float))
    prev = np.maximum(j - 1, 0)
    c_prev = np.take_along_axis(curves, prev[None], 0)[0]
    c_j = np.take_along_axis(curves, j[None], 0)[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(c_prev > c_j, (c_prev - target) / (c_prev - c_j), 1.0)
    at = np.where(j == 0, logt[0], logt[prev] + np.clip(frac, 0, 1) * (logt[j] - logt[prev]))
    return np.exp(np.where(first > last, at, logt[-1]))


def step_by_step(res: CaptureResults, point: PointKey, learner: str) -> Verdict:
    """Judged on D_1 against trials, by a test fixed before any result was looked at: near the
    robot the first layer's dominance (mean D_1 over the region's updated cells) (a) falls
    further than in the middle, from the first snapshot to the last (per seed, paired; interval
    above 0), and (b) first: the mean curve over seeds makes half its fall in fewer trials than
    the middle's (log10 of the middle's trials over the near region's; interval above 0, seeds
    resampled in pairs). Supported if both hold, contradicted if either is shown the other way."""
    dom = res.dominance[point][learner]
    trials = np.asarray(dom.snapshots)
    if len(trials) < 3:
        return Verdict(STEP_BY_STEP, UNTESTABLE, f"{len(trials)} dominance snapshots: a curve "
                       "needs at least 3 (dominance_snapshots on a log grid)")
    curves = region_curves(res, point, learner)
    near, middle = curves["near robot"], curves["middle"]
    ok = np.all(np.isfinite(near) & np.isfinite(middle), axis=1)
    if ok.sum() < 2:
        return Verdict(STEP_BY_STEP, UNTESTABLE, "fewer than 2 seeds with D₁ near the robot "
                       "and in the middle at every snapshot (cells never updated are left out)")
    near, middle = near[ok], middle[ok]
    further = estimate(((near[:, 0] - near[:, -1]) - (middle[:, 0] - middle[:, -1]),))
    both = np.concatenate([near.T, middle.T])            # [2 x snapshot, seed]: paired seeds
    S = len(trials)

    def earlier(x, axis=-1):
        m = np.mean(x, axis=axis)                         # [2 S, ...]
        return np.log10(half_fall_trials(m[S:], trials) / half_fall_trials(m[:S], trials))

    point_est = float(earlier(both))
    lo, hi = st.bootstrap_ci((both,), earlier)
    first = (point_est, lo, hi)
    signs = (sign(further[1], further[2]), sign(first[1], first[2]))
    verdict = (SUPPORTED if signs == (1, 1) else CONTRADICTED if -1 in signs else NOT_SUPPORTED)
    t_near = float(half_fall_trials(near.mean(axis=0)[:, None], trials)[0])
    t_mid = float(half_fall_trials(middle.mean(axis=0)[:, None], trials)[0])
    m_near, m_mid = near.mean(axis=0), middle.mean(axis=0)
    return Verdict(STEP_BY_STEP, verdict,
        f"mean D₁ over {ok.sum()} seeds, from {trials[0]:,} to {trials[-1]:,} trials: near robot "
        f"{m_near[0]:.3f} → {m_near[-1]:.3f}, middle {m_mid[0]:.3f} → {m_mid[-1]:.3f}; (a) fall "
        f"near minus fall in the middle per seed {fmt_ci(*further)}; (b) half of the fall after "
        f"{t_near:,.0f} trials near the robot, {t_mid:,.0f} in the middle: log₁₀ of their "
        f"ratio {fmt_ci(*first)}")


def capture_claims(res: CaptureResults, point: PointKey, mlrl: str | None) -> list[Verdict]:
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


def difficulty_claim(res: CaptureResults, dotted: str = "task.agent_var") -> list[Verdict]:
    """3.1: 'This capturing task is easy when σ² is small, but is difficult when σ² is large':
    per learner, the late capture rate must fall from the smallest σ² to the largest, and not be
    shown to rise between any two neighbouring values of σ² on the way."""
    if dotted not in res.swept:
        return [Verdict("The task gets harder as σ² grows (3.1)", UNTESTABLE,
                        f"{dotted} is not swept in {res.folder}")]
    values = sorted({p[res.swept.index(dotted)] for p in res.runs})
    window = summary_window(res)
    out = []
    for name in res.learner_names():
        late = {v: r for v in values if len(r := late_rates_at(res, dotted, v, name))}
        claim = f"{display_name(name)}: the task gets harder as σ² grows (3.1)"
        if len(late) < 2:
            out.append(Verdict(claim, UNTESTABLE, "fewer than two values of σ²"))
            continue
        vs = list(late)
        d = estimate((late[vs[0]], late[vs[-1]]), st.mean_difference)
        verdict = judge(d[1], d[2])
        rises = []
        for a, b in zip(vs, vs[1:]):
            up = estimate((late[b], late[a]), st.mean_difference)
            if sign(up[1], up[2]) > 0:
                rises.append(f"it rises from σ² = {a:g} to {b:g} by {fmt_ci(*up)}")
        if rises and verdict == SUPPORTED:
            verdict = NOT_SUPPORTED
        means = ", ".join(f"{v:g}: {late[v].mean():.3f}" for v in vs)
        out.append(Verdict(claim, verdict,
                           f"last {window:,} trials, σ² = {vs[0]:g} minus σ² = {vs[-1]:g}: "
                           f"{fmt_ci(*d)}; by σ²: {means}" + "".join(f"; {r}" for r in rises)))
    return out


def observations(res: CaptureResults, point: PointKey) -> list[str]:
    """Plain statements of what the numbers show beside the claims: how far each learner is from
    the references at the end, and whether it was still improving then."""
    runs = res.runs[point]
    window = summary_window(res)
    refs = [r for r in res.references() if r in runs]
    level = {r: runs[r].level for r in refs}
    out = []
    for name in (n for n in res.learner_names() if n in runs and n not in refs):
        late = runs[name].last
        parts = [f"{display_name(name)} ends at {late.mean():.3f} over the last {window:,} trials"]
        parts += [f"{late.mean() / level[r]:.0%} of {display_name(r)}" for r in refs if level[r] > 0]
        text = ", ".join(parts)
        trend = st.trend_estimate(runs[name].trend)
        if trend is not None:
            span, d = trend
            text += (f"; over the last {span:,} trials its rate changed by {fmt_ci(*d)} per "
                     f"{window:,} trials: {st.TREND[sign(d[1], d[2])]}")
        out.append(f"- {text}.")
    return out
