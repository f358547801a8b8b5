"""`tubedem pack` and packing.method: the Python generators inside the run directory."""
from __future__ import annotations

import json

import pytest

from helpers import SMALL_SCENE, run_cli
from tubedem.io.datafile import read_data

SCENE = SMALL_SCENE.replace("[piston]", "[packing]\nmethod = \"relaxation\"\n\n[piston]")


def _scene(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_pack_relaxation_writes_the_packing_and_its_statistics(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("pack", _scene(tmp_path, SCENE), "--out", out)
    assert proc.returncode == 0, proc.stderr[-1500:]
    digest = json.loads(proc.stdout)
    stats = json.loads((out / "packing" / "packing.json").read_text())
    assert abs(stats["solid_fraction"] - 0.55) < 0.005 and abs(digest["phi0"] - 0.55) < 0.005
    assert stats["overlap"]["max_over_min_radius"] < 1e-3 and stats["overlap"]["centres_outside_section"] == 0
    assert (out / "packing" / "packing.png").read_bytes()[:4] == b"\x89PNG"
    bed = read_data(out / "packing" / "packing.data")
    assert len(bed["id"]) == stats["n_particles"] == digest["n_particles"]
    assert not (out / "summary.json").exists() and not any((out / "dumps").iterdir())
    refused = run_cli("pack", _scene(tmp_path, SCENE), "--out", out)      # a finished packing needs --overwrite
    assert refused.returncode == 2 and "holds a finished packing" in refused.stderr
    again = tmp_path / "again"
    assert run_cli("pack", _scene(tmp_path, SCENE), "--out", again).returncode == 0
    assert (again / "packing" / "packing.data").read_bytes() == (out / "packing" / "packing.data").read_bytes()


def test_distribution_table_reaches_the_generator(tmp_path):
    text = SCENE + '\n[distribution]\nkind = "uniform"\nmean_diameter_m = 0.001\nrelative_halfwidth = 0.1\n'
    out = tmp_path / "run"
    proc = run_cli("pack", _scene(tmp_path, text), "--out", out)
    assert proc.returncode == 0, proc.stderr[-1500:]
    bed = read_data(out / "packing" / "packing.data")
    d = 2 * bed["radius"]
    assert d.min() >= 0.9e-3 * 0.99 and d.max() <= 1.1e-3 * 1.01 and d.std() > 0.02e-3


@pytest.mark.parametrize("text,needle", [
    (SCENE + '\n[distribution]\nkind = "lognormal"\nmean_diameter_m = 0.001\nsigma = 9.0\n', "distribution.sigma"),
    (SMALL_SCENE + '\n[distribution]\nkind = "monodisperse"\ndiameter_m = 0.001\n', "[distribution] needs a Python"),
    (SCENE.replace('method = "relaxation"', 'method = "lattice"'), "reachable range"),
    (SCENE.replace('method = "relaxation"', 'method = "jiggle"'), "packing.method"),
], ids=["bad sigma", "distribution with pour", "lattice out of reach", "unknown method"])
def test_bad_packing_input_exits_2(tmp_path, text, needle):
    out = tmp_path / "run"
    proc = run_cli("pack", _scene(tmp_path, text), "--out", out)
    assert proc.returncode == 2, proc.stderr[-1500:]
    lines = proc.stderr.strip().splitlines()
    assert needle in lines[-1] and "Traceback" not in proc.stderr
    assert not (out / "packing" / "packing.data").exists()


@pytest.mark.liggghts
def test_deposition_then_liggghts_perturbation(tmp_path):
    text = SMALL_SCENE.replace("solid_fraction = 0.55", "solid_fraction = 0.45").replace(
        "[piston]", "[packing]\nmethod = \"deposition\"\n\n[piston]")
    out = tmp_path / "run"
    proc = run_cli("pack", _scene(tmp_path, text), "--out", out)
    assert proc.returncode == 0, proc.stderr[-1500:]
    stats = json.loads((out / "packing" / "packing.json").read_text())
    assert abs(stats["phi0"] - 0.45) < 0.005 and stats["perturb_time_s"] > 0
    assert stats["packing_max_overlap_over_radius"] < 0.01
    assert "Loop time of" in (out / "logs" / "log.perturb").read_text()
