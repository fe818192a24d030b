"""`mlrl render`: an animation of one episode of a task kind that can show one (the guiding
task), its config loaded as `mlrl train` loads it (registered by mlrl_cli.cli)."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from mlrl_cli import tasks
from mlrl_cli.errors import ConfigError

FORMATS = (".gif", ".mp4", ".png")


def render(
    config: Path = typer.Argument(..., help="Experiment config whose `task` is the guiding task."),
    seed: int = typer.Option(0, "--seed", help="Episode seed (env.reset(seed=...))."),
    policy: str = typer.Option("random", "--policy", help="random, oracle (herds by the true poses), or a primitive A0 ... A7 taken always."),
    out: Path = typer.Option(..., "--out", help="Output file: .gif, .mp4 (OpenCV 'mp4v') or .png (last frame)."),
    overrides: Optional[list[str]] = typer.Option(None, "--set", help="Override a field: task.dotted.key=value (repeatable)."),
    max_time: Optional[float] = typer.Option(None, "--max-time", help="Stop after this much simulated time [s] (default: the whole episode)."),
) -> None:
    """Animate one episode of the guiding task: the arena from above beside the camera image."""
    from mlrl_cli.config import load_experiment   # as train does: not for every command

    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise ConfigError(f"--out {out}: unknown extension {out.suffix!r} (use {', '.join(FORMATS)})")
    if not out.parent.is_dir():
        raise ConfigError(f"--out {out}: the folder {out.parent} does not exist")
    if seed < 0:
        raise ConfigError(f"--seed: must be >= 0, got {seed}")
    if max_time is not None and max_time <= 0:
        raise ConfigError(f"--max-time: must be > 0, got {max_time}")
    cfg = load_experiment(config, list(overrides or []))
    kind = tasks.get(cfg.task.kind)
    if not kind.can_render:
        shown = " or ".join(k.name for k in tasks.all_kinds() if k.can_render)
        raise ConfigError(f"{config}: task.kind: mlrl render shows the {shown} task, got "
                          f"{cfg.task.kind!r}")
    typer.echo(kind.render(cfg, seed, policy, out, max_time))
