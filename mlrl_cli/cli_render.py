"""`mlrl render`: an animation of one guiding-task episode (registered by mlrl_cli.cli)."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from mlrl_cli.errors import ConfigError
from mlrl_cli.schema import apply_overrides, read_yaml, validate

FORMATS = (".gif", ".mp4", ".png")


def _policy(name: str, env):
    """A policy by name: 'random' (uniform primitives, seeded with the episode), 'oracle' (the
    reference that herds by the true poses) or one primitive's name or index (A0 ... A7),
    taken at every decision."""
    from mlrl_cli.tasks.guiding.primitives import NAMES
    from mlrl_cli.tasks.guiding.references import Oracle, OracleReference

    if name == "random":
        return lambda obs, info: env.action_space.sample()
    if name == "oracle":
        oracle = Oracle(OracleReference(kind="reference", target="oracle"))
        return lambda obs, info: oracle.act(env)
    fixed = {n: i for i, n in enumerate(NAMES)} | {f"A{i}": i for i in range(len(NAMES))} \
        | {f"a{i}": i for i in range(len(NAMES))}
    if name in fixed:
        return lambda obs, info, a=fixed[name]: a
    raise ConfigError(f"--policy: unknown policy {name!r} (random, oracle, A0 ... A7 or one of "
                      f"{', '.join(NAMES)})")


def render(
    config: Path = typer.Argument(..., help="Experiment config whose `task` is the guiding task."),
    seed: int = typer.Option(0, "--seed", help="Episode seed (env.reset(seed=...))."),
    policy: str = typer.Option("random", "--policy", help="random, oracle (herds by the true poses), or a primitive A0 ... A7 taken always."),
    out: Path = typer.Option(..., "--out", help="Output file: .gif, .mp4 (OpenCV 'mp4v') or .png (last frame)."),
    overrides: Optional[list[str]] = typer.Option(None, "--set", help="Override a field: task.dotted.key=value (repeatable)."),
    max_time: Optional[float] = typer.Option(None, "--max-time", help="Stop after this much simulated time [s] (default: the whole episode)."),
) -> None:
    """Animate one episode of the guiding task: the arena from above beside the camera image."""
    from mlrl_cli.tasks.guiding.config import GuidingTask

    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise ConfigError(f"--out {out}: unknown extension {out.suffix!r} (use {', '.join(FORMATS)})")
    if not out.parent.is_dir():
        raise ConfigError(f"--out {out}: the folder {out.parent} does not exist")
    if seed < 0:
        raise ConfigError(f"--seed: must be >= 0, got {seed}")
    if max_time is not None and max_time <= 0:
        raise ConfigError(f"--max-time: must be > 0, got {max_time}")
    data = apply_overrides(read_yaml(config), list(overrides or []), str(config))
    if not isinstance(data.get("task"), dict):
        raise ConfigError(f"{config}: task: missing (expected a mapping with kind: guiding)")
    if data["task"].get("kind", "guiding") != "guiding":
        raise ConfigError(f"{config}: task.kind: mlrl render shows the guiding task, got "
                          f"{data['task'].get('kind')!r}")
    task = validate(GuidingTask, data["task"], f"{config}: task")

    from mlrl_cli.tasks.guiding.env import GuidingEnv
    from mlrl_cli.tasks.guiding.render import Animation, record_episode, write_animation

    env = GuidingEnv(task)
    act = _policy(policy, env)
    env.action_space.seed(seed)
    anim = Animation()
    frames, info = record_episode(env, act, seed, anim, max_time)
    try:
        write_animation(frames, out, anim.fps)
    except OSError as e:
        raise ConfigError(f"--out {out}: cannot write ({e.strerror or e})") from None
    typer.echo(f"{out}: {len(frames)} frames, {env.world.time:.0f} s simulated, "
               f"{'success' if info['success'] else 'no success'}")
