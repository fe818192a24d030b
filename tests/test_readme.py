"""The README's set-up commands and CI stay in step."""
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _commands():
    text = (ROOT / "README.md").read_text()
    blocks = text.split("```bash\n")[1:3]
    return [next(line for line in b.splitlines() if not line.startswith("#")) for b in blocks]


def test_ci_runs_exactly_the_readme_test_command():
    main_job, test_job = _commands()
    assert "pip install -e ." in main_job and "mlrl train configs/capture/paper.yaml" in main_job
    assert "pytest" in test_job
    assert test_job in (ROOT / ".ci/run").read_text().splitlines()
