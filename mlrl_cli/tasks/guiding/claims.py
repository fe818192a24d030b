"""The paper's claim about the guiding task (4.2, Fig. 8), decided by code from the results'
numbers (the verdicts and the comparison of two learners: mlrl_cli.plots.verdicts)."""
from __future__ import annotations

import numpy as np

from mlrl_cli.plots.names import display_name
from mlrl_cli.plots.load import Results
from mlrl_cli.plots.runs import Runs
from mlrl_cli.plots.tables import summary_window
from mlrl_cli.plots.verdicts import (CONTRADICTED, NOT_SUPPORTED, SUPPORTED, UNTESTABLE, Verdict,
                                     higher_rate)

__all__ = ["GUIDING_CLAIM", "GUIDING_MEASURES", "MIN_SUCCESSES", "guiding_claims",
           "guiding_measure", "SUPPORTED", "NOT_SUPPORTED", "CONTRADICTED", "UNTESTABLE"]

# A percentile bootstrap over a handful of seeds is too narrow when successes are rare: below
# this many successes in the compared trials of the two learners together, a comparison of
# success rates is not testable (choice: e.g. 10 successes in 10 seeds x 50 trials each side).
MIN_SUCCESSES = 10
GUIDING_CLAIM = "MLRL's success rate tends to be higher than SARSA1's and SARSA2's (4.2, Fig. 8)"
GUIDING_MEASURES = ("last", "auc")


def guiding_measure(res: Results, measure: str) -> str:
    return f"last {summary_window(res):,} trials" if measure == "last" else "all trials (AUC)"


def successes(runs: Runs, measure: str) -> int:
    """A learner's successes over the last summary window ('last') or all trials, all seeds:
    each seed's rate times its trials, a whole number, rounded back to it exactly."""
    if measure == "last":
        return int(np.rint(runs.last * runs.window).sum())
    return int(runs.successes.sum())


def guiding_claims(res: Results, mlrl: str | None, others: tuple[str, ...] = ("sarsa1", "sarsa2")
                   ) -> dict[tuple[str, str], Verdict]:
    """4.2: 'The success rate of the proposed system tended to be higher than those of the other
    systems (Fig. 8)', checked against SARSA1 and SARSA2 on the late window and on the area under
    the curve -> {(other, measure): verdict}. The rule is the capture claims' (higher_rate),
    except that too few successes (MIN_SUCCESSES) make a comparison not testable. `others`: the
    SARSAs compared (a results folder that lacks one gets 'not testable' for it)."""
    runs = res.runs[()]
    m = mlrl or "mlrl"
    window = summary_window(res)
    out = {}
    for other in others:
        for measure in GUIDING_MEASURES:
            claim = (f"MLRL's success rate is higher than {display_name(other)}'s, "
                     f"{guiding_measure(res, measure)} (4.2, Fig. 8)")
            v = higher_rate(res, (), m, other, measure, claim)
            if v.verdict != UNTESTABLE:
                counts = {n: successes(runs[n], measure) for n in (m, other)}
                size = {n: runs[n].n_seeds * window if measure == "last" else runs[n].size
                        for n in (m, other)}
                told = (f"successes: {display_name(m)} {counts[m]:,} of {size[m]:,} trials, "
                        f"{display_name(other)} {counts[other]:,} of {size[other]:,}")
                if sum(counts.values()) < MIN_SUCCESSES:
                    v = Verdict(claim, UNTESTABLE,
                                f"{told}: fewer than {MIN_SUCCESSES} together, too few to tell; "
                                + v.evidence)
                else:
                    v = Verdict(claim, v.verdict, f"{v.evidence}; {told}")
            out[(other, measure)] = v
    return out
