"""Every JSON file tubedem writes is strict JSON: a non-finite number is null, never NaN or Infinity,
and the readers take null as "not measured"."""
from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

from helpers import run_cli
from helpers import ROOT
from tubedem.io.atomic import as_number, json_text, jsonable, write_json_atomic
from tubedem.study.accuracy.runner import run_metrics


def strict(text: str):
    """``text`` parsed as strict JSON: NaN, Infinity and -Infinity are refused."""
    def refuse(token):
        raise ValueError(f"not strict JSON: {token}")
    return json.loads(text, parse_constant=refuse)


def test_strict_parser_refuses_what_json_dumps_writes_by_default():
    with pytest.raises(ValueError, match="NaN"):
        strict(json.dumps({"x": float("nan")}))
    with pytest.raises(ValueError, match="Infinity"):
        strict(json.dumps([float("inf")]))


def test_non_finite_values_are_written_as_null(tmp_path):
    summary = {"phi0": 0.55, "n_particles": np.int64(594), "stable": np.bool_(True), "scene": "small",
               "piston_mach": float("inf"), "bed_wave_speed_m_s": float("nan"), "dip": -math.inf,
               "K": np.float64("nan"), "mu": np.float32(0.25), "c": np.float32("inf"),
               "K_ci95": (math.nan, 0.5), "profile": np.array([1.5, np.nan, np.inf]),
               "counts": np.array([[1, 2], [3, 4]]), "nested": {"deep": [{"x": np.nan}], np.int64(3): "three"},
               "time_to_melt_s": None}
    path = write_json_atomic(tmp_path / "summary.json", summary, indent=2)
    text = path.read_text()
    assert text.endswith("}\n") and "NaN" not in text and "Infinity" not in text
    back = strict(text)
    assert back == {"phi0": 0.55, "n_particles": 594, "stable": True, "scene": "small", "piston_mach": None,
                    "bed_wave_speed_m_s": None, "dip": None, "K": None, "mu": 0.25, "c": None, "K_ci95": [None, 0.5],
                    "profile": [1.5, None, None], "counts": [[1, 2], [3, 4]],
                    "nested": {"deep": [{"x": None}], "3": "three"}, "time_to_melt_s": None}
    assert type(jsonable(np.float64(2.5))) is float and type(jsonable(np.int32(7))) is int
    assert list(tmp_path.iterdir()) == [path]                 # no temporary file left beside it


def test_a_value_the_writer_cannot_convert_raises(tmp_path):
    with pytest.raises(TypeError):
        json_text({"x": object()})
    with pytest.raises(ValueError, match="Out of range float"):         # what default= returns is checked too
        json_text({"x": object()}, default=lambda o: float("nan"))
    with pytest.raises(TypeError):
        write_json_atomic(tmp_path / "bad.json", {"x": {1, 2}})
    assert not list(tmp_path.iterdir())


def test_null_reads_back_as_not_measured():
    assert math.isnan(as_number(None)) and math.isnan(as_number(True)) and math.isnan(as_number("1.0"))
    assert as_number(3) == 3.0 and as_number(-0.5) == -0.5
    s = {"stage_wall_time_s": {"pour": 1.0, "piston": 2.0, "analysis": None}, "steps": {"piston": 1000},
         "n_particles": 500, "timestep_s": 1e-7, "piston_speed_m_s": 0.1, "delta_m": 0.0015,
         "friction_length_fit_m": None, "friction_length_theory_m": 0.0107, "friction_length_rel_error": None,
         "wave_speed_m_s": None, "stability": {"energy_residual_max": None, "contact_step_max": 0.3,
                                               "cost_over_piston_stage": {"frame_instruments": 0.02}}}
    m = run_metrics(s)
    assert math.isnan(m["friction_length_fit_m"]) and math.isnan(m["friction_length_rel_error"])
    assert math.isnan(m["wave_speed_m_s"]) and math.isnan(m["energy_residual_max"])
    assert m["friction_length_theory_m"] == 0.0107 and m["contact_step_max"] == 0.3 and m["wall_total_s"] == 3.0


def _json_files(run_dir):
    return sorted([*run_dir.rglob("*.json"), run_dir / ".tubedem-run"])


@pytest.mark.liggghts
def test_a_runs_json_files_are_strict(small_run):
    out, summary, proc = small_run
    files = _json_files(out)
    assert {f.relative_to(out).as_posix() for f in files} >= {"summary.json", "packing/packing.json",
                                                              "packing/state.json", ".tubedem-run"}
    for f in files:
        strict(f.read_text())
    assert strict(proc.stdout)["n_particles"] == summary["n_particles"] > 0


@pytest.mark.liggghts
def test_non_finite_measurements_are_null_and_the_report_reads_them(small_run, tmp_path, monkeypatch):
    """The small run analysed again with no bootstrap interval (too few loaded slices) and no wave
    speed (a flat stress-stroke curve): the branches that measure NaN."""
    import tubedem.run.measure as measure
    from tubedem.run.reanalyse import reanalyse

    def too_few(*a, **k):
        raise ValueError("too few loaded slices for a bootstrap")

    out, summary, _ = small_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    monkeypatch.setattr(measure, "bootstrap", too_few)
    monkeypatch.setattr(measure.Measurements, "_quasi_static", lambda self: {
        "bed_wave_speed_m_s": float("nan"), "piston_mach": float("inf"), "dynamic_stress_ratio": float("nan")})
    again = reanalyse(copy)
    assert again["K_ci95"] == [None, None] and again["piston_mach"] is None        # as summary.json holds it
    for f in _json_files(copy):
        strict(f.read_text())
    s = strict((copy / "summary.json").read_text())
    assert s == again
    assert s["friction_length_fit_ci95_m"] == [None, None] and s["bed_wave_speed_m_s"] is None
    assert s["K"] == summary["K"] and math.isfinite(s["K"])                       # the fit itself is unchanged
    proc = run_cli("report", copy)
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = (copy / "report.md").read_text()
    assert f"| lateral stress ratio K (wall normal / axial) | {summary['K']:.3f} |" in report    # no interval
    assert "bed wave speed" not in report and "piston Mach" not in report                       # not measured
    proc = run_cli("compare", copy, out)        # the printed comparison: strict too, the unknown spread null
    assert proc.returncode == 0, proc.stderr[-2000:]
    k = strict(proc.stdout)["quantities"]["K"]
    assert k["a"]["spread"] is None and k["within_combined_spread"] is None and k["rel_difference"] == 0.0
    assert k["b"]["spread"] == pytest.approx((summary["K_ci95"][1] - summary["K_ci95"][0]) / 3.92)


def test_json_is_written_only_through_the_strict_writer():
    """No module, bench or postproc script calls json.dump(s) for what it writes: only the strict
    writer of io/atomic.py does (a scene's hash, a TOML string and a deep copy are no JSON output)."""
    import re
    from pathlib import Path

    root = ROOT
    allowed = {"python/tubedem/io/atomic.py": 1, "python/tubedem/study/accuracy/identity.py": 1,
               "python/tubedem/scenetext.py": 1, "python/tubedem/run/shared_packing.py": 1}     # a scene's packing key
    found = {}
    for path in [*(root / "python" / "tubedem").rglob("*.py"), *(root / "bench").glob("*.py"),
                 *(root / "postproc").glob("*.py")]:
        text = re.sub(r"json\.loads\(json\.dumps\(", "", path.read_text())      # deep copies
        if n := len(re.findall(r"\bjson\.dumps?\(", text)):
            found[path.relative_to(root).as_posix()] = n
    assert found == allowed
