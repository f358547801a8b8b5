"""A piston that backs out (piston.unload) on a small glass bed: the face is tracked through the
reversal (no grain above it, the budgets close), the bed gives back the elastic energy it stored, and
the compaction law gains its unloading branch. Bounds read from bench/seeds.json ('unload': six seeds
other than the test's, 15486863 + 1000 k, 634 grains pressed to 5 MPa and unloaded; bench/seeds_bench.py),
their 99% prediction interval (tests/helpers/seedbounds.py), one-sided where the physics is."""
from __future__ import annotations

import csv
import re

import numpy as np
import pytest

from helpers import run_scene
from helpers.scenes import UNLOAD_SCENE
from helpers.seedbounds import bounds

pytestmark = pytest.mark.liggghts

ENGINES = [pytest.param("liggghts", id="liggghts"),
           pytest.param("lammps", id="lammps", marks=[pytest.mark.lammps])]


@pytest.mark.parametrize("engine", ENGINES)
def test_an_unloaded_bed_gives_back_its_elastic_energy(tmp_path, engine):
    """On either engine's piston stage (LAMMPS freezes and turns back its piston's displacement; the bounds are
    the LIGGGHTS seeds', the same bed's physics)."""
    import tubedem
    from tubedem.study.law import measure_law

    text = UNLOAD_SCENE + ('\n[numerics]\nengine = "lammps"\n' if engine == "lammps" else "")
    run = tubedem.open_run(run_scene(text, tmp_path, "unload"))
    assert run.summary["piston_engine"] == engine
    s = run.summary
    assert s["stability"]["stable"], s["stability"]["violations"]      # no grain beyond the face on the way out
    rev = s["piston_reversed_from_step"]
    out = run.profiles.step > rev
    assert out.sum() >= bounds("unload", "_frames_out")[0]
    log = (run.path / "logs" / "log.piston").read_text()
    end = float(re.search(r"^tubedem: piston unloaded at step \d+ with piston force (\S+) N", log, re.M).group(1))
    assert end < 0.01 * 5.0e6 * np.pi * 0.004**2
    assert run.piston_z_m[-1] > run.piston_z_m[~out][-1]                # the face has backed out

    rows = list(csv.DictReader(open(run.path / "instruments.csv")))
    step = np.array([int(r["step"]) for r in rows])
    work = np.array([float(r["piston_work_j"]) for r in rows])
    u_el = np.array([float(r["elastic_energy_j"]) for r in rows])
    i = np.nonzero(step <= rev)[0][-1]
    returned = (work[i] - work[-1]) / work[i]
    # the bed pushes the piston back with the Hertz energy it held, never more than it stored at the turn
    # (energy: one-sided), and almost none is left
    lo, hi = bounds("unload", "_work_returned")
    assert lo < returned < min(hi, u_el[i] / work[i])
    lo, hi = bounds("unload", "_elastic_over_work_at_turn")
    assert lo < u_el[i] / work[i] < min(hi, 1.0)
    assert u_el[-1] / u_el[i] < bounds("unload", "_elastic_left_share")[1]

    un = measure_law([run])["unloading"]
    # a Hertz bed pressed from a dense start gives back its compaction (the seeds keep -0.04 to +0.10 of it)
    lo, hi = bounds("unload", "_compaction_kept")
    assert lo < un["compaction_kept"] < hi
    assert un["end_solid_fraction"] < un["reversal_solid_fraction"]
