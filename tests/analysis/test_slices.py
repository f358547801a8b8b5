"""Tests of tubedem.analysis.slices: exact sphere-slab volumes, slice stresses, wall tractions, CSV output."""
from __future__ import annotations

import csv
import math
import time

import numpy as np
import pytest
from scipy.integrate import quad

from tubedem.io.dumps import Frame
from tubedem.geometry import CircularSection
from tubedem.analysis.slices import CSV_COLUMNS, DEFAULT_COLUMNS, SliceAverager, SliceResults, total_virial_stress, write_profiles_csv
from tubedem.analysis.base import FrameAnalysis, Results
from tubedem.slabs import slab_overlaps, slab_weights, sphere_slab_volume

SECTION = CircularSection(diameter_m=0.02)
STRESS = [f"c_virial[{k}]" for k in range(1, 7)]
WALL = [f"f_force_tube[{k}]" for k in range(1, 4)]
RHO_S = 2500.0                      # grain density, kg/m^3


def sphere_volume(r):
    return 4.0 / 3.0 * np.pi * np.asarray(r) ** 3


def make_frame(x, y, z, r, step=0, time_s=None, **extra):
    n = len(z)
    cols = {"id": np.arange(1.0, n + 1), "type": np.ones(n), "x": np.asarray(x, float),
            "y": np.asarray(y, float), "z": np.asarray(z, float), "radius": np.broadcast_to(r, (n,)).astype(float)}
    cols.update({k: np.asarray(v, float) for k, v in extra.items()})
    cols.setdefault("mass", RHO_S * sphere_volume(cols["radius"]))
    return Frame(timestep=step, time_s=time_s, box=np.array([[-0.01, 0.01], [-0.01, 0.01], [0.0, 0.05]]),
                 columns=cols)


def random_bed(n, seed, z_lo=0.0, z_hi=0.05, full=True):
    """Spheres inside the tube, with every column of the project's dump filled with random numbers."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.3e-3, 1.2e-3, n)
    rho = np.sqrt(rng.uniform(0, 1, n)) * (SECTION.radius_m - r)
    th = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(z_lo + r, z_hi - r) if full else rng.uniform(z_lo - 2e-3, z_hi + 2e-3, n)
    extra = {name: rng.normal(scale=1e-6, size=n) for name in STRESS}
    extra.update({name: rng.normal(size=n) for name in WALL})
    extra["vz"] = rng.normal(size=n)
    return make_frame(rho * np.cos(th), rho * np.sin(th), z, r, **extra)


# --------------------------------------------------------------------------- sphere-slab volumes

def test_bisected_sphere_gives_half_its_volume():
    r = 1.5e-3
    half = sphere_volume(r) / 2
    assert sphere_slab_volume(0.01, r, 0.0, 0.01) == pytest.approx(half, rel=1e-14)
    assert sphere_slab_volume(0.01, r, 0.01, 1.0) == pytest.approx(half, rel=1e-14)
    assert sphere_slab_volume(0.01, r, -1.0, 1.0) == pytest.approx(sphere_volume(r), rel=1e-14)
    assert sphere_slab_volume(0.01, r, 0.02, 0.03) == 0.0  # wholly outside
    assert sphere_slab_volume(0.01, r, 0.01, 0.005) == 0.0  # empty slab


def test_cap_and_thin_slab_match_integration():
    rng = np.random.default_rng(3)
    zc, r = 0.2, 0.7
    for _ in range(50):
        lo, hi = np.sort(rng.uniform(-0.8, 1.2, 2))
        expected, _ = quad(lambda z: np.pi * max(r * r - (z - zc) ** 2, 0.0), lo, hi,
                           points=[zc - r, zc + r], epsabs=1e-14)
        assert sphere_slab_volume(zc, r, lo, hi) == pytest.approx(expected, rel=1e-9, abs=1e-14)
    h = 0.3  # cap of height h: pi h^2 (3r - h)/3
    assert sphere_slab_volume(zc, r, zc + r - h, 5.0) == pytest.approx(np.pi * h * h * (3 * r - h) / 3, rel=1e-14)
    # Slab a millionth of the radius thick through the equator: ~ pi r^2 dz.
    dz = 1e-6 * r
    assert sphere_slab_volume(zc, r, zc, zc + dz) == pytest.approx(np.pi * (r * r * dz - dz**3 / 3), rel=1e-9)


def test_sphere_slab_volume_broadcasts():
    zc = np.array([0.0, 1.0, 2.5])[:, None]
    edges = np.linspace(-1, 4, 11)
    v = sphere_slab_volume(zc, 0.5, edges[:-1], edges[1:])
    assert v.shape == (3, 10)
    np.testing.assert_allclose(v.sum(axis=1), sphere_volume(0.5), rtol=1e-14)
    np.testing.assert_allclose(v[0, 1:3], sphere_volume(0.5) / 2, rtol=1e-14)  # centre on an edge


def test_slab_weights_sparse_equals_dense_and_rows_sum_to_one():
    frame = random_bed(400, seed=1, full=False)  # some spheres stick out of the slicing range
    z, r = frame["z"], frame["radius"]
    rng = np.random.default_rng(2)
    edges = np.concatenate([[0.0], np.sort(rng.uniform(0.0, 0.05, 120)), [0.05]])  # irregular, many < r
    edges = np.unique(edges)
    w = slab_weights(z, r, edges)
    dense = sphere_slab_volume(z[:, None], r[:, None], edges[:-1], edges[1:]) / sphere_volume(r)[:, None]
    np.testing.assert_allclose(w, dense, rtol=0, atol=1e-15)
    inside = (z - r >= edges[0]) & (z + r <= edges[-1])
    assert 0 < inside.sum() < len(z)
    np.testing.assert_allclose(w[inside].sum(axis=1), 1.0, rtol=1e-12)
    assert np.all(w[~inside].sum(axis=1) < 1.0)
    i, s, v = slab_overlaps(z, r, edges)
    assert len(i) < w.size / 10  # sparse: a sphere touches only the slices it spans
    with pytest.raises(ValueError):
        slab_weights(z, np.zeros_like(r), edges)
    with pytest.raises(ValueError):
        slab_weights(z, r, edges[::-1])


# --------------------------------------------------------------------------- slice averages

@pytest.mark.parametrize("n_slices", [7, 50, 400])  # 400 slices: dz = 0.125 mm < every radius
def test_solid_fraction_integrates_to_particle_volume(n_slices):
    frame = random_bed(2000, seed=n_slices)
    edges = np.linspace(0.0, 0.05, n_slices + 1)
    res = SliceAverager(SECTION, edges).run(frame).results
    solid = (res.solid_fraction[0] * SECTION.area_m2 * res.dz_m).sum()
    total = sphere_volume(frame["radius"]).sum()
    assert solid == pytest.approx(total, rel=1e-6)
    assert abs(solid / total - 1) < 1e-12
    assert res.count.sum() == frame.n_atoms


def test_slice_stresses_sum_to_total_virial():
    frame = random_bed(1500, seed=7)
    edges = np.linspace(0.0, 0.05, 80)
    res = SliceAverager(SECTION, edges).run([frame]).results
    v_slices = SECTION.area_m2 * res.dz_m
    v_tube = SECTION.area_m2 * 0.05
    virial = total_virial_stress(frame, v_tube)
    assert virial.shape == (3, 3) and np.allclose(virial, virial.T)
    assert (res.sigma_zz_pa[0] * v_slices).sum() == pytest.approx(virial[2, 2] * v_tube, rel=1e-9)
    assert (res.pressure_pa[0] * v_slices).sum() == pytest.approx(np.trace(virial) / 3 * v_tube, rel=1e-9)
    # Radial stress: the total of n.S.n with n the grain's own outward unit normal.
    rho = np.hypot(frame["x"], frame["y"])
    nx, ny = frame["x"] / rho, frame["y"] / rho
    s = [frame[c] for c in STRESS]
    srr = -(nx * nx * s[0] + ny * ny * s[1] + 2 * nx * ny * s[3]).sum()
    assert (res.sigma_rr_pa[0] * v_slices).sum() == pytest.approx(srr, rel=1e-9)


def test_total_virial_stress_values_and_sign():
    frame = make_frame([0, 0], [0, 0], [0.01, 0.02], 1e-3,
                       **{STRESS[k]: [-(k + 1.0), -(k + 2.0)] for k in range(6)})
    s = total_virial_stress(frame, 2.0)
    expected = np.array([[3, 9, 11], [9, 5, 13], [11, 13, 7]]) / 2.0  # compression positive
    np.testing.assert_allclose(s, expected)


def test_uniform_hydrostatic_bed_gives_isotropic_slice_stress():
    # Grains under the same compressive stress state -p I (stress*volume = -p V_i): every slice
    # gets sigma_zz = sigma_rr = pressure = p * solid_fraction, whatever the grain position.
    frame = random_bed(800, seed=11)
    p = 2.5e5
    vol = sphere_volume(frame["radius"])
    for k, name in enumerate(STRESS):
        frame.columns[name] = -p * vol if k < 3 else np.zeros_like(vol)
    res = SliceAverager(SECTION, np.linspace(0, 0.05, 21)).run(frame).results
    for key in ("sigma_zz_pa", "sigma_rr_pa", "pressure_pa"):
        np.testing.assert_allclose(res[key][0], p * res.solid_fraction[0], rtol=1e-12)


def test_wall_normal_and_shear_for_a_ring_of_wall_particles():
    r = 1e-3
    n_ring = 12
    th = np.arange(n_ring) * 2 * np.pi / n_ring + 0.1
    rho = SECTION.radius_m - r  # touching the wall
    fn, fz = 3.0, 0.75  # wall pushes each grain inward by fn and up (+z) by fz
    x, y = rho * np.cos(th), rho * np.sin(th)
    z = np.full(n_ring, 0.0125)  # centre in slice 1 of [0, 0.01, 0.02, 0.03]; sphere inside it
    # Add an interior grain (no wall force) and a wall grain straddling slices 1/2, centre in 2.
    x = np.append(x, [0.0, 0.0])
    y = np.append(y, [0.0, -rho])
    z = np.append(z, [0.015, 0.0205])
    fx = np.append(-fn * np.cos(th), [0.0, 0.0])
    fy = np.append(-fn * np.sin(th), [0.0, 2 * fn])
    fzs = np.append(np.full(n_ring, fz), [0.0, -fz])
    frame = make_frame(x, y, z, r, step=100, **{WALL[0]: fx, WALL[1]: fy, WALL[2]: fzs, "vz": np.zeros_like(z)})
    edges = np.array([0.0, 0.01, 0.02, 0.03])
    res = SliceAverager(SECTION, edges).run(frame).results
    a_wall = SECTION.perimeter_m * 0.01
    np.testing.assert_allclose(res.wall_normal_pa[0], [0.0, n_ring * fn / a_wall, 2 * fn / a_wall], rtol=1e-12)
    np.testing.assert_allclose(res.wall_shear_pa[0], [0.0, n_ring * fz / a_wall, -fz / a_wall], rtol=1e-12)
    np.testing.assert_array_equal(res.count[0], [0, n_ring + 1, 1])
    # Straddling grain's volume is shared between slices 1 and 2; slice 0 is empty.
    solid = res.solid_fraction[0] * SECTION.area_m2 * 0.01
    assert solid[0] == 0.0
    assert solid[1] == pytest.approx((n_ring + 1) * sphere_volume(r) + sphere_slab_volume(0.0205, r, 0.0, 0.02))
    assert np.isnan(res.vz_m_s[0, 0]) and np.all(res.vz_m_s[0, 1:] == 0.0)
    # No stress columns in this dump: NaN, not a crash.
    assert np.all(np.isnan(res.sigma_zz_pa)) and np.all(np.isnan(res.pressure_pa))


def test_velocity_is_volume_weighted_and_empty_slices():
    r_small, r_big = 0.5e-3, 1.0e-3
    frame = make_frame([0.0, 0.005], [0.0, 0.0], [0.005, 0.005], [r_small, r_big],
                       vz=[-1.0, 2.0], **{name: [-1.0, -1.0] for name in STRESS + WALL})
    res = SliceAverager(SECTION, [0.0, 0.01, 0.02]).run(frame).results
    v1, v2 = sphere_volume(r_small), sphere_volume(r_big)
    assert res.vz_m_s[0, 0] == pytest.approx((-v1 + 2 * v2) / (v1 + v2))
    assert np.isnan(res.vz_m_s[0, 1])
    assert res.solid_fraction[0, 1] == 0 and res.sigma_zz_pa[0, 1] == 0 and res.pressure_pa[0, 1] == 0
    assert res.wall_normal_pa[0, 1] == 0 and res.count[0, 1] == 0
    assert res.sigma_zz_pa[0, 0] == pytest.approx(2.0 / (SECTION.area_m2 * 0.01))


def test_missing_optional_columns_give_nan_and_required_ones_raise():
    frame = make_frame([0.0], [0.0], [0.005], 1e-3)
    res = SliceAverager(SECTION, [0.0, 0.01]).run(frame).results
    for key in ("sigma_zz_pa", "sigma_rr_pa", "pressure_pa", "wall_normal_pa", "wall_shear_pa", "vz_m_s"):
        assert np.isnan(res[key][0, 0]), key
    assert res.solid_fraction[0, 0] > 0 and res.count[0, 0] == 1
    del frame.columns["radius"]
    with pytest.raises(ValueError, match="radius"):
        SliceAverager(SECTION, [0.0, 0.01]).run(frame)


def test_results_shapes_times_and_csv(tmp_path):
    frames = [random_bed(300, seed=s) for s in range(3)]
    for k, fr in enumerate(frames):
        fr.timestep = 1000 * (k + 1)
    frames[2].time_s = 7.5e-3
    edges = np.linspace(0.0, 0.05, 11)
    analysis = SliceAverager(SECTION, edges, time_per_step_s=2e-6).run(frames)
    res = analysis.results
    assert isinstance(res, SliceResults) and analysis.n_frames == 3
    for key in CSV_COLUMNS[3:]:
        assert res[key].shape == (3, 10), key
    assert res.count.dtype == np.int64
    np.testing.assert_array_equal(res.timesteps, [1000, 2000, 3000])
    np.testing.assert_allclose(res.times, [2e-3, 4e-3, 7.5e-3])  # dump TIME item wins
    np.testing.assert_allclose(res.z_centres_m, np.arange(10) * 0.005 + 0.0025)

    path = write_profiles_csv(res, tmp_path / "profiles.csv", time_per_step_s=1e-6)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["profiles.csv"]  # no temp file left
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == "step,time_s,z_m,solid_fraction,sigma_zz_pa,sigma_rr_pa,pressure_pa,wall_normal_pa,wall_shear_pa,K,mu_mobilised,vz_m_s,mean_flow_flux_pa,count".split(",")
    assert len(rows) == 1 + 3 * 10
    # the ratio columns are the ratios of the measured ones, NaN where the denominator is not compressive
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(res.sigma_zz_pa > 0, res.wall_normal_pa / res.sigma_zz_pa, np.nan)
    np.testing.assert_array_equal(res.K, k)
    assert np.isfinite(res.K).any() and np.isfinite(res.mu_mobilised).any()
    data = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(data[:, 0], np.repeat([1000, 2000, 3000], 10))
    np.testing.assert_allclose(data[:, 1], np.repeat([1e-3, 2e-3, 3e-3], 10))
    np.testing.assert_array_equal(data[:, 2], np.tile(res.z_centres_m, 3))
    for c, key in enumerate(DEFAULT_COLUMNS[3:], start=3):
        np.testing.assert_array_equal(data[:, c], res[key].ravel())  # repr round-trips exactly
    assert res.to_rows()[-1][1] == 7.5e-3  # without time_per_step_s: results.times


def test_empty_slices_written_as_nan_velocity(tmp_path):
    frame = make_frame([0.0], [0.0], [0.005], 1e-3, vz=[0.5])
    res = SliceAverager(SECTION, [0.0, 0.01, 0.02]).run(frame).results
    path = write_profiles_csv(res, tmp_path / "p.csv")
    lines = path.read_text().splitlines()
    assert lines[1].split(",")[-3:] == ["0.5", "nan", "1"]         # vz, the mean flow's flux (no stress), count
    assert lines[2].split(",")[1] == "nan" and lines[2].split(",")[-3:] == ["nan", "nan", "0"]


def test_run_from_dump_files(tmp_path):
    frame = random_bed(50, seed=5)
    names = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius", "mass", *STRESS, *WALL]
    frame.columns["vx"] = frame.columns["vy"] = np.zeros(50)
    body = "\n".join(" ".join(repr(float(frame[n][i])) for n in names) for i in range(50))
    for step in (200, 100):
        (tmp_path / f"dump.{step}.txt").write_text(
            f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n50\nITEM: BOX BOUNDS ff ff ff\n"
            f"-0.01 0.01\n-0.01 0.01\n0 0.05\nITEM: ATOMS {' '.join(names)}\n{body}\n")
    edges = np.linspace(0, 0.05, 6)
    res = SliceAverager(SECTION, edges).run(str(tmp_path / "dump.*.txt")).results
    direct = SliceAverager(SECTION, edges).run(frame).results
    np.testing.assert_array_equal(res.timesteps, [100, 200])
    for key in CSV_COLUMNS[3:]:
        np.testing.assert_array_equal(res[key][1], direct[key][0])


def test_frame_analysis_base_and_results():
    class CountAtoms(FrameAnalysis):
        def _prepare(self):
            self.results.n = []

        def _single_frame(self, frame):
            self.results.n.append(frame.n_atoms)

        def _conclude(self):
            self.results.total = sum(self.results.n)

    frames = [make_frame([0.0] * k, [0.0] * k, [0.01] * k, 1e-3) for k in (1, 2, 3)]
    a = CountAtoms().run(frames)
    assert a.results.n == [1, 2, 3] and a.results["total"] == 6 and a.n_frames == 3
    a.run(frames[:1])  # rerun starts afresh
    assert a.results.total == 1 and a.n_frames == 1
    assert isinstance(a.results, Results) and "total" in dir(a.results)
    with pytest.raises(AttributeError):
        a.results.missing
    with pytest.raises(NotImplementedError):
        FrameAnalysis().run(frames)


def test_threaded_and_prefetched_pass_gives_the_serial_results():
    """Analyses fed side by side on threads, with the next frame read ahead, see the frames in order
    and give the serial pass's numbers bit for bit; an analysis that fails raises in the caller."""
    from tubedem.analysis.base import run_analyses

    class Order(FrameAnalysis):
        def _prepare(self):
            self.results.steps = []

        def _single_frame(self, frame):
            self.results.steps.append(frame.timestep)

    frames = [random_bed(400, seed) for seed in range(6)]
    for k, f in enumerate(frames):
        f.timestep = 10 * k
    edges = np.linspace(0.0, 0.05, 11)
    serial = run_analyses(iter(frames), SliceAverager(SECTION, edges), Order(), threads=1)
    for threads, prefetch in ((2, False), (2, True), (1, True), (3, True)):
        got = run_analyses(iter(frames), SliceAverager(SECTION, edges), Order(), threads=threads, prefetch=prefetch)
        assert got[1].results.steps == [0, 10, 20, 30, 40, 50]
        assert got[0].results.keys() == serial[0].results.keys()
        for name, value in serial[0].results.items():
            if isinstance(value, np.ndarray):
                assert np.array_equal(got[0].results[name], value, equal_nan=True), name
            else:
                assert got[0].results[name] == value, name

    class Boom(FrameAnalysis):
        def _single_frame(self, frame):
            if frame.timestep == 20:
                raise ValueError("frame 20")

    with pytest.raises(ValueError, match="frame 20"):
        run_analyses(iter(frames), Order(), Boom(), threads=2, prefetch=True)


def test_large_frame_is_fast():
    n = 100_000
    rng = np.random.default_rng(0)
    section = CircularSection(0.05)
    r = rng.uniform(0.4e-3, 0.6e-3, n)
    rho = np.sqrt(rng.uniform(0, 1, n)) * (section.radius_m - r)
    th = rng.uniform(0, 2 * np.pi, n)
    extra = {name: rng.normal(size=n) for name in STRESS + WALL}
    frame = make_frame(rho * np.cos(th), rho * np.sin(th), rng.uniform(0, 0.1, n), r, vz=rng.normal(size=n), **extra)
    analysis = SliceAverager(section, np.linspace(0, 0.1, 101))
    analysis.run(frame)  # warm-up
    t0 = time.perf_counter()
    analysis.run(frame)
    elapsed = time.perf_counter() - t0
    assert elapsed < 1.0, f"{elapsed:.3f} s for 100k particles x 100 slices"
    solid = (analysis.results.solid_fraction * section.area_m2 * 0.001).sum()
    assert math.isclose(solid, sphere_slab_volume(frame["z"], r, 0.0, 0.1).sum(), rel_tol=1e-10)


def test_the_bed_picture_cuts_the_grains_the_axial_plane_meets(tmp_path):
    from tubedem.analysis.bedplot import bed_cut, plot_bed_cut

    fr = random_bed(300, seed=4)
    c = bed_cut(fr)
    y, r = fr["y"], fr["radius"]
    assert len(c["z_m"]) == int(np.sum(np.abs(y) < r)) > 0
    # a grain's circle of section, and its axial stress -S_zz/V (compression positive)
    cut = np.abs(y) < r
    np.testing.assert_allclose(c["r_m"], np.sqrt(r[cut] ** 2 - y[cut] ** 2))
    np.testing.assert_allclose(c["value"], -fr["c_virial[3]"][cut] / (4 / 3 * np.pi * r[cut] ** 3))
    assert plot_bed_cut(fr, tmp_path / "cut.png", piston_z_m=0.05).stat().st_size > 5000
