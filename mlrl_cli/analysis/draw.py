"""Every figure a results folder supports, drawn into one folder (what `mlrl plot` does): the task
kind's figures of each sweep point, then the late rate against each swept field."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mlrl_cli import tasks
from mlrl_cli.errors import ConfigError
from mlrl_cli.plots import figures as fg
from mlrl_cli.plots.load import Results
from mlrl_cli.plots.names import FORMATS, SWEEP_STEM, suffix
from mlrl_cli.plots.tables import summary_window

@dataclass
class Drawn:
    figures: dict[str, object] = field(default_factory=dict)   # stem -> Curves / DominanceImage / ...
    notes: list[str] = field(default_factory=list)             # figures not drawn, and why

    @property
    def paths(self) -> list[Path]:
        return [p for f in self.figures.values() for p in f.paths]


def parse_formats(text: str) -> tuple[str, ...]:
    formats = tuple(dict.fromkeys(f.strip().lower().lstrip(".") for f in text.split(",") if f.strip()))
    bad = [f for f in formats if f not in FORMATS]
    if not formats or bad:
        raise ConfigError(f"--format {text!r}: expected a comma-separated list of "
                          f"{', '.join(FORMATS)}")
    return formats


def figure_stems() -> tuple[str, ...]:
    """Glob patterns of every figure `draw_results` writes, for every kind."""
    stems = tuple(s for kind in tasks.all_kinds() for s in kind.figure_stems)
    return stems + (f"{SWEEP_STEM}*",)


def draw_results(res: Results, out: Path, formats: tuple[str, ...]) -> Drawn:
    kind = tasks.get(res.kind)
    drawn = Drawn()
    for point in res.runs:
        drawn.figures.update(kind.figures(res, point, suffix(res, point), out, formats))
    drawn.notes += kind.figure_notes(res)
    for dotted in res.swept:
        stem = f"{SWEEP_STEM}{dotted}"
        drawn.figures[stem] = fg.late_rate_sweep(res, dotted, summary_window(res), out / stem,
                                                 formats, rate=kind.rate, labels=kind.field_labels)
    return drawn
