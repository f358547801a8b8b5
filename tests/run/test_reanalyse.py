"""tubedem report --reanalyse makes a run's measurements again from its own files: the same numbers."""
from __future__ import annotations

import json
import shutil

import pytest

from helpers import run_cli


def _comparable(s: dict) -> dict:
    """The summary without what a second analysis pass cannot repeat: its own wall time and cost shares."""
    s = json.loads(json.dumps(s))
    s["stage_wall_time_s"].pop("analysis", None)
    st = s.get("stability") or {}
    st.pop("cost_s", None)
    st.pop("cost_over_piston_stage", None)
    return s


@pytest.mark.liggghts
def test_reanalysis_repeats_the_measurements(small_run, tmp_path):
    out, summary, _ = small_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    before = (copy / "profiles.csv").read_bytes()
    proc = run_cli("report", copy, "--reanalyse")
    assert proc.returncode == 0, proc.stderr[-2000:]
    again = json.loads((copy / "summary.json").read_text())
    assert _comparable(again) == _comparable(summary)
    assert (copy / "profiles.csv").read_bytes() == before
    assert (copy / "instruments.csv").read_text() == (out / "instruments.csv").read_text()
    # the thermo interval comes from the run's state, not back from its rendered script
    import re
    state = json.loads((copy / "packing" / "state.json").read_text())
    script = (copy / "inputs" / "in.piston").read_text()
    assert state["facts"]["thermo_every"] == int(re.search(r"^variable\s+thermo_every\s+index\s+(\d+)", script, re.M).group(1))
    (copy / "inputs" / "in.piston").write_text(script.replace("thermo_every", "thermo_interval"))
    proc = run_cli("report", copy, "--reanalyse")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert _comparable(json.loads((copy / "summary.json").read_text())) == _comparable(summary)


def test_reanalysis_refuses_what_is_not_a_finished_run(tmp_path):
    proc = run_cli("report", tmp_path, "--reanalyse")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "not a finished run" in proc.stderr
