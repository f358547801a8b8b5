"""tubedem.study.sound on a synthetic weak-pulse run: a step of known size and flight time, and a law of known slope."""
import math
import types

import numpy as np
import pytest

from tubedem.errors import UserInputError
from tubedem.study.sound import law_sound_speed, pulse_sound_speed

AREA, L, U, RHO_S, PHI0, DT = 7.85e-5, 0.1, 0.024, 2500.0, 0.56, 1e-7
A0, BASE_PA, STEP_PA = 320.0, 9.6e4, RHO_S * PHI0 * 320.0 * 0.024


def fake_run(tmp_path, a0=A0, n=6000, rise_s=2e-5):
    """A log.piston whose end plate's force rises by twice the step, half of it at L/a0 (over about rise_s), the
    piston's by the step."""
    t = np.arange(n + 1) * DT
    arrive = L / a0
    end = BASE_PA + 2 * STEP_PA * 0.5 * (1.0 + np.tanh((t - arrive) / rise_s))     # a dispersed front: half at arrive
    pist = np.where(t > 0, BASE_PA + STEP_PA, 0.0)     # the engine reports no piston force at step 0
    rows = "\n".join(f"{k} 8000 {p * AREA:.12g} {e * AREA:.12g}" for k, (p, e) in enumerate(zip(pist, end)) if k % 10 == 0)
    (tmp_path / "logs").mkdir(exist_ok=True)
    (tmp_path / "logs" / "log.piston").write_text(
        "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0)\n    Step    Atoms         F_pist          F_end \n" + rows +
        f"\nLoop time of 1.0 on 1 procs for {n} steps with 8000 atoms\n")
    summary = {"bed_length_m": L, "piston_speed_m_s": U, "density_kg_m3": RHO_S, "phi0": PHI0, "preload_stress_pa": BASE_PA}
    return types.SimpleNamespace(path=tmp_path, summary=summary, dt_s=DT, section=types.SimpleNamespace(area_m2=AREA))


def test_flight_time_and_impedance_give_the_sound_speed(tmp_path):
    r = pulse_sound_speed(fake_run(tmp_path))
    assert r["sound_speed_flight_m_s"] == pytest.approx(A0, rel=2e-3)
    assert r["sound_speed_impedance_m_s"] == pytest.approx(A0, rel=1e-6)
    assert r["end_over_piston_step"] == pytest.approx(2.0, rel=1e-6)
    assert r["step_over_preload"] == pytest.approx(STEP_PA / BASE_PA, rel=1e-6)
    # a bed twice as fast: the flight time halves
    r2 = pulse_sound_speed(fake_run(tmp_path, a0=2 * A0, n=3000))     # the run 2 crossings long, as before
    assert r2["sound_speed_flight_m_s"] == pytest.approx(2 * A0, rel=4e-3)


def test_a_pulse_that_arrives_too_late_or_too_early_is_refused(tmp_path):
    with pytest.raises(UserInputError, match="stroke"):
        pulse_sound_speed(fake_run(tmp_path, a0=L / (6000 * DT * 0.9)))
    with pytest.raises(UserInputError, match="echo"):        # four crossings: the echo is back in the plateau
        pulse_sound_speed(fake_run(tmp_path, a0=4 * A0))


def test_the_law_sound_speed_is_its_slope():
    # phi = phi0 + s (Sigma - Sigma0): M = phi/s, a0 = sqrt(M/(rho_s phi))
    sig = np.linspace(1e5, 1e6, 40)
    s = 3e-9
    phi = PHI0 + s * (sig - 1e5)
    r = law_sound_speed({"axial_stress_pa": sig.tolist(), "solid_fraction": phi.tolist(), "density_kg_m3": RHO_S}, 1e5)
    assert r["sound_speed_m_s"] == pytest.approx(math.sqrt((PHI0 / s) / (RHO_S * PHI0)), rel=1e-9)
    with pytest.raises(UserInputError, match="axial_stress_pa"):
        law_sound_speed({"pressure_pa": [1.0]}, 1e5)


def test_the_resting_state_reads_the_drift_and_the_ringing(tmp_path):
    """A bed handed on ringing: the end plate's stress rings about a falling line; resting_state reads both."""
    from tubedem.study.sound import resting_state

    n, period, ring, drop = 3000, 1e-4, 0.2, 0.3
    t = np.arange(n + 1) * DT
    end = BASE_PA * (1.0 - drop * t / t[-1] + ring * np.sin(2 * np.pi * t / period))
    rows = "\n".join(f"{k} 8000 {BASE_PA * AREA:.12g} {e * AREA:.12g}" for k, e in enumerate(end) if k % 5 == 0)
    (tmp_path / "logs").mkdir()
    (tmp_path / "logs" / "log.piston").write_text(
        "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0)\n    Step    Atoms         F_pist          F_end \n" + rows +
        f"\nLoop time of 1.0 on 1 procs for {n} steps with 8000 atoms\n")
    run = types.SimpleNamespace(path=tmp_path, summary={"preload_stress_pa": BASE_PA}, dt_s=DT,
                                section=types.SimpleNamespace(area_m2=AREA))
    r = resting_state(run, t[-1])
    assert r["end_mean_over_preload"] == pytest.approx(-drop / 2 + ring * np.mean(np.sin(2 * np.pi * t / period)), abs=0.01)
    assert r["end_high_over_preload"] == pytest.approx(ring - drop / 12, abs=0.01)     # the first crest, at t = T/4
    assert -drop - ring < r["end_low_over_preload"] < -drop
    r = resting_state(run, period / 8)
    assert r["end_high_over_preload"] == pytest.approx(ring * np.sin(np.pi / 4), abs=0.02)
