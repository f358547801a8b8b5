"""What the tests share, as a package (not through conftest): the repository root, the small scene, and
running the command line.

``run_cli(*args)`` runs ``python -m tubedem.cli ...`` and returns the CompletedProcess; ``run_scene(text,
directory, name)`` runs a scene quietly and returns its run directory; ``assert_documented(run_dir)``
holds its summary.json to the summary contract. The scenes the engine tests and bench/seeds_bench.py
share are in :mod:`helpers.scenes`, the seed bounds in :mod:`helpers.seedbounds`.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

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


def run_cli(*args, cwd=ROOT, timeout=600):
    """Run ``python -m tubedem.cli.main ...``; returns the CompletedProcess (text)."""
    return subprocess.run([sys.executable, "-m", "tubedem.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def run_scene(text: str, directory: Path, name: str, *args) -> Path:
    """Write scene ``text`` to ``directory/<name>.toml``, run it quietly into ``directory/run`` (asserting
    it finished; ``args``: more options of `tubedem run`) and return the run directory."""
    scene = directory / f"{name}.toml"
    scene.write_text(text)
    proc = run_cli("run", scene, "--out", directory / "run", "--quiet", *args)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert_documented(directory / "run")
    return directory / "run"


def assert_documented(run_dir: Path) -> None:
    """Every key of the run's summary.json is in the summary contract (tubedem.run.summary_schema)."""
    from tubedem.run.summary_schema import undocumented_keys

    missing = undocumented_keys(json.loads((Path(run_dir) / "summary.json").read_text()))
    assert not missing, f"summary.json keys not in tubedem.run.summary_schema.SUMMARY: {missing}"
