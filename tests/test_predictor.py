"""The mesh predictor learns a known field from a synthetic stream."""
import numpy as np

from mlrl_cli.core.predictor import MeshPredictor


def test_learns_a_known_field_and_reports_its_fit(tmp_path):
    rng = np.random.default_rng(0)
    field = np.linspace(-0.2, 0.2, 40)  # the true mean velocity in each of 40 cells
    cells = rng.integers(0, 40, size=40_000)
    noise_sd = 0.05
    targets = field[cells] + rng.normal(0, noise_sd, size=cells.size)
    p = MeshPredictor.fit(41, cells[:30_000], targets[:30_000])  # cell 40 is never visited
    # ~750 samples a cell: the mean's standard error is 0.05 / sqrt(750) = 0.0018; allow 4 se
    np.testing.assert_allclose(p.mean[:40], field, atol=4 * noise_sd / np.sqrt(750))
    assert p.count[40] == 0 and p.predict([40])[0] == 0.0
    # held-out variance explained: var(field) / (var(field) + noise^2) = 0.83 here
    expected = field.var() / (field.var() + noise_sd ** 2)
    assert abs(p.explained_variance(cells[30_000:], targets[30_000:]) - expected) < 0.02
    p.save(tmp_path / "p.npz")
    q = MeshPredictor.load(tmp_path / "p.npz")
    np.testing.assert_array_equal(q.mean, p.mean)
