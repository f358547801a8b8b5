"""End-to-end runs of a small scene on LIGGGHTS: packing, friction length, the run directory."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from tubedem.io.dumps import read_dump
from tubedem.packing.shrink import max_overlap_over_radius
from tubedem.io.datafile import read_data
from helpers import run_scene
from helpers.seedbounds import all_positive, bounds, stats

pytestmark = pytest.mark.liggghts

DUMP_COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius", "mass",
                *[f"c_virial[{i}]" for i in range(1, 7)], *[f"f_force_tube[{i}]" for i in range(1, 4)]]
SUMMARY_KEYS = ["stress_definition", "phi0", "n_particles", "K", "friction_length_fit_m", "friction_length_theory_m",
                "friction_length_rel_error", "stage_wall_time_s", "steps", "mu_w", "mu_p", "tube_diameter_m",
                "particle_diameter_m", "piston_speed_m_s", "youngs_modulus_pa", "timestep_s"]


def test_packing_reaches_phi0_without_overlaps(small_run):
    out, summary, _ = small_run
    radius_tube = 0.5 * summary["tube_diameter_m"]
    # recomputed here from the files, not taken from the summary
    shrunk = read_data(out / "packing" / "shrunk.data")
    lid = summary["bed_length_m"]
    phi = np.sum(4 / 3 * math.pi * shrunk["radius"] ** 3) / (math.pi * radius_tube**2 * lid)
    assert abs(phi - 0.55) < 0.01
    assert abs(np.max(shrunk["z"] + shrunk["radius"]) - lid) < 1e-9
    assert max_overlap_over_radius(shrunk["x"], shrunk["y"], shrunk["z"], shrunk["radius"]) < 0.01
    assert np.all(np.hypot(shrunk["x"], shrunk["y"]) + shrunk["radius"] <= radius_tube * (1 + 1e-3))
    # g(r) from MDAnalysis' InterRDF in packing.json: its first peak at contact (1.025 d on the demo bed)
    rdf = json.loads((out / "packing" / "packing.json").read_text())["radial_distribution"]
    assert 0.95 < rdf["first_peak_r_over_d"] < 1.1 and rdf["first_peak_g"] > 2.0
    start = read_data(out / "packing" / "packing.data")   # after the perturbation: still no overlap
    assert len(start["id"]) == summary["n_particles"]
    assert max_overlap_over_radius(start["x"], start["y"], start["z"], start["radius"]) < 0.01
    assert summary["particle_diameter_m"] == pytest.approx(1e-3, rel=0.05)


def test_friction_length_matches_janssen(small_run):
    """Bounds from the 'moving' seeds of bench/seeds.json (this scene, six seeds other than the test's): their
    99% prediction interval (tests/helpers/seedbounds.py)
    on the quantities themselves and on the error; the error one-sided at zero, as every seed has it positive (the
    wall mobilises less than mu_w, so l_fit is longer than delta/(mu_w K)); Coulomb's limit on mu_mob exact. This
    narrow 6 d bed is the contract test's; the comparison with its interval is tests/run/test_friction_run.py, at 12 d."""
    _, s, _ = small_run
    assert s["friction_length_theory_m"] == pytest.approx(s["delta_m"] / (s["mu_w"] * s["K"]))
    assert all_positive("moving", "friction_length_rel_error")
    assert 0.0 < s["friction_length_rel_error"] < bounds("moving", "friction_length_rel_error")[1]
    for key in ("friction_length_fit_m", "K", "mu_mobilised"):
        lo, hi = bounds("moving", key)
        assert lo < s[key] < hi, key
    lo, hi = bounds("moving", "_mu_ratio")
    assert lo < s["mu_mobilised"] / s["mu_w"] <= 1.0


def test_axial_momentum_balance(small_run):
    _, s, _ = small_run
    # quasi-static: piston force = end-plate force + total wall friction force
    assert s["force_balance_rel_error"] < 0.02
    assert s["piston_force_final_n"] > s["end_plate_force_final_n"] > 0
    assert s["piston_mach"] < 0.01


def test_run_directory_contract(small_run):
    out, summary, proc = small_run
    for name in ["in.pour", "in.perturb", "in.piston", "inc.domain", "inc.materials", "piston.stl",
                 "scene.toml", "run_piston.sh"]:
        assert (out / "inputs" / name).is_file(), name
    for stage in ["pour", "perturb", "piston"]:
        assert "Loop time of" in (out / "logs" / f"log.{stage}").read_text()
    dumps = sorted((out / "dumps").glob("dump.*.txt"))
    assert len(dumps) == summary["frames"] >= 10
    frame = read_dump(dumps[-1])[-1]
    assert list(frame.names) == DUMP_COLUMNS
    assert frame.n_atoms == summary["n_particles"] and not frame.has_nonfinite()
    with open(out / "profiles.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["step", "time_s", "z_m", "solid_fraction", "sigma_zz_pa", "sigma_rr_pa",
                             "pressure_pa", "wall_normal_pa", "wall_shear_pa", "K", "mu_mobilised", "vz_m_s", "mean_flow_flux_pa", "count"]
    assert len(rows) == summary["frames"] * summary["slices"]
    last = [r for r in rows if int(r["step"]) == max(int(r["step"]) for r in rows)]
    assert sum(int(r["count"]) for r in last) == summary["n_particles"]
    for key in SUMMARY_KEYS:
        assert key in summary, key
    assert set(summary["stage_wall_time_s"]) >= {"pour", "perturb", "piston"}
    assert summary["steps"]["piston"] > 0
    for png in ["axial_stress_profiles.png", "axial_stress_map.png"]:
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out / "FAILED").exists()
    assert json.loads((out / ".tubedem-run").read_text())["scene"] == "small"   # tubedem's own directory
    assert "\r" not in proc.stderr          # no progress bar when stderr is not a terminal
    assert [l.split("]")[0] for l in proc.stderr.splitlines() if l.startswith("[")] == \
        ["[pour", "[perturb", "[packing", "[piston"]
    printed = json.loads(proc.stdout)
    assert printed["friction_length_fit_m"] == summary["friction_length_fit_m"]


def test_failed_run_leaves_no_summary(small_scene_file, tmp_path):
    from helpers import run_cli

    scene = tmp_path / "unsettled.toml"
    scene.write_text(small_scene_file.read_text() + "\n[pour]\nmax_time_s = 0.001\n")
    out = tmp_path / "run"
    proc = run_cli("run", scene, "--out", out)
    assert proc.returncode == 2
    assert "pour.max_time_s" in proc.stderr and "Traceback" not in proc.stderr
    assert not (out / "summary.json").exists()
    assert (out / "FAILED").read_text().startswith("PackingError: scene key pour.max_time_s")


def test_binary_frames_give_the_same_analysis_bit_for_bit(small_run, small_scene_file, tmp_path):
    """output.dump_format = 'binary': LIGGGHTS writes dump.<step>.bin (8-byte doubles, no text) and the
    same scene's profiles and fit are those of the text frames, byte for byte."""
    out, summary, _ = small_run
    b = run_scene(small_scene_file.read_text().replace("fit_frames = 2", 'fit_frames = 2\ndump_format = "binary"'),
                  tmp_path, "small_bin", "--packing", out)
    assert sorted(p.suffix for p in (b / "dumps").iterdir()) == [".bin"] * summary["frames"] + [".txt"]  # + columns.txt
    assert (b / "profiles.csv").read_bytes() == (out / "profiles.csv").read_bytes()
    binary = json.loads((b / "summary.json").read_text())
    for key in ("friction_length_fit_m", "K", "mu_mobilised", "friction_length_fit_ci95_m"):
        assert binary[key] == summary[key], key
    assert binary["stability"]["max_overlap_over_radius"] == summary["stability"]["max_overlap_over_radius"]
    text_bytes = sum(p.stat().st_size for p in (out / "dumps").iterdir())
    bin_bytes = sum(p.stat().st_size for p in (b / "dumps").iterdir())
    assert bin_bytes < 0.6 * text_bytes           # 8 bytes a value against about 20 characters


def test_a_held_piston_stands_still_and_the_wall_stops_sliding(small_run, small_scene_file, tmp_path):
    """piston.hold_frames: once at the target load the piston stays put for that many frames. Bounds from
    bench/seeds.json, read here: the held runs and their pairs with the moving run of the same seed, six seeds
    other than the test's (15486863 + 1000 k; their 99% prediction interval, tests/helpers/seedbounds.py): the held bed
    balances better than the moving one, K
    barely moves, and the wall shear relaxes (mu_mob falls at every seed, one-sided), as the grains stop sliding."""
    out, moving, _ = small_run
    import tubedem

    run = tubedem.open_run(run_scene(small_scene_file.read_text().replace(
        "target_stress_pa = 1.0e6", "target_stress_pa = 1.0e6\nhold_frames = 5").replace("fit_frames = 2", "fit_frames = 5"),
        tmp_path, "small_held", "--packing", out))
    s = run.summary
    held = run.profiles.step > s["piston_held_from_step"]
    assert held.sum() == 5 and np.ptp(run.piston_z_m[held]) == 0.0
    # the same bed and script up to the stop, bit for bit: the hold starts where the moving run stopped
    assert s["piston_held_from_step"] == int(tubedem.open_run(out).profiles.step.max())
    assert s["force_balance_rel_error"] < bounds("held", "force_balance_rel_error")[1]
    lo, hi = bounds("held_against_moving", "K_ratio_minus_1")
    assert lo < s["K"] / moving["K"] - 1 < hi
    drop = (s["mu_mobilised"] - moving["mu_mobilised"]) / s["mu_w"]
    assert stats("held_against_moving", "mu_mobilised_change_over_mu_w")["max"] < 0     # every seed's falls
    lo, hi = bounds("held_against_moving", "mu_mobilised_change_over_mu_w")
    assert lo < drop < min(hi, 0.0)
