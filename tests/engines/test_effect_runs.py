"""Runs of small scenes with effects switched off and on: the outputs follow exactly."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from helpers import assert_documented, SMALL_SCENE, run_cli
from tubedem.io.dumps import read_dump

pytestmark = pytest.mark.liggghts

# a shorter bed and stroke than the shared small run: these tests check outputs, not the fit
BASE = SMALL_SCENE.replace("length_m = 0.020", "length_m = 0.012").replace("solid_fraction = 0.55", "solid_fraction = 0.52").replace("stroke_m = 0.0022", "stroke_m = 0.0012")


def _run(tmp_path, extra: str, name: str):
    scene = tmp_path / f"{name}.toml"
    text = BASE
    for section_line in [l for l in extra.strip().splitlines()]:
        text += "\n" + section_line
    scene.write_text(text + "\n")
    out = tmp_path / name
    proc = run_cli("run", scene, "--out", out)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert_documented(out)
    return out, json.loads((out / "summary.json").read_text())


def _header(path):
    with open(path) as fh:
        return next(csv.reader(fh))


def test_frictionless_walls_give_zero_wall_shear_and_only_needed_outputs(tmp_path):
    text = BASE.replace("tube_wall = 0.3", "tube_wall = 0.0")
    scene = tmp_path / "frictionless.toml"
    scene.write_text(text.replace("[output]", "[output]\nfriction_length_fit = false\nstress_profiles = false\n"
                                              "velocity_profiles = false"))
    out = tmp_path / "frictionless"
    proc = run_cli("run", scene, "--out", out)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    cols = _header(out / "profiles.csv")
    assert cols == ["step", "time_s", "z_m", "solid_fraction", "wall_normal_pa", "wall_shear_pa", "count"]
    with open(out / "profiles.csv") as fh:
        rows = list(csv.DictReader(fh))
    shear = np.array([float(r["wall_shear_pa"]) for r in rows])
    normal = np.array([float(r["wall_normal_pa"]) for r in rows])
    assert normal.max() > 0          # the wall is loaded ...
    assert np.all(shear == 0.0)      # ... and carries no shear at all
    frame = read_dump(sorted((out / "dumps").glob("dump.*.txt"))[-1])[-1]
    assert list(frame.names) == ["id", "type", "x", "y", "z", "radius",
                                 "f_force_tube[1]", "f_force_tube[2]", "f_force_tube[3]"]
    assert "friction_length_fit_m" not in summary and "K" not in summary
    assert summary["tube_wall_force_final_n"] == 0.0
    assert not (out / "vtk").exists()
    assert (out / "solid_fraction_profiles.png").exists() and not (out / "axial_stress_profiles.png").exists()
    piston = (out / "inputs" / "in.piston").read_text()
    assert "stress/atom" not in piston.split("Effects on:")[1].split("\n", 1)[1]


def test_wall_heating_and_vtk_when_asked(tmp_path):
    text = BASE.replace("[output]", "[output]\nwall_heating = true\nvtk = true\nfriction_length_fit = false")
    scene = tmp_path / "heating.toml"
    scene.write_text(text + "\n[heating]\nmelt_temperature_rise_k = 1e-9\n")
    out = tmp_path / "heating"
    proc = run_cli("run", scene, "--out", out)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert "wall_heat_flux_w_m2" in _header(out / "profiles.csv")
    frame = read_dump(sorted((out / "dumps").glob("dump.*.txt"))[-1])[-1]
    power = frame["v_wall_power"]
    # friction only takes energy out of the grains: the frictional power is never negative overall
    assert power.sum() > 0 and s["wall_frictional_power_final_w"] > 0
    assert s["wall_temperature_rise_max_k"] > 0 and s["time_to_melt_s"] is not None
    assert len(list((out / "vtk").glob("*.vtk"))) >= s["frames"]


@pytest.mark.parametrize("edits", [
    dict(friction__particle=0.0, friction__tube_wall=0.0, material__restitution=1.0, output__stress_profiles=False,
         output__wall_stress_profiles=False, output__velocity_profiles=False, output__friction_length_fit=False,
         output__stability_checks=False),
    dict(friction__piston=0.3, friction__end_plate=0.3, physics__rolling_friction=0.05,
         physics__cohesion_energy_density_j_m3=1e3, physics__gravity_in_piston_stage=True, output__wall_heating=True,
         output__vtk=True),
], ids=["every_effect_off", "every_effect_on"])
def test_liggghts_accepts_the_rendered_piston_stage(small_run, tmp_path, edits):
    """The rendered script of the extreme effect sets runs (LIGGGHTS parses contact-model lines strictly)."""
    import shutil
    import tomllib
    from tubedem.engines.liggghts import Liggghts, Stage
    from tubedem.engines.render import render_stage
    from tubedem.scene import from_dict
    from tubedem.engines.stages import piston_values

    out, summary, _ = small_run
    data = tomllib.loads(SMALL_SCENE)
    for path, value in edits.items():
        section, key = path.split("__")
        data.setdefault(section, {})[key] = value
    sc = from_dict(data)
    for d in ("inputs", "packing", "dumps", "vtk"):
        (tmp_path / d).mkdir()
    shutil.copy(out / "packing" / "packing.data", tmp_path / "packing")
    shutil.copy(out / "inputs" / "piston.stl", tmp_path / "inputs")
    r = 0.5 * summary["particle_diameter_m"]
    values, _, _ = piston_values(sc, r, r)
    values.pop("target_force", None), values.pop("max_checks", None)
    values.update(steps=200, dump_every=100, thermo_every=50)
    log = Liggghts(tmp_path, progress=False).run(Stage("piston", "in.piston", {}, script_text=render_stage(sc, "piston", values)))
    assert log.n_steps[-1] == 200 and log.n_atoms == summary["n_particles"]


def test_rectangular_tube_run(tmp_path):
    text = BASE.replace("diameter_m = 0.006", 'section = "rectangle"\nwidth_x_m = 0.006\nwidth_y_m = 0.004')
    scene = tmp_path / "rect.toml"
    scene.write_text(text.replace("length_m = 0.012", "length_m = 0.016").replace("stroke_m = 0.0012", "stroke_m = 0.002"))
    out = tmp_path / "rect"
    proc = run_cli("run", scene, "--out", out)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["tube_section"]["kind"] == "rectangle"
    assert s["delta_m"] == pytest.approx(0.006 * 0.004 / 0.02)
    assert s["force_balance_rel_error"] < 0.01 and s["stable"]
    assert 0 < s["mu_mobilised"] <= 1.05 * s["mu_w"] and 0.1 < s["K"] < 1.0
    assert abs(s["friction_length_mobilised_rel_error"]) < 0.3
    frame = read_dump(sorted((out / "dumps").glob("dump.*.txt"))[-1])[-1]
    hx, hy = 0.003, 0.002
    assert np.all(np.abs(frame["x"]) <= hx) and np.all(np.abs(frame["y"]) <= hy)
