"""Shared fixtures: a tiny scene, and one LIGGGHTS run of it shared by the engine tests."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SMALL_SCENE = """
[scene]
name = "small"
seed = 15485863

[material]
density_kg_m3 = 2500.0
youngs_modulus_pa = 6.3e9
poisson_ratio = 0.22
restitution = 0.5

[friction]
particle = 0.5
tube_wall = 0.3

[tube]
diameter_m = 0.006

[bed]
particle_diameter_m = 0.001
length_m = 0.020
solid_fraction = 0.55

[piston]
speed_m_s = 0.1
stroke_m = 0.0024
target_stress_pa = 1.0e6

[output]
frames = 60
fit_frames = 2
"""


def pytest_sessionstart(session):
    """With TUBEDEM_REQUIRE_ENGINES=1 (``make test``, so CI) a missing engine stops the suite with an error
    instead of skipping the tests that need it: a run without engines must not pass."""
    if os.environ.get("TUBEDEM_REQUIRE_ENGINES") != "1":
        return
    from tubedem.engines.lammps import lammps_executable

    missing = [name for name, found in (("liggghts", shutil.which("liggghts")), ("lmp (the lammps wheel)",
                                                                              lammps_executable())) if not found]
    if missing:
        raise pytest.UsageError(f"TUBEDEM_REQUIRE_ENGINES=1 and {' and '.join(missing)} not found; "
                                "`make setup` installs both")


def pytest_collection_modifyitems(config, items):
    """Tests marked liggghts or lammps are skipped where that engine is missing (and ``make test``,
    with TUBEDEM_REQUIRE_ENGINES=1, refused to start without it)."""
    from tubedem.engines.lammps import lammps_executable

    missing = {"liggghts": shutil.which("liggghts") is None, "lammps": lammps_executable() is None}
    for item in items:
        for marker, gone in missing.items():
            if gone and marker in item.keywords:
                item.add_marker(pytest.mark.skip(reason=f"{marker} is not installed (make setup installs it)"))


def run_cli(*args, cwd=ROOT, timeout=600):
    """Run ``python -m tubedem.cli.main ...``; returns the CompletedProcess (text)."""
    return subprocess.run([sys.executable, "-m", "tubedem.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def run_scene(text: str, directory: Path, name: str) -> Path:
    """Write scene ``text`` to ``directory/<name>.toml``, run it quietly into ``directory/run`` (asserting
    it finished) and return the run directory."""
    scene = directory / f"{name}.toml"
    scene.write_text(text)
    proc = run_cli("run", scene, "--out", directory / "run", "--quiet")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert_documented(directory / "run")
    return directory / "run"


def assert_documented(run_dir: Path) -> None:
    """Every key of the run's summary.json is in the summary contract (tubedem.run.summary_schema)."""
    from tubedem.run.summary_schema import undocumented_keys

    missing = undocumented_keys(json.loads((Path(run_dir) / "summary.json").read_text()))
    assert not missing, f"summary.json keys not in tubedem.run.summary_schema.SUMMARY: {missing}"


@pytest.fixture(scope="session")
def small_scene_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("scene") / "small.toml"
    p.write_text(SMALL_SCENE)
    return p


@pytest.fixture(scope="session")
def small_run(small_scene_file, tmp_path_factory):
    """One end-to-end run of the small scene: (run_dir, summary, completed process)."""
    if not shutil.which("liggghts"):
        pytest.skip("liggghts is not on PATH")
    out = tmp_path_factory.mktemp("run") / "small"
    proc = run_cli("run", small_scene_file, "--out", out)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert_documented(out)
    return out, json.loads((out / "summary.json").read_text()), proc
