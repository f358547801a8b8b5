"""The small scene's piston stage on LAMMPS (numerics.engine = 'lammps') against LIGGGHTS on the
same bed. Over 6 seeds (15485863 + 1000 k; the packing stages are LIGGGHTS' for both, so each seed's
packing.data is the same file), LAMMPS - LIGGGHTS, relative, seed by seed: l_fit -1.6% +- 5.6%,
K +1.0% +- 6.6%, mu_mob -1.2% +- 2.4%, the final piston stress +1.0% +- 2.6%; the engines agree on
average and a seed's pair scatters as two chaotic trajectories of a 6 d bed do. Bounds: |mean| + 3 sd."""
from __future__ import annotations

import hashlib
import json

import pytest

from conftest import run_scene
from tubedem.engines.lammps import lammps_executable

pytestmark = [pytest.mark.liggghts,
              pytest.mark.skipif(lammps_executable() is None, reason="the lammps wheel is not installed (make setup)")]


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_lammps_presses_the_same_bed_to_the_same_physics(small_run, small_scene_file, tmp_path):
    out, a, _ = small_run
    run = run_scene(small_scene_file.read_text() + '\n[numerics]\nengine = "lammps"\n', tmp_path, "small_lammps")
    b = json.loads((run / "summary.json").read_text())
    assert b["piston_engine"] == "lammps" and b["piston_engine_version"] and a["piston_engine"] == "liggghts"
    assert _sha(run / "packing" / "packing.data") == _sha(out / "packing" / "packing.data")
    # the budgets close on LAMMPS' piston power and wall forces: energy residual 0 on every seed,
    # momentum 4.8e-7 +- 2.3e-7 of the piston impulse
    assert b["stable"] and b["stability"]["energy_residual_max"] == 0.0
    assert b["stability"]["momentum_residual_max"] < 1.2e-6
    # the target load is reached in the same block of thermo steps, or the next (every seed: within one)
    every = int(run.joinpath("inputs", "in.piston").read_text().split("thermo_every")[1].split()[1])
    assert abs(b["steps"]["piston"] - a["steps"]["piston"]) <= 2 * every

    def rel(key):
        return b[key] / a[key] - 1.0

    assert abs(rel("piston_stress_final_pa")) < 0.087       # 0.010 + 3 x 0.026
    assert abs(rel("mu_mobilised")) < 0.084                 # 0.012 + 3 x 0.024
    assert abs(rel("K")) < 0.21                             # 0.010 + 3 x 0.066
    assert abs(rel("friction_length_fit_m")) < 0.184        # 0.016 + 3 x 0.056
    # and LAMMPS' own friction-length error: 0.142 +- 0.085 over the 6 seeds
    assert abs(b["friction_length_rel_error"]) < 0.40
