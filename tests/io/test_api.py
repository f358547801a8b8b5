"""Tests of the Python API (tubedem.api): a run directory opened as typed arrays, its errors, the
package's lazy exports, and running a scene."""
from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

import tubedem
from helpers import SMALL_SCENE
from test_universe import BOX, DENSITY_KG_M3, DT_S, SECTION, STEPS, make_dumps
from tubedem.analysis.slices import DEFAULT_COLUMNS, SliceAverager, write_profiles_csv
from tubedem.api import Profiles, RunResult, Table, unit_of
from tubedem.errors import UserInputError
from tubedem.io.atomic import write_csv_atomic
from tubedem.io.datafile import read_data, write_data
from tubedem.io.dumps import iter_dumps, read_dump

LID_M = 0.0125
N_SLICES = 10
WAVE_COLUMNS = ["time_s", "piston_m", "front_m", "behind_pa", "thickness_m", "used"]


def make_run(run):
    """A finished run directory as the pipeline leaves it, from synthetic dumps (no LIGGGHTS)."""
    paths = make_dumps(run / "dumps")
    (run / "inputs").mkdir()
    (run / "inputs" / "scene.toml").write_text(SMALL_SCENE)
    f = read_dump(paths[0])[0]
    (run / "packing").mkdir()
    write_data(run / "packing" / "packing.data", f["id"], f["type"], f["x"], f["y"], f["z"], f["radius"],
               DENSITY_KG_M3, BOX)
    res = SliceAverager(SECTION, np.linspace(0.0, LID_M, N_SLICES + 1), time_per_step_s=DT_S).run(iter_dumps(paths)).results
    write_profiles_csv(res, run / "profiles.csv", time_per_step_s=DT_S)
    t = (np.array(STEPS) * DT_S).tolist()
    write_csv_atomic(run / "waves.csv", WAVE_COLUMNS,
                     [(ti, LID_M - 0.1 * ti, LID_M - 0.3 * ti, 1e5 * k, 2e-3, int(k > 0)) for k, ti in enumerate(t)])
    write_csv_atomic(run / "instruments.csv", ["frame", "step", "time_s", "max_overlap_over_radius", "piston_work_j"],
                     [(k, s, s * DT_S, 1e-3 * k, 1e-7 * k) for k, s in enumerate(STEPS)])
    summary = {"n_particles": 300, "frames": len(STEPS), "slices": N_SLICES, "bed_length_m": LID_M,
               "timestep_s": DT_S, "profile_columns": list(DEFAULT_COLUMNS), "stable": True, "packing_method": "pour"}
    (run / "summary.json").write_text(json.dumps(summary, indent=1))
    return run


@pytest.fixture
def run_dir(tmp_path):
    return make_run(tmp_path / "run")


def csv_columns(path) -> dict[str, np.ndarray]:
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


# --------------------------------------------------------------------------- a finished run as arrays

def test_profiles_are_the_csv_as_frame_by_slice_arrays(run_dir):
    run = tubedem.open_run(run_dir)
    assert isinstance(run, RunResult) and run.path == run_dir
    prof = run.profiles
    assert isinstance(prof, Profiles) and (prof.n_frames, prof.n_slices) == (len(STEPS), N_SLICES)
    raw = csv_columns(run_dir / "profiles.csv")
    for k in prof.names:
        assert prof[k].dtype == np.float64 and prof[k].shape == (len(STEPS), N_SLICES)
        np.testing.assert_array_equal(prof[k].ravel(), raw[k])
    np.testing.assert_array_equal(prof.sigma_zz_pa, prof["sigma_zz_pa"])
    np.testing.assert_array_equal(prof.step, STEPS)
    np.testing.assert_array_equal(prof.time_s, raw["time_s"][::N_SLICES])
    np.testing.assert_allclose(prof.z_m, 0.5 * (run.slice_edges_m[1:] + run.slice_edges_m[:-1]), rtol=1e-15)
    assert prof.names == tuple(c for c in DEFAULT_COLUMNS if c not in ("step", "time_s", "z_m"))
    assert prof.units["sigma_zz_pa"] == "Pa" and prof.units["vz_m_s"] == "m/s" and prof.units["z_m"] == "m"
    assert prof.units["time_s"] == "s" and prof.units["solid_fraction"] == "1" and prof.units["count"] == "1"
    with pytest.raises(ValueError):
        prof["pressure_pa"][0, 0] = 1.0              # read-only
    with pytest.raises(KeyError, match="has no column 'nope'"):
        prof["nope"]


def test_profiles_equal_the_slice_averager_on_the_frames(run_dir):
    run = tubedem.open_run(run_dir)
    res = SliceAverager(run.section, run.slice_edges_m, time_per_step_s=run.dt_s).run(run.frames()).results
    for k in run.profiles.names:
        np.testing.assert_array_equal(run.profiles[k], res[k])     # the float64 text round-trips exactly
    assert np.nanmax(run.profiles["solid_fraction"]) > 0.1


def test_frames_packing_scene_and_tables(run_dir):
    run = tubedem.open_run(run_dir)
    frames = list(run.frames())
    assert [f.timestep for f in frames] == list(STEPS) and frames[0]["z"].dtype == np.float64
    assert [f.timestep for f in run.frames(start=1, step=2)] == [400, 1200]
    bed = run.packing()
    data = read_data(run_dir / "packing" / "packing.data")
    np.testing.assert_array_equal(bed.positions_m, np.column_stack([data["x"], data["y"], data["z"]]))
    np.testing.assert_array_equal(bed.radii_m, data["radius"])
    np.testing.assert_array_equal(bed.ids, np.arange(1, 301))
    assert bed.z_hi_m == LID_M and bed.section == SECTION
    assert bed.solid_fraction == pytest.approx(np.sum(4 / 3 * np.pi * data["radius"] ** 3) / (SECTION.area_m2 * LID_M))
    assert run.scene.friction.tube_wall == 0.3 and run.stable and run.dt_s == DT_S
    waves = run.waves
    assert isinstance(waves, Table) and len(waves) == len(STEPS) and waves.units["behind_pa"] == "Pa"
    np.testing.assert_array_equal(waves["used"], [0, 1, 1, 1])
    np.testing.assert_allclose(waves["front_m"], LID_M - 0.3 * np.array(STEPS) * DT_S, rtol=1e-15)
    assert run.instruments["piston_work_j"][-1] == pytest.approx(3e-7) and run.instruments.units["piston_work_j"] == "J"
    (run_dir / "waves.csv").unlink()
    assert tubedem.open_run(run_dir).waves is None
    u = run.universe()
    assert u.trajectory.n_frames == len(STEPS) and u.trajectory[1].time == pytest.approx(400 * DT_S)


def test_units_follow_the_column_names():
    assert [unit_of(c) for c in ("wall_heat_flux_w_m2", "momentum_change_n_s", "kinetic_energy_j",
                                 "max_overlap_over_radius", "n_particles", "thickness_m", "frame")] == \
        ["W/m^2", "N s", "J", "1", "1", "m", "1"]


# --------------------------------------------------------------------------- what is not a finished run

def _break(run_dir, how):
    if how == "no directory":
        return run_dir / "missing"
    if how == "failed run":
        (run_dir / "summary.json").unlink()
        (run_dir / "FAILED").write_text("EngineError: LIGGGHTS stage piston stopped\nmore\n")
    elif how == "no summary":
        (run_dir / "summary.json").unlink()
    elif how == "bad json":
        (run_dir / "summary.json").write_text('{"frames": 4,')
    elif how == "json list":
        (run_dir / "summary.json").write_text("[1, 2]")
    elif how == "no profiles":
        (run_dir / "profiles.csv").unlink()
    elif how == "ragged profiles":
        lines = (run_dir / "profiles.csv").read_text().splitlines()
        (run_dir / "profiles.csv").write_text("\n".join(lines[:-1]) + "\n")
    elif how == "text in profiles":
        lines = (run_dir / "profiles.csv").read_text().splitlines()
        lines[3] = lines[3].replace(lines[3].split(",")[4], "abc", 1)
        (run_dir / "profiles.csv").write_text("\n".join(lines) + "\n")
    elif how == "short row":
        lines = (run_dir / "profiles.csv").read_text().splitlines()
        lines[2] = lines[2].rsplit(",", 1)[0]
        (run_dir / "profiles.csv").write_text("\n".join(lines) + "\n")
    elif how == "no z column":
        text = (run_dir / "profiles.csv").read_text()
        (run_dir / "profiles.csv").write_text(text.replace("z_m,", "zz_m,", 1))
    elif how == "empty profiles":
        (run_dir / "profiles.csv").write_text("")
    return run_dir


@pytest.mark.parametrize("how, names", [
    ("no directory", "missing: not found"),
    ("failed run", "no summary.json (not a finished run); FAILED says: EngineError: LIGGGHTS stage piston stopped"),
    ("no summary", "no summary.json"),
    ("bad json", "summary.json: not valid JSON"),
    ("json list", "summary.json: not a JSON object"),
    ("no profiles", "profiles.csv: not found"),
    ("ragged profiles", "profiles.csv: 39 rows are not one per frame and each of 10 slices"),
    ("text in profiles", "profiles.csv, line 4: not all numbers"),
    ("short row", "profiles.csv, line 3: 13 fields, the header has 14"),
    ("no z column", "profiles.csv: no column z_m"),
    ("empty profiles", "profiles.csv: empty"),
])
def test_a_directory_that_is_not_a_finished_run_is_a_one_line_user_error(run_dir, how, names):
    with pytest.raises(UserInputError) as exc:
        tubedem.open_run(_break(run_dir, how))
    message = str(exc.value)
    assert names in message and "\n" not in message
    assert type(exc.value) is UserInputError and exc.value.exit_status == 2   # not a JSONDecodeError or KeyError
    assert exc.value.__suppress_context__ or exc.value.__context__ is None


def test_missing_dumps_and_packing_are_user_errors(run_dir):
    run = tubedem.open_run(run_dir)
    for p in (run_dir / "dumps").iterdir():
        p.unlink()
    (run_dir / "packing" / "packing.data").unlink()
    with pytest.raises(UserInputError, match="no dump.<step>.txt"):
        run.frames()
    with pytest.raises(UserInputError, match="packing.data: not found"):
        run.packing()


# --------------------------------------------------------------------------- the package's exports

def _python(code: str) -> str:
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_the_package_imports_the_api_only_on_first_use():
    out = _python("import sys, tubedem.errors, tubedem.scene\n"
                  "print(sorted(m for m in ('tubedem.api', 'tubedem.io.universe', 'MDAnalysis') if m in sys.modules))\n"
                  "import tubedem\nf = tubedem.open_run\n"
                  "print(f.__module__, 'tubedem.api' in sys.modules, 'MDAnalysis' in sys.modules)")
    assert out.splitlines() == ["[]", "tubedem.api True False"]     # the tables do not need MDAnalysis
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        tubedem.nope
    assert {"open_run", "run_scene", "universe"} <= set(dir(tubedem))


@pytest.mark.parametrize("order", ["package first", "pipeline first"])
def test_run_scene_and_open_run_survive_importing_the_run_subpackage(order):
    steps = ["import tubedem", "a = (tubedem.run_scene, tubedem.open_run, tubedem.universe)", "import tubedem.run.pipeline"]
    if order == "pipeline first":
        steps = [steps[2], steps[0], steps[1]]
    out = _python("\n".join(steps + [
        "import types",
        "print(tubedem.run_scene.__name__, tubedem.open_run.__name__, tubedem.universe.__module__)",
        "print(isinstance(tubedem.run, types.ModuleType), tubedem.run.pipeline.Run.__name__)"]))
    # tubedem.run is and stays the subpackage: the import system rebinds that name on every
    # "import tubedem.run.x", which is why the function is run_scene
    assert out.splitlines() == ["run_scene open_run tubedem.io.universe", "True Run"]


def test_run_scene_runs_the_pipeline_quietly_and_opens_the_result(tmp_path, monkeypatch, small_scene_file):
    import tubedem.run.pipeline
    from tubedem.scene import load

    calls = []

    class FakeRun:
        def __init__(self, scene, out, progress=None, echo=print, overwrite=False):
            calls.append((scene, out, progress, echo))
            self.location = out

        def execute(self):
            make_run(tmp_path / f"out{len(calls)}")
            calls[-1][3]("[piston] a message nobody sees")
            return {}

    monkeypatch.setattr(tubedem.run.pipeline, "Run", FakeRun)
    result = tubedem.run_scene(small_scene_file, tmp_path / "out1")
    scene, out, progress, echo = calls[0]
    assert scene.friction.tube_wall == 0.3 and scene.source == str(small_scene_file)
    assert out == tmp_path / "out1" and progress is False and echo is not print
    assert isinstance(result, RunResult) and result.profiles.n_frames == len(STEPS)
    seen = []
    sc = load(small_scene_file)
    tubedem.run_scene(sc, tmp_path / "out2", echo=seen.append)
    assert calls[1][0] is sc and seen == ["[piston] a message nobody sees"]


# --------------------------------------------------------------------------- on a LIGGGHTS run

@pytest.mark.liggghts
def test_open_run_of_a_liggghts_run(small_run):
    out, summary, _ = small_run
    run = tubedem.open_run(out)
    assert run.summary == summary
    prof = run.profiles
    assert (prof.n_frames, prof.n_slices) == (summary["frames"], summary["slices"])
    assert ["step", "time_s", "z_m", *prof.names] == summary["profile_columns"]
    raw = csv_columns(out / "profiles.csv")
    for k in prof.names:
        np.testing.assert_array_equal(prof[k].ravel(), raw[k])
    res = SliceAverager(run.section, run.slice_edges_m, time_per_step_s=run.dt_s).run(run.frames()).results
    for k in prof.names:
        np.testing.assert_array_equal(prof[k], res[k])
    np.testing.assert_array_equal(prof["count"].sum(axis=1), summary["n_particles"])
    bed = run.packing()
    assert bed.n == summary["n_particles"] and bed.z_hi_m == summary["bed_length_m"]
    assert bed.solid_fraction == pytest.approx(summary["phi0"], rel=0.02)
    assert run.scene.friction.tube_wall == summary["mu_w"]
    if run.instruments is not None:
        assert len(run.instruments) == summary["frames"]


@pytest.mark.liggghts
def test_run_scene_gives_the_run_of_the_command_line(small_run, small_scene_file, tmp_path):
    out, summary, _ = small_run
    result = tubedem.run_scene(small_scene_file, tmp_path / "api_run")
    assert result.path == tmp_path / "api_run" and result.stable
    # the same scene and seed on one process: the same numbers as `tubedem run`
    for key in ("n_particles", "phi0", "K", "friction_length_fit_m", "mu_mobilised", "frames", "slices"):
        assert result.summary[key] == summary[key], key
    cli = tubedem.open_run(out)
    for k in cli.profiles.names:
        np.testing.assert_array_equal(result.profiles[k], cli.profiles[k])
