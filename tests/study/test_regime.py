"""tubedem.study.regime and the preload stage without running LIGGGHTS: the branch crossing that gives the
critical Mach number recovers a known kink (and its bootstrap interval holds it), the decay rate and the
front's speed on synthetic fronts, the continuum's wall heating against the constant-flux closed form,
the calibration of a preloaded bed, and the preload stage's script and refusals."""
from __future__ import annotations

import math
import numpy as np
import pytest

from tubedem.errors import SceneError, UserInputError
from tubedem.study.regime import RunRegime, _branch_crossing, _decay_rate, _late_speed, critical_mach

from helpers import ROOT, run_cli


def loads(text: str):
    import tomllib

    from tubedem.scene import from_dict

    return from_dict(tomllib.loads(text), source="test", text=text)


def _run(m, lead):
    nan = math.nan
    return RunRegime(piston_speed_m_s=m * 300.0, mach_piston=m, sound_speed_m_s=300.0, scaled_time_end=3.0,
                     mach_lead_dem=lead, mach_lead_continuum=lead, amplitude_late_dem_pa=nan,
                     amplitude_late_continuum_pa=nan, decay_rate_dem=nan, decay_rate_continuum=nan, phi_behind=nan,
                     phi0=0.56, wall_rise_dem_k=nan, wall_rise_continuum_k=nan, wall_flux_dem_w_m2=nan,
                     wall_flux_continuum_w_m2=nan, melt_time_dem_s=nan, melt_time_continuum_s=nan)


def test_the_branch_crossing_recovers_a_known_critical_mach_number():
    """Runs below M_crit on the acoustic plateau (M_lead = 1, as in the continuum), above it on the
    friction-wave branch M_p/M_crit: the branch meets the sound speed at M_crit, with slope 1."""
    rng = np.random.default_rng(3)
    m = np.repeat([0.002, 0.004, 0.008, 0.016, 0.032, 0.064], 5)
    lead = np.maximum(1.0, m / 0.006) * (1 + 0.03 * rng.standard_normal(m.size))
    mc, b = _branch_crossing(m, lead)
    assert mc == pytest.approx(0.006, rel=0.05) and b == pytest.approx(1.0, abs=0.05)
    out = critical_mach([_run(a, y) for a, y in zip(m, lead)], n_boot=200)
    lo, hi = out["interval_16_84"]
    # 3% scatter on 30 runs: the interval holds the estimate, and is a few per cent of it wide
    assert lo <= out["mach_crit"] <= hi and hi - lo < 0.1 * out["mach_crit"]
    assert out["runs_on_plateau"] == 10


def test_a_front_that_is_the_friction_wave_at_every_speed_crosses_where_it_reaches_sound():
    # no plateau: the decaying shock fell into the floor, the friction wave is what is left (the DEM)
    m = np.array([0.002, 0.004, 0.008, 0.016, 0.032])
    mc, b = _branch_crossing(m, m / 0.01)
    assert mc == pytest.approx(0.01, rel=1e-9) and b == pytest.approx(1.0, rel=1e-9)
    out = critical_mach([_run(a, a / 0.01) for a in m for _ in range(3)], n_boot=50)
    assert out["mach_crit_friction_wave"] == pytest.approx(0.01, rel=1e-9)     # the runs below the sound speed


def test_decay_rate_and_late_speed_of_synthetic_fronts():
    ts = np.linspace(0.0, 4.0, 21)
    a = 2e6 * np.exp(-0.5 * ts)
    assert _decay_rate(ts, a, floor_pa=1e4) == pytest.approx(0.5, rel=1e-9)
    # frames below two floors are not used: the rate of the part above them
    a2 = np.where(ts < 2.0, a, 1e3)
    assert _decay_rate(ts, a2, floor_pa=1e4) == pytest.approx(0.5, rel=1e-9)
    t = np.linspace(0.0, 1e-4, 11)
    x = 0.002 + 400.0 * t
    x[0] = math.nan
    a = np.full(t.size, 1e5)
    assert _late_speed(t, x, a, 1e4) == pytest.approx(400.0, rel=1e-9)
    # frames whose front has decayed into the floor are left out: there the rule finds another front
    x2, a2 = x.copy(), a.copy()
    x2[-3:], a2[-3:] = 0.001, 1.5e4
    assert _late_speed(t, x2, a2, 1e4) == pytest.approx(400.0, rel=1e-9)


def test_the_continuum_wall_heating_is_the_constant_flux_closed_form():
    """A continuum state that is the same at every frame: the wall behind the piston sees a constant
    flux q = mu phi K Sigma u from t = 0, so its rise is 2 q sqrt(t/pi)/b_w (docs/theory.md 1.8)."""
    from types import SimpleNamespace

    from tubedem.study.regime import wall_heating

    dt, n = 1e-7, 41
    step = np.arange(n) * 10
    z = (np.arange(30) + 0.5) * 1e-3
    summary = {"timestep_s": dt, "bed_length_m": 0.03, "piston_speed_m_s": 1e-9, "piston_held_from_step": None}
    prof = SimpleNamespace(step=step, z_m=z, columns=("sigma_zz_pa",))
    s = np.sort(0.03 - z)
    frames = [{"step": int(k), "profile": {"s_m": s.tolist(), "continuum_pa": (2e6 * np.ones(s.size)).tolist(),
                                          "continuum_u_m_s": (5.0 * np.ones(s.size)).tolist()}} for k in step[1:]]
    cal = {"mu": 0.3 / 0.56, "phi0": 0.56, "K": 0.5}
    out = wall_heating({"calibration": cal, "frames": frames}, prof, summary, 8050.0)
    q = 0.3 * 0.5 * 2e6 * 5.0
    t_end = step[-1] * dt
    assert out["dem"] is None
    assert out["continuum"]["flux_w_m2"] == pytest.approx(q, rel=1e-9)
    # the flux starts at the first frame, not at 0: the rise of a flux switched on dt*10 late, within 3%
    assert out["continuum"]["rise_k"] == pytest.approx(2 * q * math.sqrt(t_end / math.pi) / 8050.0, rel=0.03)
    assert out["continuum"]["melt_time_s"] == pytest.approx(math.pi * (8050.0 * 227.0 / (2 * q)) ** 2, rel=1e-9)


def test_a_preloaded_bed_is_calibrated_on_its_own_initial_state():
    from test_predict import PHI, P, SUMMARY, profiles

    from tubedem.study.predict import calibrate

    pre = dict(SUMMARY, preload_stress_pa=1e5)
    # the law of a pressed bed: read_law_table's row at 0 Pa first, then rows from the preload
    p = np.concatenate([[0.0], P[P >= 1e5]])
    phi = np.concatenate([[PHI[P >= 1e5][0]], PHI[P >= 1e5]])
    prof = profiles()
    prof.sigma_zz_pa = prof.sigma_zz_pa.copy()
    prof.sigma_zz_pa[0] = 1e3                   # the first frame: the bed at its preload, before the piston stage's stress
    cal, law = calibrate(pre, prof, (p, phi))
    assert cal.K == pytest.approx(0.45, rel=0.01)                     # the slices loaded by the added stress
    assert law.p_ref_pa == pytest.approx(P[P >= 1e5][0])               # pressures from the preload
    assert cal.preload_pa == pytest.approx(P[P >= 1e5][0])
    assert law.phi0 == pytest.approx(PHI[P >= 1e5][0])
    with pytest.raises(UserInputError, match="--preload-pa"):
        calibrate(pre, prof, (p, phi), preload_pa=1e5)


PRELOADED = '''
[scene]
name = "p"
[friction]
particle = 0.5
tube_wall = 0.3
[tube]
diameter_m = 0.006
[bed]
particle_diameter_m = 0.001
length_m = 0.03
solid_fraction = 0.55
[packing]
method = "relaxation"
[preload]
stress_pa = 1e5
[piston]
speed_m_s = 2.0
stroke_m = 0.001
'''


def test_the_preload_stage_script():
    """Frictionless walls and piston, the grains' friction kept, the servo included before the piston
    (whose velocity takes it), the hold, and the restart file at step 0 without the piston's fixes."""
    from tubedem.engines.effects import active_effects
    from tubedem.engines.render import render_stage
    from tubedem.engines.stages import nominal_values
    s = loads(PRELOADED)
    v = nominal_values(s)
    assert "preload" in v and v["preload"]["mu_wall"] == 0.0 and v["preload"]["mu_piston"] == 0.0
    assert v["preload"]["mu_particle"] == 0.5
    assert v["preload"]["target_force"] == pytest.approx(0.95 * 1e5 * s.section.area_m2)
    assert v["preload"]["hold_steps"] % v["preload"]["thermo_every"] == 0
    on = active_effects(s, "preload")
    assert "grain_friction" in on and "tube_wall_friction" not in on and "wall_forces" not in on
    text = render_stage(s, "preload", v["preload"])
    assert text.index("include inputs/inc.servo") < text.index("include inputs/inc.piston")
    tail = text[text.index("include inputs/inc.servo_hold"):]
    assert tail.index("unfix movepiston") < tail.index("reset_timestep 0") < tail.index("write_restart")
    assert "pair_style gran model hertz tangential history" in text
    # the scene without a preload renders no preload stage
    plain = loads(PRELOADED.replace("stress_pa = 1e5", "stress_pa = 0"))
    assert "preload" not in nominal_values(plain)


def test_the_piston_script_of_a_scene_without_preload_is_unchanged_by_the_servo_variable():
    """inc.piston's piston_servo is an index variable of 1: the velocity is the piston speed times 1."""
    text = (ROOT / "inputs" / "inc.piston").read_text()
    assert "variable piston_servo index 1.0" in text
    assert "-${piston_speed}*v_piston_moving*v_piston_servo" in text


@pytest.mark.parametrize("name, value", [("stress_pa", "-1"), ("speed_m_s", "0"), ("settle_s", "\"long\"")])
def test_bad_preload_keys_are_one_line_exit_2(tmp_path, name, value):
    path = tmp_path / "s.toml"
    text = PRELOADED.replace("stress_pa = 1e5", f"stress_pa = {value}") if name == "stress_pa" \
        else PRELOADED.replace("stress_pa = 1e5", f"stress_pa = 1e5\n{name} = {value}")
    path.write_text(text)
    r = run_cli("run", str(path), "--out", str(tmp_path / "r"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"preload.{name}" in lines[0] and "Traceback" not in r.stderr
    assert not (tmp_path / "r").exists()


def test_a_preloaded_scene_on_lammps_is_refused_in_one_line():
    from tubedem.engines.lammps import check_scene
    with pytest.raises(SceneError, match="preload.stress_pa"):
        check_scene(loads(PRELOADED + "\n[numerics]\nengine = \"lammps\"\n"))


@pytest.mark.parametrize("key", ["rolling_friction = 0.1", "cohesion_energy_density_j_m3 = 1e4"])
def test_a_preload_with_a_contact_model_the_restart_lacks_is_refused(tmp_path, key):
    path = tmp_path / "s.toml"
    path.write_text(PRELOADED + f"\n[physics]\n{key}\n")
    r = run_cli("run", str(path), "--out", str(tmp_path / "r"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"physics.{key.split(' = ')[0]}" in lines[0] and "preload.stress_pa" in lines[0]


def test_a_preloaded_run_refuses_a_law_of_another_bed():
    from test_predict import PHI, P, SUMMARY, profiles

    from tubedem.study.predict import calibrate

    pre = dict(SUMMARY, preload_stress_pa=1e5)
    # a law of a bed at zero load: its first measured row is at 1 kPa, not near the preload
    with pytest.raises(UserInputError, match="preloaded to"):
        calibrate(pre, profiles(), (P, PHI))


def test_a_run_the_continuum_cannot_solve_is_left_out_with_its_reason(monkeypatch, tmp_path):
    """A solver failure (RuntimeError) or a law the continuum refuses (ValueError) leaves the run out with
    one line, instead of ending `tubedem regime` in a traceback."""
    import types

    import tubedem.study.predict as predict_mod
    import tubedem.study.rate_law as rate_law
    from tubedem.study.regime import regime_of_runs

    monkeypatch.setattr(rate_law, "read_law_table", lambda path: ((0.0, 1.0), (0.5, 0.6)))
    monkeypatch.setattr(predict_mod, "calibrate", lambda *a, **k: (None, None))
    errors = iter([RuntimeError("implicit step failed at t = 0.5"), ValueError("pressures must be strictly increasing")])

    def failing(*a, **k):
        raise next(errors)

    monkeypatch.setattr(predict_mod, "predict", failing)
    runs = [types.SimpleNamespace(path=tmp_path / f"run{i}", summary={}, profiles=None) for i in range(2)]
    out, hist, left = regime_of_runs(runs, tmp_path / "law.json")
    assert out == [] and hist == []
    assert [x["label"] for x in left] == ["run0", "run1"]
    assert left[0]["error"] == "continuum: implicit step failed at t = 0.5"
    assert left[1]["error"] == "continuum: pressures must be strictly increasing"
