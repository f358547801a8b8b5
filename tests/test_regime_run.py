"""Hill & Kapila's two regimes on a small preloaded DEM bed with wall friction (891 glass grains, 6 mm
tube, 30 mm, pressed to 0.1 MPa by the [preload] stage, mu_w = 0.3), each run held against the
continuum calibrated on it (tubedem theory predict, tubedem.study.regime). Below the critical piston
speed (1 m/s, M_p = 0.0025) the leading shock loses its strength: the continuum's front runs at the
sound speed and decays as e^(-t~/2), and the DEM's front decays and runs below it. Above it (16 m/s,
M_p = 0.04) the DEM keeps a finite leading shock: its front is supersonic. Bounds from 6 seeds
(15485863 + 1000 k, each with its own law run), mean +- 3 sd, as each assertion says."""
from __future__ import annotations

import pytest

from conftest import run_scene

pytestmark = pytest.mark.liggghts

BED = '''
[scene]
name = "regime_test"
seed = 15485863

[material]
youngs_modulus_pa = 63e9
restitution = 0.5

[packing]
method = "relaxation"

[friction]
particle = 0.5
tube_wall = {mu_w}

[tube]
diameter_m = 0.006

[bed]
particle_diameter_m = 0.001
length_m = 0.030
solid_fraction = 0.55

[preload]
stress_pa = 1e5
speed_m_s = 1.0
settle_s = 5e-4

[piston]
speed_m_s = {u}
stroke_m = {stroke}
target_stress_pa = {target}

[output]
friction_length_fit = false
wall_stress_profiles = {walls}
wall_heating = {heat}
frames = 40

[numerics]
max_overlap_over_radius = 0.08
'''


def _scene(u: float, law: bool = False) -> str:
    if law:        # the law of the same pressed bed: frictionless walls, slowly to 15 MPa
        return BED.format(mu_w=0.0, u=0.5, stroke=0.003, target=1.5e7, walls="false", heat="false")
    # a stroke of 1.5 crossings of the bed at 400 m/s: the frames fall while the front is in it
    return BED.format(mu_w=0.3, u=u, stroke=u * 1.5 * 0.03 / 400.0, target=3e7, walls="true", heat="true")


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
        run = tubedem.open_run(run_scene(_scene(u), root / f"u{u:g}", f"u{u:g}"))
        cal, law = calibrate(run.summary, run.profiles, table)
        out[u] = (run.summary, run_regime(predict(run.summary, run.profiles, cal, law), run.profiles, run.summary)[0])
    return out


def test_the_bed_is_pressed_to_its_preload(regimes):
    s, _ = regimes[1.0]
    assert s["stability"]["stable"], s["stability"]["violations"]
    # 6 seeds: 97.2 +- 4.0 kPa (the servo holds the block-averaged force; the bed still creeps)
    assert 85e3 <= s["preload_stress_pa"] <= 109e3
    assert s["phi0"] > s["phi0_before_preload"]
    assert s["preload_face_overlap_over_radius"] > 0.0            # the piston starts on the pressed face


def test_below_the_critical_speed_the_leading_shock_loses_its_strength(regimes):
    _, r = regimes[1.0]
    # continuum: the front runs at the sound speed of the bed ahead (6 seeds: 1.000 +- 0.005)
    assert 0.984 <= r.mach_lead_continuum <= 1.016
    # and decays as e^(-t~/2) (docs/theory.md 1.7; 6 seeds: 0.461 +- 0.014)
    assert 0.418 <= r.decay_rate_continuum <= 0.504
    # DEM: its front decays too (6 seeds: 0.48 +- 0.08 per unit t~) and runs below the sound speed
    # (0.67 +- 0.06): no shock is left, its rise spreads as it goes
    assert r.decay_rate_dem >= 0.25
    assert 0.48 <= r.mach_lead_dem <= 0.86


def test_above_the_critical_speed_the_dem_keeps_a_finite_leading_shock(regimes):
    s, r = regimes[16.0]
    assert s["stability"]["stable"], s["stability"]["violations"]
    # a supersonic front is a shock of finite strength (6 seeds: M_lead 1.77 +- 0.15; the continuum's
    # 1.62 +- 0.11)
    assert r.mach_lead_dem >= 1.32
    assert r.mach_lead_continuum >= 1.29
    # carrying megapascals over its last frames (6 seeds: 4.3 +- 1.1 MPa), where the slow run's
    # decayed front carries 0.14 +- 0.03 MPa
    assert r.amplitude_late_dem_pa >= 1.06e6
    assert regimes[1.0][1].amplitude_late_dem_pa <= 0.22e6
