"""tubedem compare on synthetic run and sweep directories whose numbers are known."""
from __future__ import annotations

import csv
import json
import math

import pytest

from helpers import run_cli
from tubedem import open_run
from tubedem.study.compare import compare, side


def make_run(path, l_fit, ci, us=None, se=None):
    path.mkdir(parents=True)
    s = {"friction_length_fit_m": l_fit, "friction_length_fit_ci95_m": list(ci), "slices": 2}
    if us is not None:
        s |= {"wave_speed_m_s": us, "wave_speed_stderr_m_s": se}
    (path / "summary.json").write_text(json.dumps(s))
    with open(path / "profiles.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["step", "time_s", "z_m", "sigma_zz_pa"])
        for step in (0, 10):
            for z in (0.001, 0.002):
                w.writerow([step, step * 1e-6, z, 1e5 * z * step])
    return path


def make_sweep(path, values):
    path.mkdir(parents=True)
    rows = []
    for k, v in enumerate(values):
        make_run(path / "runs" / f"seed={k}", v, (v, v))
        rows.append({"run_dir": f"runs/seed={k}", "status": "done"})
    with open(path / "sweep.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, ["run_dir", "status"])
        w.writeheader()
        w.writerows(rows)
    return path


def test_single_runs_use_their_own_intervals(tmp_path):
    a = make_run(tmp_path / "a", 0.0100, (0.0096, 0.0104), us=300.0, se=3.0)
    b = make_run(tmp_path / "b", 0.0104, (0.0098, 0.0110), us=330.0, se=4.0)
    r = compare(side(a, open_run), side(b, open_run))
    q = r["quantities"]["friction_length_fit_m"]
    assert q["a"]["spread"] == pytest.approx(0.0008 / 3.92) and q["b"]["spread"] == pytest.approx(0.0012 / 3.92)
    assert q["rel_difference"] == pytest.approx(0.04)
    assert q["combined_spread_rel"] == pytest.approx(math.hypot(0.0008, 0.0012) / 3.92 / 0.0100)
    assert q["within_5_percent"] and q["within_combined_spread"] is False        # 4% > 3.7%
    w = r["quantities"]["wave_speed_m_s"]
    assert w["rel_difference"] == pytest.approx(0.1) and w["combined_spread_rel"] == pytest.approx(5.0 / 300.0)
    assert not w["within_5_percent"] and w["within_combined_spread"] is False
    assert "K" not in r["quantities"]                                             # neither has it


def test_sweeps_are_seeds_and_their_sd_the_yardstick(tmp_path):
    a = make_sweep(tmp_path / "sa", [0.010, 0.011, 0.012])
    b = make_sweep(tmp_path / "sb", [0.0115, 0.0125])
    q = compare(side(a, open_run), side(b, open_run))["quantities"]["friction_length_fit_m"]
    assert q["a"]["n"] == 3 and q["a"]["from"] == "seed sd" and q["a"]["spread"] == pytest.approx(0.001)
    assert q["b"]["spread"] == pytest.approx(math.sqrt(0.5e-6))
    assert q["rel_difference"] == pytest.approx(0.012 / 0.011 - 1)         # 9.1% against a spread of 11.1%
    assert q["within_combined_spread"] is True and q["within_5_percent"] is False


def test_the_command_writes_its_files_and_refuses_what_is_not_a_run(tmp_path):
    a = make_run(tmp_path / "a", 0.0100, (0.0096, 0.0104))
    b = make_run(tmp_path / "b", 0.0101, (0.0096, 0.0106))
    proc = run_cli("compare", a, b, "--out", tmp_path / "cmp")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["quantities"]["friction_length_fit_m"]["within_5_percent"] is True
    assert (tmp_path / "cmp" / "compare.json").is_file() and (tmp_path / "cmp" / "compare.png").stat().st_size > 1000
    (tmp_path / "empty").mkdir()
    proc = run_cli("compare", a, tmp_path / "empty")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert "neither a finished run directory" in proc.stderr
