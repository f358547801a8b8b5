"""The small scene's piston stage on LAMMPS (numerics.engine = 'lammps') against LIGGGHTS on the
same bed. The packing stages are LIGGGHTS' for both, so each seed's packing.data is the same file. The
bounds are read from bench/seeds.json (bench/seeds_bench.py, lammps_against_liggghts and moving_lammps:
six seeds other than the test's, LAMMPS over LIGGGHTS - 1 seed by seed, their 99% prediction interval,
tests/helpers/seedbounds.py): the engines agree
on average, and a seed's pair scatters as two chaotic trajectories of a 6 d bed do. This is the spread of
the pair, not a claim of agreement within 5%: a 6 d bed does not resolve that (bench/ENGINES.md)."""
from __future__ import annotations

import hashlib
import json

import pytest

from helpers import run_scene
from helpers.seedbounds import all_positive, bounds

pytestmark = [pytest.mark.liggghts, pytest.mark.lammps, pytest.mark.slow]


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def lammps_run(small_scene_file, tmp_path_factory):
    """The small scene's piston stage on LAMMPS (text frames)."""
    return run_scene(small_scene_file.read_text() + '\n[numerics]\nengine = "lammps"\n',
                     tmp_path_factory.mktemp("lammps"), "small_lammps")


def test_lammps_presses_the_same_bed_to_the_same_physics(small_run, lammps_run):
    out, a, _ = small_run
    run = lammps_run
    b = json.loads((run / "summary.json").read_text())
    assert b["piston_engine"] == "lammps" and b["piston_engine_version"] and a["piston_engine"] == "liggghts"
    assert _sha(run / "packing" / "packing.data") == _sha(out / "packing" / "packing.data")
    # the budgets close on LAMMPS' piston power and wall forces (the energy residual is 0 by construction in a
    # dissipative run: only its momentum counterpart is a check)
    assert b["stable"]
    assert b["stability"]["momentum_residual_max"] < bounds("moving_lammps", "_momentum_residual_max")[1]
    # the target load is reached in the same block of thermo steps, or the next (every seed: within one)
    every = int(run.joinpath("inputs", "in.piston").read_text().split("thermo_every")[1].split()[1])
    assert abs(b["steps"]["piston"] - a["steps"]["piston"]) <= 2 * every

    for key in ("piston_stress_final_pa", "mu_mobilised", "K", "friction_length_fit_m"):
        lo, hi = bounds("lammps_against_liggghts", f"{key}_rel_diff")
        assert lo < b[key] / a[key] - 1.0 < hi, key
    # and LAMMPS' own friction-length error, positive at every seed as LIGGGHTS' is
    assert all_positive("moving_lammps", "friction_length_rel_error")
    assert 0.0 < b["friction_length_rel_error"] < bounds("moving_lammps", "friction_length_rel_error")[1]


def test_lammps_binary_frames_give_the_same_analysis_bit_for_bit(lammps_run, small_scene_file, tmp_path):
    """output.dump_format = 'binary' on LAMMPS: its dump.<step>.bin frames (today's format, which names its own
    columns) give the text frames' profiles byte for byte and their fit number for number."""
    text = small_scene_file.read_text().replace("fit_frames = 2", 'fit_frames = 2\ndump_format = "binary"')
    b = run_scene(text + '\n[numerics]\nengine = "lammps"\n', tmp_path, "small_lammps_bin", "--packing", lammps_run)
    a = json.loads((lammps_run / "summary.json").read_text())
    assert sorted(p.suffix for p in (b / "dumps").iterdir()) == [".bin"] * a["frames"] + [".txt"]   # + columns.txt
    assert (b / "profiles.csv").read_bytes() == (lammps_run / "profiles.csv").read_bytes()
    binary = json.loads((b / "summary.json").read_text())
    for key in ("friction_length_fit_m", "K", "mu_mobilised"):
        assert binary[key] == a[key], key


def test_a_held_lammps_piston_stands_still_and_the_wall_stops_sliding(lammps_run, small_scene_file, tmp_path):
    """piston.hold_frames on LAMMPS: the displacement is frozen where the target stopped the piston, the hold
    starts where LAMMPS' moving run stopped, and, held against that run, K barely moves and the wall shear
    relaxes, within the LIGGGHTS seeds' 99% interval of the same bed (bench/seeds.json 'held_against_moving')."""
    import numpy as np

    import tubedem
    from helpers.seedbounds import stats

    text = small_scene_file.read_text().replace("target_stress_pa = 1.0e6", "target_stress_pa = 1.0e6\nhold_frames = 5")
    run = tubedem.open_run(run_scene(text.replace("fit_frames = 2", "fit_frames = 5") + '\n[numerics]\nengine = "lammps"\n',
                                     tmp_path, "small_held_lammps", "--packing", lammps_run))
    moving = json.loads((lammps_run / "summary.json").read_text())
    s = run.summary
    held = run.profiles.step > s["piston_held_from_step"]
    assert held.sum() == 5 and np.ptp(run.piston_z_m[held]) == 0.0
    assert s["piston_held_from_step"] == int(tubedem.open_run(lammps_run).profiles.step.max())
    lo, hi = bounds("held_against_moving", "K_ratio_minus_1")
    assert lo < s["K"] / moving["K"] - 1 < hi
    assert stats("held_against_moving", "mu_mobilised_change_over_mu_w")["max"] < 0
    lo, hi = bounds("held_against_moving", "mu_mobilised_change_over_mu_w")
    assert lo < (s["mu_mobilised"] - moving["mu_mobilised"]) / s["mu_w"] < min(hi, 0.0)


def test_lammps_heats_the_wall_as_liggghts_does(small_run, tmp_path):
    """output.wall_heating on both engines, the same bed: LAMMPS' frictional power at the wall (inputs/inc.heating
    on fix tube's contacts), the largest flux and the wall's temperature rise over LIGGGHTS', each within the 99%
    interval of six other seeds' pairs (bench/seeds.json 'heating_lammps_against_liggghts')."""
    from helpers.scenes import HEATING_SCENE

    for side in ("liggghts", "lammps"):
        (tmp_path / side).mkdir()
    bed = ("--packing", small_run[0])           # both press the small run's bed (the seeds bench packed its own)
    a = json.loads((run_scene(HEATING_SCENE, tmp_path / "liggghts", "heating", *bed) / "summary.json").read_text())
    b_dir = run_scene(HEATING_SCENE + '\n[numerics]\nengine = "lammps"\n', tmp_path / "lammps", "heating_lammps", *bed)
    b = json.loads((b_dir / "summary.json").read_text())
    assert b["piston_engine"] == "lammps" and b["wall_frictional_power_final_w"] > 0
    for key in ("wall_frictional_power_final_w", "wall_heat_flux_max_w_m2", "wall_temperature_rise_max_k"):
        lo, hi = bounds("heating_lammps_against_liggghts", f"{key}_rel_diff")
        assert lo < b[key] / a[key] - 1.0 < hi, key
