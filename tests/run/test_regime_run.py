"""Hill & Kapila's two regimes on a small preloaded DEM bed with wall friction (891 glass grains, 6 mm
tube, 30 mm, pressed to 0.1 MPa by the [preload] stage, mu_w = 0.3), each run held against the
continuum calibrated on it (tubedem theory predict, tubedem.study.regime). Below the critical piston
speed (1 m/s, M_p = 0.0025) the leading shock loses its strength: the continuum's front runs at the
sound speed and decays as e^(-t~/2), and the DEM's front decays and runs below it. Above it (16 m/s,
M_p = 0.04) the DEM keeps a finite leading shock: its front is supersonic. Bounds read from bench/seeds.json
('regime': six seeds other than the test's, 15486863 + 1000 k, each with its own law run; bench/seeds_bench.py),
their 99% prediction interval (tests/helpers/seedbounds.py), one-sided where the physics is (the sound speed)."""
from __future__ import annotations

import pytest

from helpers import run_scene
from helpers.scenes import regime_scene as _scene
from helpers.seedbounds import bounds

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

@pytest.fixture(scope="module")
def regimes(tmp_path_factory):
    import tubedem
    from tubedem.study.law import measure_law, write_law
    from tubedem.study.rate_law import read_law_table
    from tubedem.study.predict import calibrate, predict
    from tubedem.study.regime import run_regime

    root = tmp_path_factory.mktemp("regime")
    (root / "law").mkdir()
    law_run = tubedem.open_run(run_scene(_scene(0.5, law=True), root / "law", "law"))
    table = read_law_table(write_law(measure_law([law_run]), root / "law.json"))
    out = {}
    for u in (1.0, 16.0):
        (root / f"u{u:g}").mkdir()
        # the fast run presses the slow run's bed: one seed, one packing (tubedem run --packing)
        reuse = ("--packing", root / "u1" / "run") if u == 16.0 else ()
        run = tubedem.open_run(run_scene(_scene(u), root / f"u{u:g}", f"u{u:g}", *reuse))
        cal, law = calibrate(run.summary, run.profiles, table)
        out[u] = (run.summary, run_regime(predict(run.summary, run.profiles, cal, law), run.profiles, run.summary)[0])
        out[f"run_{u:g}"] = (run, cal)
    out["root"] = root
    return out


def test_the_regime_command_measures_a_sweep_as_the_library_does(regimes):
    """`tubedem regime SWEEP_DIR --law FILE` on the two runs as a sweep: every run's leading front as
    run_regime gives it, the summary on stdout, regime.json strict JSON."""
    import json

    from helpers import run_cli

    root = regimes["root"]
    (root / "sweep.csv").write_text("piston.speed_m_s,seed,run_dir,status\n1,15485863,u1/run,done\n16,15485863,u16/run,done\n")
    proc = run_cli("regime", root, "--law", root / "law.json")
    assert proc.returncode == 0, proc.stderr
    digest = json.loads(proc.stdout)
    assert digest["runs"] == 2 and digest["left_out"] == 0
    got = {r["piston_speed_m_s"]: r for r in json.loads((root / "regime.json").read_text())["runs"]}
    for u in (1.0, 16.0):
        _, r = regimes[u]
        assert got[u]["mach_lead_dem"] == pytest.approx(r.mach_lead_dem, rel=1e-9)
        assert got[u]["mach_lead_continuum"] == pytest.approx(r.mach_lead_continuum, rel=1e-6)
    # the preloaded sweep is held against the quasi-static field too, as the library does it
    from tubedem.study.quasi_static import quasi_static_of_run

    run, cal = regimes["run_1"]
    want = quasi_static_of_run(run, json.loads((root / "law.json").read_text()), cal.friction_length_m, cal.time_s)
    qs = {r["piston_speed_m_s"]: r for r in json.loads((root / "regime.json").read_text())["quasi_static"]}
    assert qs[1.0]["total"]["half_depth_over_dem"] == pytest.approx(want["total"]["half_depth_over_dem"], rel=1e-9)
    proc = run_cli("regime", root / "u1", "--law", root / "law.json")
    assert proc.returncode == 2 and "no sweep.csv" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_the_fast_run_pressed_the_slow_runs_bed(regimes):
    """tubedem run --packing: the 16 m/s run took the 1 m/s run's packing/ (the same bytes, the preload's
    restart file with them) and says so; its bed's numbers are the slow run's."""
    import hashlib

    root = regimes["root"]
    fast, slow = regimes[16.0][0], regimes[1.0][0]
    assert fast["packing_from_run"] == "run" and "packing_from_run" not in slow
    for f in ("packing.data", "preloaded.restart"):
        a, b = (hashlib.sha256((root / u / "run" / "packing" / f).read_bytes()).hexdigest() for u in ("u1", "u16"))
        assert a == b, f
    for key in ("phi0", "preload_stress_pa", "n_particles", "bed_length_m"):
        assert fast[key] == slow[key], key
    assert (root / "u16" / "run" / "logs" / "log.preload").is_file()


def test_a_bed_of_another_scene_is_refused_in_one_line(regimes, tmp_path):
    from helpers import run_cli

    scene = tmp_path / "other.toml"
    scene.write_text(_scene(1.0).replace("length_m = 0.030", "length_m = 0.020"))
    proc = run_cli("run", scene, "--out", tmp_path / "run", "--packing", regimes["root"] / "u1" / "run")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "packed another bed" in proc.stderr
    assert not (tmp_path / "run").exists()          # refused before the run directory is made


def test_the_bed_is_pressed_to_its_preload(regimes):
    s, _ = regimes[1.0]
    assert s["stability"]["stable"], s["stability"]["violations"]
    # the servo holds the block-averaged force; the bed still creeps
    lo, hi = bounds("regime", "preload_stress_pa")
    assert lo <= s["preload_stress_pa"] <= hi
    assert s["phi0"] > s["phi0_before_preload"]
    assert s["preload_face_overlap_over_radius"] > 0.0            # the piston starts on the pressed face


def test_below_the_critical_speed_the_leading_shock_loses_its_strength(regimes):
    _, r = regimes[1.0]
    # continuum: the front runs at the sound speed of the bed ahead, and decays as e^(-t~/2) (docs/theory.md 1.7)
    lo, hi = bounds("regime", "mach_lead_continuum_u1")
    assert lo <= r.mach_lead_continuum <= hi
    lo, hi = bounds("regime", "decay_rate_continuum_u1")
    assert lo <= r.decay_rate_continuum <= hi
    # DEM: its front decays too and runs below the sound speed: no shock is left, its rise spreads as it goes
    assert max(0.0, bounds("regime", "decay_rate_dem_u1")[0]) < r.decay_rate_dem
    lo, hi = bounds("regime", "mach_lead_dem_u1")
    assert lo <= r.mach_lead_dem <= min(hi, 1.0)


def test_above_the_critical_speed_the_dem_keeps_a_finite_leading_shock(regimes):
    s, r = regimes[16.0]
    assert s["stability"]["stable"], s["stability"]["violations"]
    # a supersonic front is a shock of finite strength, on both sides
    assert r.mach_lead_dem >= max(1.0, bounds("regime", "mach_lead_dem_u16")[0])
    assert r.mach_lead_continuum >= max(1.0, bounds("regime", "mach_lead_continuum_u16")[0])
    # carrying megapascals over its last frames: more than the slow run's decayed front carries at any seed's
    # bound (a tenth of a megapascal); the seeds' own interval reaches below zero (sd 26% of the mean), so it
    # bounds the amplitude from above only
    slow_hi = bounds("regime", "amplitude_late_dem_pa_u1")[1]
    assert max(slow_hi, bounds("regime", "amplitude_late_dem_pa_u16")[0]) < r.amplitude_late_dem_pa
    assert r.amplitude_late_dem_pa < bounds("regime", "amplitude_late_dem_pa_u16")[1]
    lo, _ = bounds("regime", "amplitude_late_dem_pa_u1")
    assert max(lo, 0.0) < regimes[1.0][1].amplitude_late_dem_pa <= slow_hi


def test_the_slow_run_follows_the_quasi_static_field(regimes):
    """Hill & Kapila section 4.2 at 1 m/s (t~ of about 5): the DEM's own stress decays over delta/(mu_mob K),
    its grains compact in place as the law's bed does at their stress, and their displacements fall with depth
    as the quasi-static field's (total form) does; each within the 99% interval of six other seeds
    (bench/seeds.json 'regime', tubedem.study.quasi_static)."""
    import json

    from tubedem.study.quasi_static import quasi_static_of_run

    run, cal = regimes["run_1"]
    q = quasi_static_of_run(run, json.loads((regimes["root"] / "law.json").read_text()), cal.friction_length_m, cal.time_s)
    assert q["time_s"][-1] / cal.time_s > 3.0          # past the acoustic transient
    for name, value in (("qs_decay_length_ratio_u1", q["stress_decay_length_m"] / q["friction_length_m"]),
                        ("qs_in_situ_compaction_u1", q["in_situ_compaction_over_law"]["median"]),
                        ("qs_total_half_depth_u1", q["total"]["half_depth_over_dem"])):
        lo, hi = bounds("regime", name)
        assert lo < value < hi, (name, value, lo, hi)
