"""Parameter sweeps: one scene run over values of any scene keys and packing seeds, J runs at a time.

The experiment behind a Hugoniot (Borg & Vogler section 3.3: Us against up over piston speeds), a
mobilisation map (wall friction against mu_w, mu_p, D/d) or a regime diagram: every point of the
Cartesian product of the swept values, for each seed, is its own run directory ``DIR/runs/<label>``,
run as ``tubedem run`` in a subprocess. Points are validated (the scene schema) before anything runs;
a point whose run directory already holds a summary.json is not run again, so an interrupted sweep
resumes; Ctrl-C or SIGTERM cancels the points not started and ends the running ones (each leaves its
FAILED), and sweep.csv is written with what finished. The runs go through an executor: anything with
``submit(fn, *args) -> future`` whose ``result()`` waits, as ``concurrent.futures`` executors and a
``dask.distributed.Client`` are, so the same sweep runs on local processes or on a cluster.
"""
from __future__ import annotations

import copy
import csv
import io
import itertools
import json
import math
import os
import subprocess
import sys
import threading
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from tubedem.analysis.friction_error import seed_interval
from tubedem.errors import SceneError, UserInputError, value_range
from tubedem.io.summary import failed_first_line
from tubedem.io.atomic import write_text_atomic
from tubedem.scene import SCHEMA, from_dict
from tubedem.scenetext import SEED_STEP, set_key, toml_text

KEYS = {k.path: k for k in SCHEMA}
STATUSES = ("done", "unstable", "failed", "skipped")


class SweepInputError(UserInputError):
    """A sweep option that cannot be used; one line naming the option and what is allowed."""


@dataclass
class SweepPoint:
    """One run of the sweep: the swept keys' values, the packing seed and the scene file text."""

    values: dict[str, object]
    seed: int
    label: str
    scene_text: str
    status: str = "pending"
    summary: dict = field(default_factory=dict)
    wall_s: float = math.nan
    error: str = ""


def parse_values(key: str, text: str) -> list:
    """The comma-separated values of ``--values`` for ``key``, typed as the schema types the key."""
    if key not in KEYS:
        import difflib
        near = difflib.get_close_matches(key, KEYS, n=1)
        raise SweepInputError(f"--param {key}: not a scene key" + (f" (did you mean {near[0]!r}?)" if near else "")
                              + "; allowed: the keys of `tubedem schema`")
    kind = KEYS[key].type
    out = []
    for item in (t.strip() for t in text.split(",")):
        try:
            if kind is bool:
                if item.lower() not in ("true", "false"):
                    raise ValueError
                out.append(item.lower() == "true")
            else:
                out.append(kind(item))
        except ValueError:
            raise SweepInputError(f"--values {text!r} for --param {key}: {item!r} is not {KEYS[key].allowed()}") from None
    if not out or len(set(out)) != len(out):
        raise SweepInputError(f"--values {text!r} for --param {key}: give distinct values, comma-separated")
    return out


def _label(values: dict, seed: int) -> str:
    def fmt(v):
        return f"{v:g}" if isinstance(v, float) else str(v).lower()
    parts = [f"{k.split('.')[-1]}={fmt(v)}" for k, v in values.items()]
    return "_".join(parts + [f"seed={seed}"]).replace("/", "-")


def plan(scene_path: str | os.PathLike, grid: dict[str, list], seeds: int, fixed: dict | None = None) -> list[SweepPoint]:
    """Every point of the grid for ``seeds`` packing seeds (the scene's, + 1000, + 2000, ...),
    each validated by the scene schema before anything runs; ``fixed`` scene keys (the command
    line's --np and --engine) are set in every point without naming it."""
    path = Path(scene_path)
    try:
        base = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SweepInputError(f"scene file {path}: not found") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise SweepInputError(f"scene file {path}: cannot be read as TOML ({exc.__class__.__name__})") from None
    if not 1 <= seeds <= 1000:
        raise SweepInputError(f"--seeds {seeds}: must be {value_range('an integer', 1, 1000)}")
    if "scene.seed" in grid and seeds > 1:
        raise SweepInputError("--seeds with --param scene.seed: sweep the seed one way, not both")
    for key, v in (fixed or {}).items():
        if key in grid:
            raise SweepInputError(f"--param {key}: also set by --np or --engine; allowed: one of the two")
        set_key(base, key, v)
    first = from_dict(base, source=str(path))
    points = []
    for combo in itertools.product(*grid.values()):
        values = dict(zip(grid, combo))
        for k in range(seeds):
            d = copy.deepcopy(base)
            for key, v in values.items():
                set_key(d, key, v)
            seed = int(values.get("scene.seed", first.scene.seed + SEED_STEP * k))
            set_key(d, "scene.seed", seed)
            try:
                from_dict(d, source=str(path))
            except SceneError as exc:
                raise SweepInputError(f"sweep point {values}: {exc}") from None
            points.append(SweepPoint(values, seed, _label(values, seed), toml_text(d)))
    return points


def _run_point(point: SweepPoint, run_dir: str, command: list[str], donor=None) -> SweepPoint:
    """Run one point as ``tubedem run`` (in a subprocess of its own) unless it already finished; ``donor()``
    names a run whose bed it may press (``--packing``), or None."""
    out = Path(run_dir)
    summary_file = out / "summary.json"
    if summary_file.is_file():
        point.summary = json.loads(summary_file.read_text())
        # a finished point keeps its verdict on a resumed sweep: an unstable run is not counted as done
        point.status = "unstable" if point.summary.get("stable") is False else "skipped"
        return point
    scene_file = Path(str(out) + ".toml")
    first = failed_first_line(out)
    if first is not None and scene_file.is_file() and scene_file.read_text() == point.scene_text:
        if first.startswith(DETERMINISTIC_FAILURES):
            # the same scene and seed cannot pack on a second try either: not run again (delete the run
            # directory to try anyway); an interrupted or crashed point is
            point.status, point.error = "failed", first
            return point
    scene_file.write_text(point.scene_text)
    t0 = time.perf_counter()
    # started and registered at once, under the lock stop_running takes: a run whose child exists
    # before Popen returns is never missed by a Ctrl-C, and none starts after it
    with _LOCK:
        if _STOPPING.is_set():
            point.status, point.error = "failed", "the sweep was stopped"
            return point
        source = donor() if donor is not None else None
        proc = subprocess.Popen([*command, "run", str(scene_file), "--out", str(out), "--quiet", "--no-progress",
                                 *(["--packing", str(source)] if source else [])],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        _RUNNING.add(proc)
    try:
        _, stderr = proc.communicate()
    finally:
        _RUNNING.discard(proc)
    point.wall_s = time.perf_counter() - t0
    if summary_file.is_file():
        point.summary = json.loads(summary_file.read_text())
        point.status = "done" if proc.returncode == 0 else "unstable"
    else:
        point.status = "failed"
        point.error = (stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
    return point


DETERMINISTIC_FAILURES = ("PackingError:",)     # FAILED first lines that the same inputs give again

_RUNNING: set[subprocess.Popen] = set()        # the runs this process started (local executors)
_LOCK = threading.Lock()                        # a run's start and registration, against stop_running
_STOPPING = threading.Event()                   # set by stop_running: no further run starts


def finished_run_dirs(sweep_dir: str | os.PathLike) -> list[Path]:
    """The run directories of ``sweep_dir/sweep.csv`` whose status is done or skipped (finished and
    not flagged), in the file's order; a UserInputError when there is no readable sweep.csv."""
    root = Path(sweep_dir)
    try:
        with open(root / "sweep.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, UnicodeDecodeError, csv.Error):
        raise UserInputError(f"sweep directory {root}: no sweep.csv (allowed: the --out of `tubedem sweep`)") from None
    return [root / r["run_dir"] for r in rows if r.get("status") in ("done", "skipped") and r.get("run_dir")]


def stop_running(grace_s: float = 30.0) -> None:
    """SIGTERM to every run this process started, then wait for each (it writes its FAILED); no
    run starts after it."""
    with _LOCK:
        _STOPPING.set()
        running = list(_RUNNING)
    for proc in running:
        proc.terminate()
    deadline = time.monotonic() + grace_s
    for proc in running:
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()


# the quantities seeds.csv gives with their interval over seeds
SEED_QUANTITIES = ("friction_length_fit_m", "friction_length_theory_m", "friction_length_rel_error",
                   "friction_length_mobilised_rel_error", "K", "mu_mobilised", "phi0", "wave_speed_m_s",
                   "wave_sigma_zz_behind_pa", "wave_solid_fraction_behind", "piston_force_final_n")


@dataclass
class Sweep:
    """The points of a sweep and where they run; ``run(executor)`` runs them and writes sweep.csv."""

    points: list[SweepPoint]
    out: Path
    command: list[str] = field(default_factory=lambda: [sys.executable, "-m", "tubedem.cli"])
    share_packing: bool = False     # a point presses the bed an earlier point of the same packing built

    def _donor(self, point: SweepPoint, keys: dict, finished: set):
        """The finder of a packing of the same bed as ``point`` (tubedem.run.shared_packing) among the points this
        sweep has seen finish (``finished``: labels, filled under _LOCK), for its run; None without sharing."""
        if not self.share_packing:
            return None
        from tubedem.run.shared_packing import packing_key

        key = keys[point.label]
        others = [p.label for p in self.points if p is not point and keys[p.label] == key]

        def find():
            for label in others:
                d = self.out / "runs" / label
                if label in finished and (d / "packing" / "state.json").is_file():
                    try:
                        if packing_key((d / "inputs" / "scene.toml").read_text()) == key:
                            return d
                    except (OSError, ValueError):
                        continue
            return None
        return find

    def run(self, executor=None, jobs: int = 1, echo=None) -> list[SweepPoint]:
        echo = echo or (lambda msg: None)
        (self.out / "runs").mkdir(parents=True, exist_ok=True)
        own = executor is None
        _STOPPING.clear()
        executor = executor or ThreadPoolExecutor(max_workers=jobs)
        futures = {}
        finished: set[str] = set()          # the points whose runs ended finished in this sweep: packings to share
        keys = {}
        if self.share_packing:
            from tubedem.run.shared_packing import packing_key

            keys = {p.label: packing_key(p.scene_text) for p in self.points}

        def run_one(p):
            done = _run_point(p, str(self.out / "runs" / p.label), self.command, self._donor(p, keys, finished))
            if done.status in ("done", "skipped"):
                with _LOCK:
                    finished.add(p.label)
            return done
        try:
            for p in self.points:
                # a packing is shared through this process's threads; another executor (dask) runs each point alone
                futures[executor.submit(run_one, p) if own else
                        executor.submit(_run_point, p, str(self.out / "runs" / p.label), self.command)] = p
            for n, (fut, p) in enumerate(futures.items(), start=1):
                done = fut.result()
                p.status, p.summary, p.wall_s, p.error = done.status, done.summary, done.wall_s, done.error
                echo(f"[sweep] {n}/{len(futures)} {p.label}: {p.status}" + (f" ({p.error})" if p.error else ""))
        except BaseException:
            for fut in futures:
                fut.cancel()
            stop_running()
            raise
        finally:
            if own:
                executor.shutdown(wait=True, cancel_futures=True)
            self.write_csv()
        return self.points

    def write_csv(self) -> Path:
        """sweep.csv: one row per point with its values, seed, run directory, status and the summary's numbers."""
        keys = list(self.points[0].values) if self.points else []
        fixed = {*keys, "seed", "run_dir", "status", "wall_s", "error"}
        numbers = sorted({k for p in self.points for k, v in p.summary.items()
                          if isinstance(v, (int, float)) and not isinstance(v, bool) and k not in fixed})
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([*keys, "seed", "run_dir", "status", "wall_s", "error", *numbers])
        for p in self.points:
            w.writerow([*(p.values[k] for k in keys), p.seed, f"runs/{p.label}", p.status,
                        "" if math.isnan(p.wall_s) else f"{p.wall_s:.3f}", p.error,
                        *("" if p.summary.get(k) is None else repr(p.summary[k]) for k in numbers)])
        path = self.out / "sweep.csv"
        write_text_atomic(path, buf.getvalue())
        self.write_seed_csv()
        return path

    def write_seed_csv(self) -> Path:
        """seeds.csv: per grid point, the mean over its finished seeds of each headline quantity with
        the standard deviation and the 95% Student-t interval of the mean."""
        keys = list(self.points[0].values) if self.points else []
        groups: dict[tuple, list[SweepPoint]] = {}
        for p in self.points:
            groups.setdefault(tuple(repr(p.values[k]) for k in keys), []).append(p)
        present = [q for q in SEED_QUANTITIES if any(isinstance(p.summary.get(q), (int, float)) for p in self.points)]
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([*keys, "runs", *(f"{q}_{s}" for q in present for s in ("mean", "sd", "ci95_low", "ci95_high"))])
        for pts in groups.values():
            done = [p for p in pts if p.status in ("done", "skipped")]
            row = [*(pts[0].values[k] for k in keys), len(done)]
            for q in present:
                st = seed_interval([p.summary.get(q) for p in done if isinstance(p.summary.get(q), (int, float))])
                row += ["" if math.isnan(st[s]) else repr(st[s]) for s in ("mean", "sd", "ci95_low", "ci95_high")]
            w.writerow(row)
        path = self.out / "seeds.csv"
        write_text_atomic(path, buf.getvalue())
        return path
