"""A killed piston stage, resumed from its newest restart file, gives the profiles of an
uninterrupted run within the run-to-run spread: the 99% prediction interval's half-width of the
small scene's seeds (bench/seeds.json 'moving', six seeds other than the test's; tests/helpers/seedbounds.py)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from helpers import ROOT, SMALL_SCENE, run_cli
from helpers.runprocs import run_processes, wait_until
from helpers.seedbounds import bounds
from tubedem.io.logs import read_log

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]


def test_killed_run_resumes_from_its_restart_file(tmp_path, small_run):
    _, reference, _ = small_run
    scene = tmp_path / "restartable.toml"
    scene.write_text(SMALL_SCENE.replace("frames = 60", "frames = 60\nrestart_every_frames = 10"))
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "tubedem.cli", "run", str(scene), "--out", str(out)], cwd=ROOT,
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while time.time() - t0 < 300 and proc.poll() is None:
        if len(list((out / "restart").glob("piston.*.restart")) if (out / "restart").is_dir() else []) >= 2:
            break
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    for pid, _ in run_processes(out):    # the engine has a session of its own: it dies with tubedem, else here
        os.kill(pid, signal.SIGKILL)
    wait_until(lambda: not run_processes(out), 30, "the killed run's engine to end")
    assert not (out / "summary.json").exists(), "the run finished before it could be killed"
    newest = max(int(p.name.split(".")[1]) for p in (out / "restart").glob("piston.*.restart"))

    resumed = run_cli("run", scene, "--out", out, "--resume")
    assert resumed.returncode == 0, resumed.stderr[-1500:]
    s = json.loads((out / "summary.json").read_text())
    log = read_log(out / "logs" / "log.piston_resume")
    assert int(log.runs[0]["Step"][0]) == newest          # it went on from the restart step
    assert s["stable"] and s["stability"]["momentum_residual_max"] < 0.02

    # a restart re-evaluates the contacts, so the resumed run is another trajectory of the same bed: it must
    # stay within the spread of the seeds (half the prediction interval's width), not bit for bit
    for key in ("friction_length_fit_m", "K", "mu_mobilised"):
        lo, hi = bounds("moving", key)
        assert abs(s[key] - reference[key]) <= 0.5 * (hi - lo), key


def test_resume_without_restart_files_is_refused(small_run, small_scene_file):
    out, _, _ = small_run
    proc = run_cli("run", small_scene_file, "--out", out, "--resume")
    assert proc.returncode == 2 and "nothing to resume" in proc.stderr and "Traceback" not in proc.stderr
