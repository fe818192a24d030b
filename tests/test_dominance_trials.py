"""D_1 against trials (issue 13): cells never updated told apart, the curve by region, and the
step-by-step claim judged on it, on synthetic results with known answers."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from mlrl_cli.analysis.load import load_results
from mlrl_cli.core.dominance import dominance, updated
from mlrl_cli.core.learner import Layer
from mlrl_cli.tasks.capture import claims as cl
from mlrl_cli.tasks.capture import figures as fg
from mlrl_cli.tasks.capture.dominance import dominance_regions, dominance_summary
from tests.test_plots import L, N_X, N_Y, config, dominance_frame, random_success, write_parts

SNAPS = (50, 100, 200, 500, 1000, 2000)
SEEDS = 8
REGIONS = dominance_regions(L, N_X, N_Y)


def curve_d1(near: list[float], middle: list[float], seed=0, noise=0.02) -> dict[int, np.ndarray]:
    """D_1 per snapshot: the near-robot cells at near[k], the others at middle[k], plus noise."""
    rng = np.random.default_rng(seed)
    out = {}
    for k, snap in enumerate(SNAPS):
        d1 = np.where(REGIONS["near robot"], near[k], middle[k])[None].repeat(SEEDS, 0)
        out[snap] = np.clip(d1 + rng.normal(0, noise, d1.shape), 0, 1)
    return out


def write(folder, d1, upd=None):
    folder.mkdir(parents=True, exist_ok=True)
    cfg = config(trials=2000, seeds=SEEDS, snapshots=SNAPS)
    cfg["dominance_maps"] = [100, 2000]
    (folder / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    from tests.test_plots import trials_frame
    write_parts(folder / "trials.parquet", trials_frame(random_success(SEEDS, 2000)))
    df = dominance_frame(d1)
    if upd is not None:
        df["updated"] = np.concatenate([upd[s].ravel() for s in d1])
    write_parts(folder / "dominance.parquet", df)
    return load_results(folder)


EARLY_FALL = [0.95, 0.75, 0.68, 0.65, 0.64, 0.63]      # half of its fall by 100 trials
LATE_FALL = [0.95, 0.95, 0.94, 0.92, 0.88, 0.86]       # half of its fall after ~700


def test_half_fall_trials_known_answers():
    trials = np.array(SNAPS)
    # 1.0 -> 0.5: half (0.75) is crossed between 100 (0.8) and 200 (0.7), half way in log t
    c = np.array([1.0, 0.8, 0.7, 0.6, 0.55, 0.5])[:, None]
    assert cl.half_fall_trials(c, trials)[0] == pytest.approx(np.sqrt(100 * 200))
    flat = np.full((6, 1), 0.9)                            # no fall: at the last snapshot
    assert cl.half_fall_trials(flat, trials)[0] == pytest.approx(2000)


def test_near_falling_first_and_further_is_supported(tmp_path):
    res = write(tmp_path / "a", curve_d1(EARLY_FALL, LATE_FALL))
    v = cl.step_by_step(res, (), "mlrl")
    assert v.verdict == cl.SUPPORTED, v.evidence
    assert "near robot 0.9" in v.evidence and "(b) half of the fall after" in v.evidence


def test_near_falling_later_than_the_middle_is_contradicted(tmp_path):
    late_and_far = [0.95, 0.95, 0.93, 0.85, 0.7, 0.6]
    early_and_small = [0.95, 0.88, 0.86, 0.85, 0.85, 0.85]
    res = write(tmp_path / "c", curve_d1(late_and_far, early_and_small))
    v = cl.step_by_step(res, (), "mlrl")
    assert v.verdict == cl.CONTRADICTED, v.evidence    # further, but last: (b) the other way


def test_two_snapshots_are_not_a_curve(tmp_path):
    from tests.test_plots import random_d1, write_results
    res = load_results(write_results(tmp_path / "r", random_success(), d1=random_d1()))
    assert cl.step_by_step(res, (), "mlrl").verdict == cl.UNTESTABLE


def test_cells_never_updated_are_left_out_of_the_means_and_counted(tmp_path):
    d1 = curve_d1(EARLY_FALL, LATE_FALL, noise=0.0)
    upd = {s: np.ones((SEEDS, N_X, N_Y), bool) for s in SNAPS}
    edge = REGIONS["edge of sight"]
    for s in SNAPS:       # the edge never updated: D_1 = 1 there by the spec's rule
        d1[s][:, edge] = 1.0
        upd[s][:, edge] = False
    res = write(tmp_path / "u", d1, upd)
    dom = res.dominance[()]["mlrl"]
    assert dom.known and dom.maps == [100, 2000]
    summary = dominance_summary(res).set_index(["snapshot", "region"])
    assert summary.loc[(2000, "edge of sight"), "updated"] == 0.0
    assert summary.loc[(2000, "near robot"), "updated"] == 1.0
    # the sight's mean is over the updated cells only: near and middle, not the edge's 1s
    inside = REGIONS["sight"] & ~edge
    expected = (np.sum(REGIONS["near robot"]) * EARLY_FALL[-1]
                + np.sum(inside & ~REGIONS["near robot"]) * LATE_FALL[-1]) / inside.sum()
    assert summary.loc[(2000, "sight"), "d1"] == pytest.approx(expected)
    assert cl.untouched_fraction(dom.d1[2000], edge, known=True) == 1.0
    verdict = cl.dominance_claims(res, (), "mlrl")[3]                  # the edges: not testable
    assert verdict.verdict == cl.UNTESTABLE and "never updated in any seed" in verdict.evidence
    # the figure: the curve of each region is what it plots; the edge has none
    drawn = fg.dominance_against_trials(res, (), "mlrl", tmp_path / "d1_trials")
    assert drawn.paths[0].is_file() and list(drawn.trials) == list(SNAPS)
    assert drawn.means["near robot"] == pytest.approx(EARLY_FALL)
    assert np.isnan(drawn.means["edge of sight"]).all()
    image = fg.first_layer_dominance(res, (), "mlrl", tmp_path / "fig7")
    assert sorted(image.images) == [100, 2000]                      # dominance_maps, not all
    assert np.ma.getmaskarray(image.images[2000])[edge].all()       # greyed, not blue


def test_updated_knows_which_cells_a_visit_moved():
    """Two layers on (x) and (x, ydot), x 3 bins, ydot 2: visiting the second layer's (x=2,
    ydot=1) marks first-layer cell x=2 updated; cell 0 only through its own first-layer row."""
    layers = [Layer(("x",), (3,), 1.0, 0.1), Layer(("x", "ydot"), (3, 2), 1.0, 0.1)]
    q = np.zeros((1, 3 + 6, 3))
    q[0, 3 + 2 * 2 + 1, 1] = 0.5
    q[0, 0, 2] = -0.1
    assert updated(q, layers).tolist() == [[True, False, True]]
    assert dominance(q, layers, 0.007).shape == (1, 3)
