"""An installed wheel runs a stage: the include files are package data, found without the source tree.

The wheel is built from a copy of the repository's package (no stale build/), installed with
``pip install --target`` and run from a folder outside the repository with only that folder on the
path; its run must measure exactly what the same scene measures run from the source tree.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import pytest

from helpers import ROOT, SMALL_SCENE
from tubedem.engines.includes import include_files

# the smallest bed of the suite's scenes that still presses to its target: 270 grains, 8 frames
TINY_SCENE = (SMALL_SCENE.replace('name = "small"', 'name = "tiny"').replace("length_m = 0.020", "length_m = 0.010")
              .replace("solid_fraction = 0.55", "solid_fraction = 0.50").replace("stroke_m = 0.0024", "stroke_m = 0.0010")
              .replace("frames = 60", "frames = 8"))
TIMING = ("stage_wall_time_s", "cost_s", "cost_over_piston_stage")


def _setuptools_builds() -> bool:
    """The interpreter's setuptools builds this pyproject (PEP 639 license: setuptools >= 77)."""
    try:
        return int(version("setuptools").split(".")[0]) >= 77
    except (PackageNotFoundError, ValueError):
        return False


def _flat(d: dict, pre: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if k in TIMING:
            continue
        out.update(_flat(v, f"{pre}{k}.") if isinstance(v, dict) else {pre + k: v})
    return out


@pytest.mark.liggghts
@pytest.mark.slow
def test_installed_wheel_runs_a_scene_as_the_source_tree(tmp_path):
    assert TINY_SCENE.count("0.010") == 1 and "frames = 8" in TINY_SCENE
    scene = tmp_path / "tiny.toml"
    scene.write_text(TINY_SCENE)
    env = {k: v for k, v in os.environ.items() if k != "TUBEDEM_ROOT"}
    # the reference run from the source tree, while the wheel builds
    reference = subprocess.Popen([sys.executable, "-m", "tubedem.cli", "run", scene, "--out", tmp_path / "ref",
                                  "--quiet"], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        src = tmp_path / "src"
        shutil.copytree(ROOT / "python", src / "python",
                        ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "build", "*.pyc"))
        for f in ("pyproject.toml", "README.md"):
            shutil.copy2(ROOT / f, src / f)
        # offline with the interpreter's setuptools when it builds this pyproject, else pip fetches setuptools>=77
        isolation = ["--no-build-isolation"] if _setuptools_builds() else []
        build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", *isolation,
                                "-w", tmp_path / "dist", src],
                               env=env, capture_output=True, text=True, timeout=300)
        assert build.returncode == 0, build.stderr[-3000:]
        (wheel,) = (tmp_path / "dist").glob("tubedem-*.whl")
        names = set(zipfile.ZipFile(wheel).namelist())
        assert {f"tubedem/data/inputs/{f.name}" for f in include_files()} <= names
        site = tmp_path / "site"
        inst = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", site, wheel],
                              env=env, capture_output=True, text=True, timeout=300)
        assert inst.returncode == 0, inst.stderr[-3000:]
    finally:
        ref_err = reference.communicate(timeout=600)[1]
    assert reference.returncode == 0, ref_err[-3000:]

    work = tmp_path / "elsewhere"
    work.mkdir()
    env["PYTHONPATH"] = str(site)
    where = subprocess.run([sys.executable, "-c", "import tubedem.engines.includes as i; print(i.include_dir())"],
                           cwd=work, env=env, capture_output=True, text=True, check=True).stdout.strip()
    assert Path(where) == site / "tubedem" / "data" / "inputs"
    proc = subprocess.run([site / "bin" / "tubedem", "run", scene, "--out", "run", "--quiet"], cwd=work, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    explain = subprocess.run([site / "bin" / "tubedem", "explain", scene], cwd=work, env=env, capture_output=True,
                             text=True, timeout=120)
    assert explain.returncode == 0 and "compute virial all stress/atom virial" in explain.stdout, explain.stderr

    ref = json.loads((tmp_path / "ref" / "summary.json").read_text())
    got = json.loads((work / "run" / "summary.json").read_text())
    assert got["n_particles"] == ref["n_particles"] == 270
    assert got["phi0"] == ref["phi0"] and abs(got["phi0"] - 0.50) < 1e-12
    assert got["piston_stress_final_pa"] == ref["piston_stress_final_pa"] > 1.0e6      # pressed to its target
    assert got["steps"] == ref["steps"]
    assert _flat(got) == _flat(ref)
    assert (work / "run" / "profiles.csv").read_text() == (tmp_path / "ref" / "profiles.csv").read_text()
    for f in include_files():
        assert (work / "run" / "inputs" / f.name).read_text() == f.read_text()
