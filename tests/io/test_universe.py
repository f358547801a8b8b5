"""Tests of tubedem.io.universe and tubedem.analysis.mda: the MDAnalysis universe of a run's dumps,
the slice averager and g(r) on it, against the float64 dump reader and brute-force counts."""
from __future__ import annotations

import json
import warnings

import MDAnalysis as mda
import numpy as np
import pytest
from scipy.spatial.distance import cdist

import tubedem
from tubedem.analysis.mda import SliceAnalysis, radial_distribution
from tubedem.analysis.slices import CSV_COLUMNS, SliceAverager, write_profiles_csv
from tubedem.geometry import CircularSection
from tubedem.io.datafile import write_data
from tubedem.io.dumps import DumpError, iter_dumps, read_dump
from tubedem.io.universe import DumpFramesReader, dump_paths, timestep_frame, universe

SECTION = CircularSection(diameter_m=0.006)
DT_S = 2.5e-7
DENSITY_KG_M3 = 2500.0
BOX = np.array([[-0.00315, 0.00315], [-0.00315, 0.00315], [-1e-4, 0.0125]])   # as a run's: 0.1 mm below the end plate
COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius", "mass",
           *[f"c_virial[{k}]" for k in range(1, 7)], *[f"f_force_tube[{k}]" for k in range(1, 4)]]
STEPS = (0, 400, 800, 1200)
# relative spacing of float32 numbers: rounding a float64 to float32 moves it by at most half of it
F32_HALF_ULP = 2.0 ** -24


def _bed(n: int, seed: int):
    """Random grains inside the tube between the end plate and z = 12 mm, with every dump column."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.35e-3, 0.5e-3, n)
    rho = np.sqrt(rng.uniform(0, 1, n)) * (SECTION.radius_m - r)
    th = rng.uniform(0, 2 * np.pi, n)
    cols = {"id": rng.permutation(n) + 1.0, "type": rng.integers(1, 3, n).astype(float),
            "x": rho * np.cos(th), "y": rho * np.sin(th), "z": rng.uniform(r, 0.012 - r),
            "vx": rng.normal(0, 0.01, n), "vy": rng.normal(0, 0.01, n), "vz": rng.normal(-0.05, 0.02, n), "radius": r,
            "mass": 2500.0 * 4.0 / 3.0 * np.pi * r**3}
    cols.update({f"c_virial[{k}]": rng.normal(-1e-6, 1e-6, n) for k in range(1, 7)})
    cols.update({f"f_force_tube[{k}]": rng.normal(0, 1e-2, n) for k in range(1, 4)})
    return cols


def write_dump(path, step: int, cols: dict, box=BOX, boundary="ff ff ff"):
    """A LAMMPS custom text dump of one frame, columns in the order of a run's dumps."""
    n = len(cols["id"])
    lines = ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", str(n), f"ITEM: BOX BOUNDS {boundary}"]
    lines += [f"{float(lo)!r} {float(hi)!r}" for lo, hi in box]
    lines.append("ITEM: ATOMS " + " ".join(COLUMNS) + " ")
    for i in range(n):
        lines.append(" ".join(str(int(cols[c][i])) if c in ("id", "type") else repr(float(cols[c][i]))
                              for c in COLUMNS) + " ")
    path.write_text("\n".join(lines) + "\n")
    return path


def make_dumps(directory, n: int = 300, steps=STEPS, seed: int = 7):
    """``dumps/dump.<step>.txt`` of a bed moving by its velocities; the grains keep their ids."""
    directory.mkdir(parents=True, exist_ok=True)
    cols = _bed(n, seed)
    paths = []
    for step in steps:
        moved = dict(cols, z=cols["z"] + cols["vz"] * step * DT_S * 40)
        paths.append(write_dump(directory / f"dump.{step}.txt", step, moved))
    return paths


def edges_clear_of_centres(paths, n_slices: int = 12, margin_m: float = 1e-8) -> np.ndarray:
    """Equal slices over the bed with no grain centre within ``margin_m`` of an edge in any frame, so that
    float32 rounding of z cannot move a centre into another slice (a jump of the centre-based columns)."""
    z = np.concatenate([f["z"] for f in iter_dumps(paths)])
    for shift in np.linspace(0.0, 0.5, 11):
        dz = 0.0125 / (n_slices + 1)
        edges = (np.arange(n_slices + 1) + shift) * dz
        if np.min(np.abs(z[:, None] - edges[None, :])) > margin_m:
            return edges
    raise AssertionError("no slicing clear of the centres")


@pytest.fixture
def dumps(tmp_path):
    return make_dumps(tmp_path / "run" / "dumps")


# --------------------------------------------------------------------------- the universe

def test_positions_velocities_and_columns_match_the_float64_dumps(dumps):
    u = universe(dumps[0].parent, dt_s=DT_S)
    assert u.trajectory.n_frames == len(STEPS) and u.atoms.n_atoms == 300
    for ts, frame in zip(u.trajectory, iter_dumps(dumps)):
        assert ts.data["step"] == frame.timestep and ts.time == pytest.approx(frame.timestep * DT_S, rel=1e-15)
        pos = np.column_stack([frame["x"], frame["y"], frame["z"]])
        # float32: each coordinate is the float64 value rounded once, at most half a float32 spacing off
        assert ts.positions.dtype == np.float32
        np.testing.assert_array_equal(ts.positions, pos.astype(np.float32))
        assert np.all(np.abs(ts.positions - pos) <= F32_HALF_ULP * np.abs(pos))
        np.testing.assert_array_equal(ts.velocities, np.column_stack([frame["vx"], frame["vy"], frame["vz"]]).astype(np.float32))
        for name in COLUMNS:
            if name not in ("x", "y", "z", "vx", "vy", "vz"):
                assert ts.data[name].dtype == np.float64
                np.testing.assert_array_equal(ts.data[name], frame[name])   # float64, sorted by id
        np.testing.assert_array_equal(ts.data["box_m"], BOX)               # the absolute origin is kept
        assert ts.dimensions is None                                       # fixed walls: nothing periodic
    np.testing.assert_array_equal(u.atoms.ids, np.arange(1, 301))
    assert u.trajectory.dt == pytest.approx(400 * DT_S)


def test_mdanalysis_own_reader_moves_the_origin_which_this_reader_keeps(dumps):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # "Guessed all Masses to 1.0"
        theirs = mda.Universe(str(dumps[1]), format="LAMMPSDUMP", additional_columns=True)
    ours = universe(dumps[1])
    origin = BOX[:, 0]
    # MDAnalysis 2.11: x y z in float32 minus the box origin; z of every grain is 0.1 mm too high
    np.testing.assert_allclose(theirs.atoms.positions + origin, ours.atoms.positions, rtol=0, atol=1e-9)
    assert np.min(theirs.atoms.positions[:, 2] - ours.atoms.positions[:, 2]) == pytest.approx(1e-4, rel=1e-3)
    np.testing.assert_array_equal(theirs.trajectory.ts.data["radius"], ours.trajectory.ts.data["radius"])
    assert theirs.trajectory.ts.dimensions is not None                  # ... and a periodic box


def test_topology_of_a_run_directory_with_masses_from_the_data_file(dumps):
    run = dumps[0].parent.parent
    f = read_dump(dumps[0])[0]
    (run / "packing").mkdir()
    write_data(run / "packing" / "packing.data", f["id"], f["type"], f["x"], f["y"], f["z"], f["radius"],
               DENSITY_KG_M3, BOX)
    (run / "summary.json").write_text(json.dumps({"timestep_s": DT_S}))
    u = tubedem.universe(run)
    assert u.trajectory.ts.time == 0.0 and u.trajectory[2].time == pytest.approx(800 * DT_S, rel=1e-15)
    np.testing.assert_array_equal(u.atoms.radii, f["radius"])
    np.testing.assert_allclose(u.atoms.masses, DENSITY_KG_M3 * 4 / 3 * np.pi * f["radius"] ** 3, rtol=1e-15)
    np.testing.assert_array_equal(u.atoms.types, f["type"].astype(int).astype(str))
    assert len(u.select_atoms("type 1")) == int(np.sum(f["type"] == 1))


def test_frames_of_the_universe_are_dump_frames(dumps):
    u = universe(dumps)
    ts = u.trajectory[3]
    fr = timestep_frame(ts)
    assert fr.timestep == 1200 and fr.time_s is None and fr.n_atoms == 300
    np.testing.assert_array_equal(fr["z"], ts.positions[:, 2].astype(np.float64))
    ag = u.atoms[::3]
    sub = timestep_frame(ts, ag)
    np.testing.assert_array_equal(sub["c_virial[3]"], ts.data["c_virial[3]"][::3])
    assert sub.n_atoms == 100


def test_reader_refuses_what_is_not_one_frame_per_file_of_the_same_grains(tmp_path, dumps):
    with pytest.raises(FileNotFoundError, match="no such run directory"):
        universe(tmp_path / "not_there")
    (tmp_path / "nodumps").mkdir()
    with pytest.raises(FileNotFoundError, match="no dump.<step>.txt"):
        universe(tmp_path / "nodumps")
    two = tmp_path / "two.txt"
    two.write_text(dumps[0].read_text() + dumps[1].read_text())
    with pytest.raises(DumpError, match="holds 2 frames"):
        universe(two)
    other = write_dump(tmp_path / "dump.9.txt", 9, _bed(299, 1))
    with pytest.raises(DumpError, match="other ids"):
        universe([dumps[0], other]).trajectory[1]
    assert [p.name for p in dump_paths(dumps[0].parent)] == [f"dump.{s}.txt" for s in STEPS]   # by step, not by text


def test_reader_copies_and_pickles_with_its_frames(dumps):
    import pickle

    u = universe(dumps, dt_s=DT_S)
    u2 = pickle.loads(pickle.dumps(u))
    assert isinstance(u2.trajectory, DumpFramesReader)
    np.testing.assert_array_equal(u2.trajectory[2].positions, u.trajectory[2].positions)
    assert u.trajectory.copy()[1].data["step"] == 400


# --------------------------------------------------------------------------- the slice averager on a universe

def _assert_slices_equal(mda_results, f64_results, fields=CSV_COLUMNS[3:]):
    # Positions and velocities are float32 in the universe: each is off by at most 2^-24 of its value.
    # A sphere-slab volume moves by at most pi r^2 dz, so a grain's volume fraction in a slice by at
    # most (3/4) dz / r <= (3/4) (z/r) 2^-24, about 1.5e-6 for z/r = 34 here (a 12 mm bed of 0.35 mm
    # radii); relative to the largest value of a column a tolerance of 1e-5 leaves a margin of 6.
    for k in fields:
        a, b = mda_results[k], f64_results[k]
        assert a.shape == b.shape
        if k == "count" or np.all(np.isnan(b)):
            np.testing.assert_array_equal(a, b)      # exact, or NaN (no such dump column) in both
        else:
            np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-5 * np.nanmax(np.abs(b)), err_msg=k)
    np.testing.assert_array_equal(mda_results.timesteps, f64_results.timesteps)
    np.testing.assert_allclose(mda_results.times, f64_results.times, rtol=1e-15)


def test_slice_analysis_matches_the_slice_averager_within_float32(dumps):
    edges = edges_clear_of_centres(dumps)
    u = universe(dumps, dt_s=DT_S)
    ana = SliceAnalysis(u, SECTION, edges).run()
    ref = SliceAverager(SECTION, edges, time_per_step_s=DT_S).run(iter_dumps(dumps)).results
    _assert_slices_equal(ana.results, ref)
    np.testing.assert_array_equal(ana.frames, np.arange(len(STEPS)))
    # the solid fraction is not trivially small: the test compares real averages
    assert 0.05 < np.nanmean(ref["solid_fraction"]) < 0.6
    # the results are SliceResults: they write the same profiles.csv
    out = write_profiles_csv(ana.results, dumps[0].parent / "p.csv", time_per_step_s=DT_S)
    assert out.read_text().count("\n") == len(STEPS) * (len(edges) - 1) + 1


def test_slice_analysis_frames_and_atom_groups(dumps):
    edges = edges_clear_of_centres(dumps)
    u = universe(dumps, dt_s=DT_S)
    ana = SliceAnalysis(u, SECTION, edges).run(start=1, step=2, verbose=False)
    ref = SliceAverager(SECTION, edges, time_per_step_s=DT_S).run([read_dump(dumps[k])[0] for k in (1, 3)]).results
    _assert_slices_equal(ana.results, ref)

    small = u.select_atoms("type 2")
    ana = SliceAnalysis(small, SECTION, edges).run()

    def only_type_2(frame):
        keep = frame["type"] == 2
        frame.columns = {k: v[keep] for k, v in frame.columns.items()}
        return frame

    ref = SliceAverager(SECTION, edges, time_per_step_s=DT_S).run(map(only_type_2, iter_dumps(dumps))).results
    _assert_slices_equal(ana.results, ref)
    assert ana.results["count"].sum() < 0.6 * 300 * len(STEPS)


def test_slice_analysis_checks_its_edges_at_once(dumps):
    with pytest.raises(ValueError, match="strictly increasing"):
        SliceAnalysis(universe(dumps), SECTION, [0.0, 0.002, 0.001])


# --------------------------------------------------------------------------- g(r)

def test_pair_counts_equal_brute_force():
    rng = np.random.default_rng(3)
    section = CircularSection(diameter_m=0.01)
    n = 600
    rho = np.sqrt(rng.uniform(0, 1, n)) * section.radius_m
    th = rng.uniform(0, 2 * np.pi, n)
    p = np.column_stack([rho * np.cos(th), rho * np.sin(th), rng.uniform(0, 0.02, n)]).astype(np.float32).astype(float)
    r_max = 2e-3
    g = radial_distribution(p, section, r_max_m=r_max, n_bins=20, z_hi_m=0.02)
    ref = (np.hypot(p[:, 0], p[:, 1]) <= section.radius_m - r_max) & (p[:, 2] >= r_max) & (p[:, 2] <= 0.02 - r_max)
    d = cdist(p[ref], p)
    d = d[(d > 0) & (d <= r_max)]
    np.testing.assert_array_equal(g.pairs, np.histogram(d, bins=20, range=(0, r_max))[0])
    assert g.n_reference == ref.sum() and g.n_frames == 1
    core = np.pi * (section.radius_m - r_max) ** 2 * (0.02 - 2 * r_max)
    assert g.number_density_m3 == pytest.approx(ref.sum() / core, rel=1e-12)
    shells = 4 / 3 * np.pi * np.diff(g.edges_m ** 3)
    np.testing.assert_allclose(g.g, g.pairs / (ref.sum() * g.number_density_m3 * shells), rtol=1e-12)


def test_uncorrelated_centres_have_g_of_one():
    rng = np.random.default_rng(11)
    n, radius, length = 10000, 1.0, 4.0
    rho = np.sqrt(rng.uniform(0, 1, n)) * radius
    th = rng.uniform(0, 2 * np.pi, n)
    p = np.column_stack([rho * np.cos(th), rho * np.sin(th), rng.uniform(0, length, n)])
    g = radial_distribution(p, CircularSection(2 * radius), r_max_m=0.25, n_bins=10, z_hi_m=length)
    # about 5e3 reference points: the density they estimate is 1.4% uncertain (1/sqrt(n)), the outer
    # shells' counts (5e4 pairs each) less; a wrong normalisation (the whole tube's density, the
    # self pairs, the shells cut by the wall) would be off by 10% or more
    assert g.n_reference == pytest.approx(n * 0.75 ** 2 * 3.5 / 4, rel=0.04)
    np.testing.assert_allclose(g.g[3:], 1.0, atol=0.05)
    assert abs(np.mean(g.g[3:]) - 1.0) < 0.03


def test_simple_cubic_lattice_has_six_then_twelve_neighbours():
    a = 1e-3
    ax = np.arange(-6, 7) * a
    x, y, z = np.meshgrid(ax, ax, np.arange(0, 21) * a, indexing="ij")
    p = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    section = CircularSection(diameter_m=0.0121)
    p = p[np.hypot(p[:, 0], p[:, 1]) < section.radius_m]
    g = radial_distribution(p, section, r_max_m=1.5 * a, n_bins=10, z_hi_m=20 * a)   # a, sqrt(2) a mid-bin
    per_grain = g.pairs / g.n_reference
    assert per_grain[np.searchsorted(g.edges_m, a) - 1] == 6.0
    assert per_grain[np.searchsorted(g.edges_m, np.sqrt(2) * a) - 1] == 12.0
    assert per_grain.sum() == 18.0
    assert g.r_m[np.argmax(g.g)] == pytest.approx(a, abs=0.05 * a)


def test_radial_distribution_of_a_universe_averages_its_frames(dumps):
    u = universe(dumps)
    one = [radial_distribution(u, SECTION, r_max_m=1e-3, n_bins=8, start=k, stop=k + 1) for k in range(len(STEPS))]
    both = radial_distribution(u, SECTION, r_max_m=1e-3, n_bins=8)
    np.testing.assert_array_equal(both.pairs, sum(o.pairs for o in one))
    assert both.n_frames == len(STEPS)
    assert both.n_reference == pytest.approx(np.mean([o.n_reference for o in one]))
    # spheres do not overlap much in a packing, but these are random: pairs closer than r_1 + r_2 exist
    assert both.pairs[0] > 0


def test_radial_distribution_refuses_a_range_wider_than_the_bed():
    p = np.zeros((5, 3))
    with pytest.raises(ValueError, match="r_max_m"):
        radial_distribution(p, SECTION, r_max_m=0.01, z_hi_m=0.001)
    with pytest.raises(ValueError, match="positive"):
        radial_distribution(p, SECTION, r_max_m=0.0)


# --------------------------------------------------------------------------- on a LIGGGHTS run

@pytest.mark.liggghts
def test_universe_of_a_run_equals_its_float64_dumps(small_run):
    out, summary, _ = small_run
    u = tubedem.universe(out)
    assert u.trajectory.n_frames == summary["frames"] and u.atoms.n_atoms == summary["n_particles"]
    for ts, frame in zip(u.trajectory, iter_dumps(str(out / "dumps" / "dump.*.txt"))):
        assert ts.data["step"] == frame.timestep
        assert ts.time == pytest.approx(frame.timestep * summary["timestep_s"], rel=1e-15)
        pos = np.column_stack([frame["x"], frame["y"], frame["z"]])
        assert np.all(np.abs(ts.positions - pos) <= F32_HALF_ULP * np.abs(pos))
        np.testing.assert_array_equal(ts.data["f_force_tube[3]"], frame["f_force_tube[3]"])
    assert np.sum(u.atoms.masses) == pytest.approx(summary["density_kg_m3"] * np.sum(4 / 3 * np.pi * u.atoms.radii ** 3))


@pytest.mark.liggghts
def test_slice_analysis_of_a_run_reproduces_its_profiles(small_run):
    out, summary, _ = small_run
    run = tubedem.open_run(out)
    edges = run.slice_edges_m
    ana = SliceAnalysis(run.universe(), run.section, edges).run()
    prof = run.profiles
    # the volume-weighted columns are continuous in z: float32 positions move them by ~1e-6 (see above)
    for k in ("solid_fraction", "sigma_zz_pa", "sigma_rr_pa", "pressure_pa", "vz_m_s"):
        np.testing.assert_allclose(ana.results[k], prof[k], rtol=1e-5, atol=1e-5 * np.nanmax(np.abs(prof[k])), err_msg=k)
    # the centre-based ones jump where a float32 centre crosses a slice edge: exact unless one is that close
    near = 0
    for frame in run.frames():
        z = frame["z"]
        near += int(np.sum(np.min(np.abs(z[:, None] - edges[None, :]), axis=1) <= 2 * F32_HALF_ULP * np.abs(z)))
    assert np.abs(ana.results["count"] - prof["count"]).sum() <= 2 * near
    for k in ("wall_normal_pa", "wall_shear_pa"):
        tot = prof[k].sum(axis=1)
        np.testing.assert_allclose(ana.results[k].sum(axis=1), tot, rtol=1e-5, atol=1e-5 * np.max(np.abs(tot)), err_msg=k)
        if near == 0:
            np.testing.assert_allclose(ana.results[k], prof[k], rtol=1e-5, atol=1e-5 * np.nanmax(np.abs(prof[k])))
    np.testing.assert_allclose(ana.results.times, prof.time_s, rtol=1e-12)


@pytest.mark.liggghts
def test_packing_g_of_r_has_its_contact_peak_at_one_diameter(small_run):
    out, summary, _ = small_run
    run = tubedem.open_run(out)
    bed = run.packing()
    d = summary["particle_diameter_m"]
    g = radial_distribution(bed.positions_m, bed.section, r_max_m=1.5 * d, n_bins=30,
                            z_lo_m=bed.z_lo_m, z_hi_m=bed.z_hi_m)
    # no overlaps above 1% of a radius (test_run.py): no pair closer than 0.99 d, the peak at contact
    assert g.pairs[g.r_m < 0.95 * d].sum() == 0
    assert 0.95 * d <= g.r_m[np.argmax(g.g)] <= 1.1 * d and g.g.max() > 2.0
    assert g.n_reference > 0


def _fake_run(dumps):
    """A run directory around the dumps fixture: packing.data, summary.json and profiles.csv."""
    run = dumps[0].parent.parent
    f = read_dump(dumps[0])[0]
    (run / "packing").mkdir(exist_ok=True)
    write_data(run / "packing" / "packing.data", f["id"], f["type"], f["x"], f["y"], f["z"], f["radius"],
               DENSITY_KG_M3, BOX)
    (run / "summary.json").write_text(json.dumps({"timestep_s": DT_S}))
    res = SliceAverager(SECTION, edges_clear_of_centres(dumps)).run(iter_dumps(dumps)).results
    write_profiles_csv(res, run / "profiles.csv", time_per_step_s=DT_S)
    return run


def test_export_writes_every_frame_in_mm_and_refuses_to_overwrite(dumps, tmp_path):
    """tubedem export: the frames of a run as XYZ and PDB in mm (radius as the PDB B-factor); a second
    export onto the same file is one line and exit 2, the file untouched."""
    import MDAnalysis as mda
    from helpers import run_cli

    run = _fake_run(dumps)
    frames = list(tubedem.open_run(run).frames())
    out = tmp_path / "bed.xyz"
    proc = run_cli("export", run, "--to", "xyz", "--out", out)
    assert proc.returncode == 0, proc.stderr
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # MDAnalysis guessing masses and elements of an XYZ file
        u = mda.Universe(str(out))
    assert u.trajectory.n_frames == len(frames)
    for ts, f in zip(u.trajectory, frames):
        assert np.allclose(ts.positions[:, 2], 1e3 * f["z"], atol=1e-5)
    pdb = tmp_path / "bed.pdb"
    assert run_cli("export", run, "--to", "pdb", "--out", pdb).returncode == 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = mda.Universe(str(pdb))
    assert np.allclose(p.atoms.tempfactors, 1e3 * frames[0]["radius"], atol=1e-2)
    before = out.read_bytes()
    proc = run_cli("export", run, "--to", "xyz", "--out", out)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "exists" in proc.stderr
    assert out.read_bytes() == before
    proc = run_cli("export", run, "--to", "mol2", "--out", tmp_path / "x.mol2")
    assert proc.returncode == 2 and "allowed: xyz" in proc.stderr
