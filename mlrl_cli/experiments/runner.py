"""Units of work, their names, and running them on an executor: the one path of train and sweep.

A plan is a list of points (a resolved config plus the values of the swept fields); a unit is
(point, learner, block of seeds). Each unit is named by a hash of everything that determines
its results, runs in a worker, and writes its own parquet parts atomically (a temporary hidden
name, then rename), so a part present is a part complete, and a rerun skips it.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mlrl_cli import tasks
from mlrl_cli.config import ExperimentConfig
from mlrl_cli.results import write_parts


@dataclass(frozen=True)
class Point:
    """One resolved config of a plan, and the values of the swept fields that made it."""

    config: ExperimentConfig
    columns: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Unit:
    point: Point
    learner: str
    seeds: tuple[int, ...]

    @property
    def identity(self) -> dict[str, Any]:
        cfg = self.point.config
        return {
            "task": cfg.task.model_dump(mode="json"),
            "learner": self.learner,
            "learner_config": cfg.learners[self.learner].model_dump(mode="json"),
            "seeds": list(self.seeds),
            "trials": cfg.trials,
            "dominance_snapshots": sorted(cfg.dominance_snapshots),
            "columns": self.point.columns,
            **{name: section.model_dump(mode="json") for name, section in cfg.sections().items()},
        }

    @property
    def name(self) -> str:
        blob = json.dumps(self.identity, sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:20]

    @property
    def n_trials(self) -> int:
        return len(self.seeds) * self.point.config.trials

    def describe(self) -> str:
        where = ", ".join(f"{k}={v}" for k, v in self.point.columns.items())
        seeds = f"seeds {self.seeds[0]}-{self.seeds[-1]}" if len(self.seeds) > 1 else f"seed {self.seeds[0]}"
        return f"{where + ', ' if where else ''}{self.learner}, {seeds}"


def plan_units(points: list[Point]) -> list[Unit]:
    units = []
    for point in points:
        seeds = point.config.seed_list
        block = point.config.seeds_per_unit
        for learner in point.config.learners:
            for i in range(0, len(seeds), block):
                units.append(Unit(point, learner, tuple(seeds[i:i + block])))
    return units


def by_kind(configs: list) -> dict[str, list]:
    """Configs (or points, units: anything with a config) grouped by their task kind, in order."""
    out: dict[str, list] = {}
    for item in configs:
        cfg = getattr(getattr(item, "point", item), "config", item)
        out.setdefault(cfg.task.kind, []).append(item)
    return out


def plan_hash(units: list[Unit]) -> str:
    return hashlib.sha256("\n".join(sorted(u.name for u in units)).encode()).hexdigest()[:20]


def _with_columns(frame, unit: Unit):
    for key, value in unit.point.columns.items():
        frame[key] = value
    return frame


def run_unit(unit: Unit, out: str, on_trials=None) -> dict[str, Any]:
    """Run one unit in this process and write its parts; returns a small summary.
    `on_trials(n)` is told as trials complete (progress only)."""
    cfg = unit.point.config
    tables = tasks.get(cfg.task.kind).run_unit(cfg, unit.learner, list(unit.seeds), on_trials)
    write_parts(Path(out), unit.name, {k: _with_columns(t, unit) for k, t in tables.items()})
    return {"unit": unit.name, "trials": unit.n_trials}
