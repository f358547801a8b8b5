"""Front tracking and Us on synthetic slice profiles (no LIGGGHTS): a steady front of known speed."""
import math

import numpy as np
import pytest

from tubedem.analysis.slices import SliceResults
from tubedem.analysis.waves import WAVE_CSV_COLUMNS, WaveTracker, jump_conditions

LID, DZ, UP, US, P1 = 0.040, 0.001, 20.0, 160.0, 2.0e6
PHI0, RHO = 0.55, 2500.0


def synthetic(n_frames=30, t_end=180e-6, width=0.0015, noise=0.0, seed=1, ramp=False):
    """Profiles of a steady wave from a piston at LID moving to -z at UP: tanh front at speed US (``ramp``: a
    linear rise over ``width``, on which the tracker's linear interpolation between slices is exact)."""
    rng = np.random.default_rng(seed)
    edges = np.arange(0.0, LID + DZ / 2, DZ)
    z = 0.5 * (edges[:-1] + edges[1:])
    t = np.linspace(0.0, t_end, n_frames)
    z_p = LID - UP * t
    phi1 = PHI0 * US / (US - UP)
    front_z = LID - US * t
    step = 0.5 * (1 + np.tanh((z[None, :] - front_z[:, None]) / (width / 2)))      # 1 behind, 0 ahead
    if ramp:
        step = np.clip((z[None, :] - front_z[:, None]) / width + 0.5, 0.0, 1.0)
    p = P1 * step * (1 + noise * rng.standard_normal(step.shape))
    p[z[None, :] > z_p[:, None]] = 0.0                                               # above the piston: empty
    res = SliceResults(edges_m=edges, z_centres_m=z, dz_m=np.diff(edges), timesteps=np.arange(n_frames),
                       times=t, pressure_pa=p, sigma_zz_pa=1.5 * p,
                       solid_fraction=PHI0 + (phi1 - PHI0) * step, vz_m_s=-UP * step)
    return res, z_p, phi1


def test_recovers_the_speed_plateau_and_state_of_a_steady_front():
    res, z_p, phi1 = synthetic()
    tr = WaveTracker(res, z_p, LID, exclude_m=2 * DZ).run()
    r = tr.results
    assert r.frames_used >= 15
    assert r.us_m_s == pytest.approx(US, rel=2e-3)
    assert r.behind_median_pa == pytest.approx(P1, rel=1e-3)
    assert r.sigma_zz_behind_pa == pytest.approx(1.5 * P1, rel=1e-3)
    assert r.phi_behind == pytest.approx(phi1, rel=1e-3) and r.phi_ahead == pytest.approx(PHI0, rel=1e-3)
    assert r.particle_velocity_m_s == pytest.approx(UP, rel=1e-3)
    # tanh of half-width w/2: the 10-90% rise is w/2 * 2 atanh(0.8) = 1.10 w/2 ... within a slice
    assert r.thickness_median_m == pytest.approx(0.0015 / 2 * 2 * math.atanh(0.8), abs=0.5 * DZ)
    s = tr.summary(RHO, UP)
    assert s["wave_speed_mass_balance_m_s"] == pytest.approx(US, rel=2e-3)
    assert s["wave_sigma_momentum_balance_pa"] == pytest.approx(RHO * PHI0 * US * UP, rel=2e-3)
    # the well-conditioned forms, from the measured Us and u_p, give back the synthetic wave's phi1 and sigma
    assert s["wave_solid_fraction_behind_mass_balance"] == pytest.approx(PHI0 * US / (US - UP), rel=2e-3)
    assert s["wave_sigma_momentum_balance_measured_pa"] == pytest.approx(RHO * PHI0 * US * UP, rel=5e-3)
    assert s["wave_rise_time_s"] == pytest.approx(r.thickness_median_m / r.us_m_s)


@pytest.mark.parametrize("level", [0.5, 0.75])
def test_the_front_sits_where_the_profile_crosses_its_level(level):
    """On a linear ramp 5 slices wide the front at ``level`` of the plateau is at the ramp's point of that level,
    to rounding: measured from the piston's start, LID - z_front - w (level - 1/2), once the plateau behind it is
    three slices long (the first frames estimate it from fewer). Levels from 1/2 up: below, the 2-slice margin
    the plateau leaves behind the front reaches into the ramp."""
    w = 5 * DZ
    res, z_p, _ = synthetic(width=w, ramp=True)
    r = WaveTracker(res, z_p, LID, exclude_m=2 * DZ, level=level).run().results
    used = np.asarray(r.used, bool) & (np.asarray(r.front_m) - np.asarray(r.piston_m) > w + 3 * DZ)
    assert used.sum() >= 15
    expected = LID - (LID - US * res.times) - w * (level - 0.5)
    assert np.max(np.abs(np.asarray(r.front_m)[used] - expected[used])) < 1e-9


def test_noise_of_ten_percent_still_gives_us_within_two_percent():
    res, z_p, _ = synthetic(noise=0.10, seed=7)
    r = WaveTracker(res, z_p, LID, exclude_m=2 * DZ).run().results
    assert r.us_m_s == pytest.approx(US, rel=0.02)
    assert abs(r.us_m_s - US) < 4 * r.us_stderr_m_s + 1e-9


def test_frames_with_the_front_at_the_piston_or_the_end_plate_are_left_out():
    res, z_p, _ = synthetic(n_frames=60, t_end=300e-6)      # the front reaches the end plate at 250 us
    r = WaveTracker(res, z_p, LID, exclude_m=2 * DZ).run().results
    assert not r.used[0]                                     # front still at the piston
    x_end = LID - r.front_m                                  # front's z
    assert not np.any(r.used & (x_end < 2 * DZ))
    assert r.us_m_s == pytest.approx(US, rel=5e-3)


def test_a_bed_at_rest_gives_no_wave():
    res, z_p, _ = synthetic()
    res.pressure_pa = np.zeros_like(res.pressure_pa)
    r = WaveTracker(res, z_p, LID, exclude_m=2 * DZ).run().results
    assert r.frames_used == 0 and math.isnan(r.us_m_s)


def test_rows_and_bad_arguments():
    res, z_p, _ = synthetic(n_frames=5)
    r = WaveTracker(res, z_p, LID, exclude_m=2 * DZ).run().results
    rows = r.rows()
    assert len(rows) == 5 and len(rows[0]) == len(WAVE_CSV_COLUMNS)
    with pytest.raises(ValueError, match="level"):
        WaveTracker(res, z_p, LID, exclude_m=DZ, level=1.5)
    with pytest.raises(ValueError, match="allowed: pressure_pa"):
        WaveTracker(res, z_p, LID, exclude_m=DZ, field="wall_shear_pa")


def test_jump_conditions():
    us, sig = jump_conditions(10.0, 0.5, 0.625, 2000.0)
    assert us == pytest.approx(50.0) and sig == pytest.approx(2000.0 * 0.5 * 50.0 * 10.0)
    assert all(math.isnan(x) for x in jump_conditions(10.0, 0.6, 0.6, 2000.0))


def test_only_the_longest_run_of_consecutive_frames_is_fitted():
    from tubedem.analysis.waves import _longest_run
    m = np.array([0, 1, 0, 0, 1, 1, 1, 0, 1, 1], bool)
    assert _longest_run(m).tolist() == [False] * 4 + [True] * 3 + [False] * 3
    assert not _longest_run(np.zeros(3, bool)).any()


def test_a_frame_without_load_carries_no_front():
    """A long bed's first frame: no load but round-off (1e-34 Pa) somewhere far from the piston. Its
    'front' must not enter the fit (it did, and turned a 450 m/s front into 55 m/s on long_tube.toml)."""
    res, z_p, _ = synthetic(n_frames=12, t_end=180e-6)
    p = res.pressure_pa.copy()
    # round-off over a quarter of the unloaded first frame, 5 mm above the end plate
    p[0] = np.where((res.z_centres_m > 0.005) & (res.z_centres_m < 0.015), 1e-34, 0.0)
    res.pressure_pa = p
    tr = WaveTracker(res, z_p, LID, exclude_m=DZ).run()        # frame 1's front is then 2.6 mm in: used
    assert not tr.results.used[0] and tr.results.used[1]
    assert tr.results.us_m_s == pytest.approx(US, rel=2e-2)


def test_a_thick_front_is_read_past_its_rise():
    """A linear rise 10 mm (10 slices) thick, its front never more than 17 mm from the piston: the state behind
    is read a thickness behind the half point, so it is the plateau itself. Read up to 2 slices behind the
    half point, the rise's upper half would enter the state and put sigma and up 5% low."""
    width = 0.010
    res, z_p, phi1 = synthetic(n_frames=40, width=width, ramp=True, t_end=120e-6)   # the front within 17 mm
    r = WaveTracker(res, z_p, LID, exclude_m=2 * DZ).run().results
    assert r.sigma_zz_behind_pa == pytest.approx(1.5 * P1, rel=1e-3)
    assert r.particle_velocity_m_s == pytest.approx(UP, rel=1e-3)
    assert r.phi_behind == pytest.approx(phi1, rel=1e-4)


def test_the_thickness_growth_of_a_spreading_front():
    """A ramp whose width grows linearly in time at 12 m/s: the tracked 10-90% thickness grows at
    0.8 x 12 m/s; a steady front's growth is 0."""
    steady = WaveTracker(*synthetic(n_frames=40, width=0.004, ramp=True)[:2], LID, exclude_m=2 * DZ).run().results
    assert abs(steady.thickness_growth_m_s) < 1.0
    res, z_p, _ = synthetic(n_frames=40, width=0.004, ramp=True)
    t = np.asarray(res.times)
    edges = np.asarray(res.edges_m)
    z = 0.5 * (edges[:-1] + edges[1:])
    width = 0.004 + 12.0 * t
    step = np.clip((z[None, :] - (LID - US * t)[:, None]) / width[:, None] + 0.5, 0.0, 1.0)
    step[z[None, :] > z_p[:, None]] = 0.0
    res["pressure_pa"] = P1 * step
    res["sigma_zz_pa"] = 1.5 * P1 * step
    r = WaveTracker(res, z_p, LID, exclude_m=2 * DZ).run().results
    assert r.thickness_growth_m_s == pytest.approx(0.8 * 12.0, rel=0.1)


def test_the_stress_over_momentum_rate_is_one_for_newton_and_wrong_for_a_wrong_stress():
    """A steady wave: every slice carries the contact stress rho_s phi0 Us u (the jump condition holds at
    every point of a steady profile) and the mean flow's flux rho_s phi u^2. The momentum the bed below a
    plane gains is what both carry across it: ratio 1. The mean flow counted twice (LIGGGHTS' default
    stress/atom plus the flux) reads (sigma + 2 rho phi1 u^2)/(sigma + rho phi1 u^2) = 1 + up/Us = 1.125, a
    doubled contact stress 1.875, and a wall shear tau that the stress does not carry lowers it to the share
    of the momentum the plane brings."""
    from tubedem.analysis.waves import stress_over_momentum_rate

    res, z_p, phi1 = synthetic(n_frames=40, width=0.002, ramp=True)
    edges = np.asarray(res.edges_m)
    below = np.clip((z_p[:, None] - edges[None, :-1]) / DZ, 0.0, 1.0)          # share of a slice under the piston
    res["solid_fraction"] = res["solid_fraction"] * below                      # no grains above the piston face
    u = -res["vz_m_s"]
    contact = RHO * PHI0 * US * u
    flux = RHO * res["solid_fraction"] * u ** 2
    tr = WaveTracker(res, z_p, LID, exclude_m=2 * DZ).run()
    area, perimeter = 7.85e-5, 0.0314
    kw = dict(density_kg_m3=RHO, area_m2=area, perimeter_m=perimeter, exclude_m=2 * DZ)

    def ratio(sigma, shear=None):
        res["sigma_zz_pa"], res["mean_flow_flux_pa"] = sigma, flux
        if shear is not None:
            res["wall_shear_pa"] = shear
        return stress_over_momentum_rate(res, z_p, tr.results.used, **kw)

    assert ratio(contact) == pytest.approx(1.0, rel=0.02)
    assert ratio(contact + flux) == pytest.approx(1.0 + UP / US, rel=5e-3)
    assert ratio(2 * contact) == pytest.approx((2 + UP / (US - UP)) / (1 + UP / (US - UP)), rel=0.02)
    # a wall shear of 1% of the stress per slice over the moving bed: F_wall = tau P L over the plane's share
    tau = 0.01 * RHO * PHI0 * US * UP
    shear = np.where(u > 0, tau, 0.0)
    moving = np.sum(u > 0, axis=1) * DZ - 2 * 2 * DZ                          # the moving bed below the plane
    k = np.nonzero(tr.results.used)[0][1:-1]
    expected = 1.0 / (1.0 + np.mean(tau * perimeter * moving[k]) / (RHO * PHI0 * US * UP * (1 + UP / (US - UP)) * area))
    assert ratio(contact, shear) == pytest.approx(expected, rel=0.03)
    assert ratio(contact, shear) < 0.97          # the walls hold 4% of it here



def test_the_momentum_balance_leaves_out_frames_that_load_the_end_plate_and_walls_it_cannot_see():
    """Frames are handed over (all of them) while the front runs into the end plate, whose force the balance
    does not hold: those whose stress has reached the plate are left out, so the steady wave still reads 1
    (with them it would not). A frictional tube whose wall forces were not dumped gives NaN, not a balance
    without its walls."""
    from tubedem.analysis.waves import stress_over_momentum_rate

    res, z_p, phi1 = synthetic(n_frames=60, width=0.002, ramp=True, t_end=320e-6)     # the front reaches z = 0
    edges = np.asarray(res.edges_m)
    below = np.clip((z_p[:, None] - edges[None, :-1]) / DZ, 0.0, 1.0)
    res["solid_fraction"] = res["solid_fraction"] * below
    u = -res["vz_m_s"]
    res["sigma_zz_pa"] = RHO * PHI0 * US * u
    res["mean_flow_flux_pa"] = RHO * res["solid_fraction"] * u ** 2
    every = np.ones(len(res.times), bool)
    kw = dict(density_kg_m3=RHO, area_m2=7.85e-5, perimeter_m=0.0314, exclude_m=2 * DZ)
    assert stress_over_momentum_rate(res, z_p, every, **kw) == pytest.approx(1.0, rel=0.02)
    reached = np.nonzero(res["sigma_zz_pa"][:, 0] > 0)[0]
    assert reached.size > 10                          # the test has frames at the plate to leave out
    assert np.isnan(stress_over_momentum_rate(res, z_p, every, wall_friction=0.3, **kw))
