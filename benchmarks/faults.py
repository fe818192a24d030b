"""Faults injected into `mlrl` runs (issue 30): kills of a run's main process, bad configs,
corrupt files, a full disk; each checked against the documented promise, held or broken.

Promises:
- a run killed (SIGKILL, SIGTERM, SIGINT) leaves no process of its own alive 2 s later, its
  rerun is accepted at once (no stale lock) and ends with the bytes of a straight run; killed
  after a unit's checkpoint, the rerun continues from it;
- bad input (a config value that cannot run, a binary or non-UTF-8 or duplicate-key YAML, a
  manifest of the wrong shape, an edited config.yaml) is one line, exit code 2, and leaves the
  results folder as it was (or unmade);
- a corrupt file a run depends on (a truncated trials part, a saved agent of another unit, a
  truncated eval part) is named in one line or redone, never trusted, never a loop with no way
  out;
- a full disk is one line, leaves no empty lock and nothing half-written, and the rerun once
  space is free gives the straight run's bytes.

Each fault runs against the capture smoke config, shortened, in a temporary folder; a fault
is `held` if every promise that applies to it held, else `broke` with the first one that did
not. The disk-full faults need root (a 2 MB tmpfs); elsewhere they are skipped and said so.

    python benchmarks/faults.py [--only NAME ...]
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs/capture/smoke.yaml"
SWEEP = ROOT / "configs/capture/smoke-sweep.yaml"
MLRL = [sys.executable, "-m", "mlrl_cli.cli"]
RUN = ["--set", "engine=numpy", "--set", "trials=400", "--set", "dominance_snapshots=[400]",
       "--set", "dominance_maps=[400]"]


class Broke(Exception):
    """A promise that did not hold: its text says which."""


def mlrl(*args, timeout=600) -> subprocess.CompletedProcess:
    return subprocess.run([*MLRL, *map(str, args)], capture_output=True, text=True, cwd=ROOT,
                          timeout=timeout)


def parts(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*.parquet"))
            if p.is_file()}


def listing(folder: Path) -> dict[str, bytes]:
    if not folder.exists():
        return {}
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != ".lock"}


def processes() -> list[tuple[int, int, int]]:
    """(pid, parent pid, process group) of every live process, zombies left out."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2:].split()
            if fields[0] != "Z":
                out.append((int(entry.name), int(fields[1]), int(fields[2])))
    return out


def group_alive(pgid: int) -> list[int]:
    return [pid for pid, _, group in processes() if group == pgid]


def children(pid: int) -> int:
    return sum(parent == pid for _, parent, _ in processes())


def one_line_exit_2(res, what: str) -> None:
    lines = res.stderr.strip().splitlines()
    if res.returncode != 2:
        raise Broke(f"{what}: exit {res.returncode}, not 2")
    if len(lines) != 1 or "Traceback" in res.stderr:
        raise Broke(f"{what}: {len(lines)} lines of error output")


class Faults:
    def __init__(self, work: Path):
        self.work = work
        self._straight: dict[str, Path] = {}

    def straight(self, command: str) -> Path:
        """A straight run of `command` (train or sweep), made once."""
        if command not in self._straight:
            out = self.work / f"straight-{command}"
            res = mlrl(command, SMOKE if command == "train" else SWEEP, "--out", out, *RUN)
            if res.returncode != 0:
                raise RuntimeError(res.stderr)
            self._straight[command] = out
        return self._straight[command]

    def folder(self, name: str) -> Path:
        return self.work / name

    # -- kills --------------------------------------------------------------------------------
    def kill(self, command: str, sig: int) -> None:
        out = self.folder(f"kill-{command}-{sig}")
        if command == "eval":
            shutil.copytree(self.straight("train"), out,
                            ignore=shutil.ignore_patterns(".lock", "eval.parquet"))
            args = ["eval", out, "--trials", "400"]
        else:
            args = [command, SMOKE if command == "train" else SWEEP, "--out", out, *RUN]
        proc = subprocess.Popen([*MLRL, *map(str, args)], cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True, start_new_session=True)
        end = time.monotonic() + 120
        while children(proc.pid) < 2 and proc.poll() is None and time.monotonic() < end:
            time.sleep(0.05)
        if proc.poll() is not None:
            raise RuntimeError(f"{command} ended before its workers started")
        time.sleep(0.5)
        os.kill(proc.pid, sig)
        proc.wait(timeout=60)
        end = time.monotonic() + 2
        while group_alive(proc.pid) and time.monotonic() < end:
            time.sleep(0.05)
        if group_alive(proc.pid):
            raise Broke(f"{len(group_alive(proc.pid))} processes outlived the run by 2 s")
        if sig != signal.SIGKILL:
            want = 128 + sig
            if proc.returncode != want:
                raise Broke(f"exit {proc.returncode}, not {want}")
        res = mlrl(*args)
        if res.returncode != 0:
            raise Broke(f"the rerun: exit {res.returncode}: {res.stderr.strip().splitlines()[-1]}")
        if command == "eval":
            reference = self.folder("eval-reference")
            if not reference.exists():
                shutil.copytree(self.straight("train"), reference,
                                ignore=shutil.ignore_patterns(".lock", "eval.parquet"))
                mlrl("eval", reference, "--trials", "400")
            if parts(out / "eval.parquet") != parts(reference / "eval.parquet"):
                raise Broke("the rerun's evaluation differs from a straight one's")
        elif parts(out) != parts(self.straight(command)):
            raise Broke("the rerun's bytes differ from a straight run's")

    def kill_after_checkpoint(self) -> None:
        """SIGKILL of a 1-worker train once a unit has written a checkpoint (--checkpoint 0.2):
        the rerun continues from it and ends with the straight run's bytes."""
        from mlrl_cli.results import read_agent

        out = self.folder("kill-checkpoint")
        args = ["train", SMOKE, "--out", out, *RUN, "--workers", "1"]

        def mid_way() -> bool:
            for path in (out / "agents").glob("*.npz"):
                try:
                    if read_agent(path).trials < 400:
                        return True
                except Exception:  # noqa: BLE001 - being written: read it next time
                    pass
            return False

        proc = subprocess.Popen([*MLRL, *map(str, args), "--checkpoint", "0.2"], cwd=ROOT,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        end = time.monotonic() + 120
        while not mid_way() and proc.poll() is None and time.monotonic() < end:
            time.sleep(0.05)
        if proc.poll() is not None:
            raise RuntimeError("the run ended before a checkpoint")
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
        res = mlrl(*args)
        if res.returncode != 0:
            raise Broke(f"the rerun: exit {res.returncode}: {res.stderr.strip().splitlines()[-1]}")
        if "continued from their saved agents" not in res.stderr:
            raise Broke("the rerun did not continue from the checkpoint")
        if parts(out) != parts(self.straight("train")):
            raise Broke("the rerun's bytes differ from a straight run's")

    # -- bad input ----------------------------------------------------------------------------
    def bad_value(self, override: str) -> None:
        out = self.folder("bad-value")
        shutil.rmtree(out, ignore_errors=True)
        one_line_exit_2(mlrl("train", SMOKE, "--out", out, "--set", override), override)
        if out.exists():
            raise Broke(f"{override}: the folder was made")

    def bad_file(self, content: bytes) -> None:
        path = self.work / "bad.yaml"
        path.write_bytes(content)
        out = self.folder("bad-file")
        one_line_exit_2(mlrl("train", path, "--out", out), "train")
        if out.exists():
            raise Broke("the folder was made")

    def bad_manifest(self) -> None:
        out = self.folder("bad-manifest")
        shutil.copytree(self.straight("train"), out, dirs_exist_ok=True)
        (out / "manifest.json").write_text("[1, 2]")
        before = listing(out)
        one_line_exit_2(mlrl("train", SMOKE, "--out", out, *RUN), "train")
        if listing(out) != before:
            raise Broke("the folder changed")

    def edited_config(self) -> None:
        out = self.folder("edited")
        shutil.copytree(self.straight("train"), out, dirs_exist_ok=True)
        config = out / "config.yaml"
        config.write_text(config.read_text().replace("seeds: 4", "seeds: 3"))
        before = listing(out)
        for command in ("plot", "eval"):
            one_line_exit_2(mlrl(command, out), command)
        if listing(out) != before:
            raise Broke("the folder changed")

    # -- corrupt files of a run ---------------------------------------------------------------
    def truncated_trials_part(self) -> None:
        out = self.folder("truncated-trials")
        shutil.copytree(self.straight("train"), out, dirs_exist_ok=True)
        part = sorted((out / "trials.parquet").iterdir())[0]
        part.write_bytes(part.read_bytes()[:100])
        res = mlrl("train", SMOKE, "--out", out, *RUN)
        if res.returncode == 0 and parts(out) == parts(self.straight("train")):
            return                                   # redone
        res2 = mlrl("train", SMOKE, "--out", out, *RUN)
        if res2.returncode != 0 and res.returncode != 2:
            raise Broke("no way out: the rerun fails the same way "
                        f"({res2.stderr.strip().splitlines()[-1]})")
        one_line_exit_2(res, "train")

    def foreign_agent(self) -> None:
        out = self.folder("foreign-agent")
        shutil.copytree(self.straight("train"), out, dirs_exist_ok=True)
        agents = sorted((out / "agents").iterdir())
        shutil.copy(agents[1], agents[0])
        res = mlrl("train", SMOKE, "--out", out, *RUN, "--set", "trials=500")
        if res.returncode == 0:
            raise Broke("a saved agent of another unit was continued from")
        if "agents" not in res.stderr or "Traceback" in res.stderr:
            raise Broke(f"not named: {res.stderr.strip().splitlines()[-1]}")

    def truncated_eval_part(self) -> None:
        out = self.folder("truncated-eval")
        shutil.copytree(self.straight("train"), out, dirs_exist_ok=True,
                        ignore=shutil.ignore_patterns("eval.parquet"))
        if mlrl("eval", out, "--trials", "50").returncode != 0:
            raise RuntimeError("eval")
        part = sorted((out / "eval.parquet").iterdir())[0]
        whole = part.read_bytes()
        part.write_bytes(whole[:len(whole) // 2])
        res = mlrl("eval", out, "--trials", "50")
        if res.returncode != 0 or part.read_bytes() != whole:
            raise Broke("the truncated part was not redone")

    # -- a full disk --------------------------------------------------------------------------
    def disk_full(self) -> None:
        mount = self.work / "tiny"
        mount.mkdir(exist_ok=True)
        # half of what the straight run writes, in tmpfs pages: the run cannot fit
        need = sum(p.stat().st_size for p in self.straight("train").rglob("*") if p.is_file())
        size = max(need // 2 // 4096, 1) * 4
        if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}k",
                                                "tmpfs", str(mount)]).returncode != 0:
            raise SkipFault("needs root to mount a small tmpfs")
        try:
            out = mount / "run"
            res = mlrl("train", SMOKE, "--out", out, *RUN)
            if res.returncode == 0:
                raise RuntimeError(f"the run fitted in {size} kB (it writes {need:,} bytes)")
            if "Traceback" in res.stderr:
                raise Broke("a traceback")
            lock = out / ".lock"
            if lock.exists() and lock.stat().st_size == 0 and not (out / "manifest.json").exists():
                raise Broke("an empty lock left")
            filler = mount / "filler"
            with open(filler, "wb", buffering=0) as f:   # unbuffered: the close cannot fail
                try:
                    while True:
                        f.write(b"\0" * 4096)
                except OSError:
                    pass
            res = mlrl("train", SMOKE, "--out", mount / "new", *RUN)
            if res.returncode == 0 or "Traceback" in res.stderr:
                raise Broke("a new --out on a full disk: not one line")
            filler.unlink()
            subprocess.run(["mount", "-o", "remount,size=64m", str(mount)], check=True)
            res = mlrl("train", SMOKE, "--out", out, *RUN)
            if res.returncode != 0:
                raise Broke(f"the rerun once space is free: exit {res.returncode}")
            if parts(out) != parts(self.straight("train")):
                raise Broke("the rerun's bytes differ from a straight run's")
        finally:
            subprocess.run(["umount", str(mount)])


class SkipFault(Exception):
    pass


def faults(f: Faults) -> dict[str, callable]:
    out = {}
    for command in ("train", "eval", "sweep"):
        for sig in (signal.SIGKILL, signal.SIGTERM, signal.SIGINT):
            out[f"{signal.Signals(sig).name} {command}"] = (lambda c=command, s=sig: f.kill(c, s))
    out["SIGKILL train after a checkpoint"] = f.kill_after_checkpoint
    for override in ("task.agent_var=.inf", "task.capture_radius=inf", "task.agent_var=.nan",
                     "seeds=[0, 18446744073709551616]", "trials=1000000000000",
                     "learners.sarsa1.layers.0.inputs.y=100000000000", "seeds=twenty",
                     "learners.mlrl.alpha=0.1"):
        out[f"--set {override}"] = lambda o=override: f.bad_value(o)
    text = SMOKE.read_text()
    for name, content in (("binary config", b"name: x\0\1"),
                          ("latin-1 config", text.replace("capture-smoke", "caf\xe9").encode("latin-1")),
                          ("duplicate keys", (text + "\ntrials: 9\n").encode()),
                          ("50 MB YAML list", b"name: x\nl:\n" + b"- 1\n" * 12_500_000)):
        out[name] = lambda c=content: f.bad_file(c)
    out["manifest [1, 2]"] = f.bad_manifest
    out["config.yaml edited"] = f.edited_config
    out["truncated trials part"] = f.truncated_trials_part
    out["saved agent of another unit"] = f.foreign_agent
    out["truncated eval part"] = f.truncated_eval_part
    out["disk full"] = f.disk_full
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", action="append", help="run only the faults whose names contain one "
                        "of these words (repeatable)")
    args = parser.parse_args()
    console = Console()
    table = Table(title="faults injected into mlrl runs")
    for col in ("fault", "outcome", "what broke"):
        table.add_column(col)
    held = broke = skipped = failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        f = Faults(Path(tmp))
        for name, run in faults(f).items():
            if args.only and not any(w in name for w in args.only):
                continue
            start = time.monotonic()
            try:
                run()
            except Broke as e:
                broke += 1
                table.add_row(name, "[red]broke[/]", str(e))
            except SkipFault as e:
                skipped += 1
                table.add_row(name, "skipped", str(e))
            except Exception as e:          # the harness's own failure, not a promise's
                failed += 1
                table.add_row(name, "[yellow]not run[/]", f"{type(e).__name__}: {e}")
            else:
                held += 1
                table.add_row(name, "held", "")
            console.print(f"{name}: {time.monotonic() - start:.1f} s", highlight=False)
    console.print(table)
    console.print(f"{held} held, {broke} broke" + (f", {skipped} skipped" if skipped else "")
                  + (f", {failed} not run (the script's own error)" if failed else ""))


if __name__ == "__main__":
    main()
