"""The suite's fixtures and hooks: the small scene and one LIGGGHTS run of it shared by the engine tests, and
the engine markers' skipping (the shared helpers themselves are the package ``helpers``)."""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from helpers import SMALL_SCENE, assert_documented, run_cli  # noqa: F401 (the fixtures' own)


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
