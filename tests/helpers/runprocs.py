"""Helpers of the safety tests: the processes of a run directory, file trees, waiting, mounts."""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

from helpers import ROOT


def start_cli(*args, cwd=ROOT) -> subprocess.Popen:
    """``python -m tubedem.cli ...`` in the background (text pipes)."""
    return subprocess.Popen([sys.executable, "-m", "tubedem.cli", *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def run_processes(path: Path) -> list[tuple[int, str]]:
    """The live processes (not zombies) whose working directory is ``path`` or inside it: (pid, name)."""
    root = str(Path(path).resolve())
    found = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cwd = os.readlink(d / "cwd")
            state = (d / "stat").read_text().rsplit(")", 1)[1].split()[0]
            name = (d / "comm").read_text().strip()
        except (OSError, IndexError):
            continue
        if state != "Z" and (cwd == root or cwd.startswith(root + os.sep)):
            found.append((int(d.name), name))
    return found


def wait_until(predicate, timeout_s: float, what: str, proc: subprocess.Popen | None = None):
    """Poll ``predicate`` until it returns a true value (returned); AssertionError after ``timeout_s``
    or when ``proc`` ended first."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        value = predicate()
        if value:
            return value
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the run ended (status {proc.returncode}) before {what}: {proc.stderr.read()[-1500:]}")
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def engine_pid(out: Path) -> int | None:
    """The pid of the LIGGGHTS process running in ``out``, if one runs."""
    return next((pid for pid, name in run_processes(out) if name == "liggghts"), None)


def tree(path: Path) -> dict[str, str]:
    """Every file below ``path``: relative path -> sha256 of its bytes."""
    return {str(p.relative_to(path)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(path).rglob("*")) if p.is_file()}


def _mount(*args) -> bool:
    try:
        return subprocess.run(["mount", *args], capture_output=True).returncode == 0
    except OSError:
        return False


def _umount(path: Path) -> None:
    for _ in range(50):
        if subprocess.run(["umount", str(path)], capture_output=True).returncode == 0:
            return
        time.sleep(0.1)
    subprocess.run(["umount", "-l", str(path)], capture_output=True)
    raise AssertionError(f"{path} stayed busy: a process of the run still holds it")


@contextmanager
def tmpfs(path: Path, size: str):
    """A tmpfs of ``size`` mounted at ``path`` (True), or nothing when this machine does not allow it (False)."""
    path.mkdir(parents=True, exist_ok=True)
    ok = os.geteuid() == 0 and _mount("-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path))
    try:
        yield ok
    finally:
        if ok:
            _umount(path)


@contextmanager
def read_only_bind(path: Path):
    """``path`` bound read-only onto itself (True), or nothing when this machine does not allow it (False)."""
    ok = os.geteuid() == 0 and _mount("--bind", str(path), str(path))
    if ok and not _mount("-o", "remount,bind,ro", str(path)):
        _umount(path)
        ok = False
    try:
        yield ok
    finally:
        if ok:
            _umount(path)
