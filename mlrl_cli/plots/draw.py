"""Every figure a results folder supports, drawn into one folder (what `mlrl plot` does)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mlrl_cli.errors import ConfigError
from mlrl_cli.plots import figures as fg
from mlrl_cli.plots.load import Point, Results, fmt_value
from mlrl_cli.plots.summary import summary_window


@dataclass
class Drawn:
    figures: dict[str, object] = field(default_factory=dict)   # stem -> Curves / DominanceImage / ...
    notes: list[str] = field(default_factory=list)             # figures not drawn, and why

    @property
    def paths(self) -> list[Path]:
        return [p for f in self.figures.values() for p in f.paths]


def parse_formats(text: str) -> tuple[str, ...]:
    formats = tuple(dict.fromkeys(f.strip().lower().lstrip(".") for f in text.split(",") if f.strip()))
    bad = [f for f in formats if f not in fg.FORMATS]
    if not formats or bad:
        raise ConfigError(f"--format {text!r}: expected a comma-separated list of "
                          f"{', '.join(fg.FORMATS)}")
    return formats


def suffix(res: Results, point: Point) -> str:
    return "".join(f"__{k}={fmt_value(v)}" for k, v in zip(res.swept, point))


def draw_results(res: Results, out: Path, formats: tuple[str, ...]) -> Drawn:
    drawn = Drawn()
    for point in res.success:
        tail = suffix(res, point)
        if res.kind == "guiding":
            stem = f"success_rate{tail}"
            drawn.figures[stem] = fg.guiding_success_rate(res, point, summary_window(res),
                                                          out / stem, formats)
            continue
        for window in fg.PAPER_WINDOWS:
            stem = f"capture_rate_ma{window}{tail}"
            drawn.figures[stem] = fg.capture_rate_moving_average(res, point, window, out / stem,
                                                                 formats)
        if res.kind != "capture":
            continue
        for learner in res.dominance.get(point, {}):
            stem = f"dominance_{learner}{tail}"
            drawn.figures[stem] = fg.first_layer_dominance(res, point, learner, out / stem, formats)
    if res.kind == "capture" and not res.dominance:
        drawn.notes.append(res.dominance_note or "no learner with >= 2 layers: no dominance figure")
    elif res.kind != "capture":
        drawn.notes.append(f"{res.kind} task: the dominance figure (half disc of sight) is drawn "
                           "for the capture task only")
    for dotted in res.swept:
        stem = f"late_capture_rate_vs_{dotted}"
        drawn.figures[stem] = fg.late_capture_rate_sweep(res, dotted, summary_window(res),
                                                         out / stem, formats)
    return drawn
