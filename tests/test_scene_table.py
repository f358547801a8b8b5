"""Malformed scenes, table-driven: each ends with exit status 2 and one line naming the key, before
anything runs and without creating the output directory (syntax, types, ranges, NaN and infinities,
overflow, contradictions, unreachable targets, hostile strings)."""
from __future__ import annotations

import pytest

from helpers import SMALL_SCENE
from test_scene_errors import _edit

from tubedem.cli import main

E = _edit
S = SMALL_SCENE
CASES = [
    # syntax
    ("toml garbage", "this is [not toml\n", "not valid TOML"),
    ("unterminated string", S.replace('name = "small"', 'name = "small'), "not valid TOML"),
    ("duplicate key", S.replace("seed = 15485863", "seed = 15485863\nseed = 3"), "not valid TOML"),
    ("unknown section", S + "\n[tubes]\ndiameter_m = 0.006\n", "[tubes]"),
    ("unknown key", S.replace("tube_wall = 0.3", "tube_wal = 0.3"), "friction.tube_wal"),
    ("section as value", S.replace("[numerics]", "") + "\nnumerics = 3\n", "numerics"),
    ("missing required", E(S, "bed", "solid_fraction", None), "bed.solid_fraction"),
    ("missing tube width", E(S, "tube", "diameter_m", None), "tube.diameter_m"),
    # types
    ("string for float", E(S, "bed", "length_m", '"long"'), "bed.length_m"),
    ("bool for float", E(S, "piston", "speed_m_s", "true"), "piston.speed_m_s"),
    ("float for int", E(S, "output", "frames", "60.5"), "output.frames"),
    ("string for bool", S + "\n[physics]\ngravity_in_piston_stage = \"yes\"\n", "physics.gravity_in_piston_stage"),
    ("array for float", E(S, "material", "density_kg_m3", "[2500.0]"), "material.density_kg_m3"),
    ("table for float", E(S, "friction", "particle", "{ a = 1 }"), "friction.particle"),
    ("int for string", S.replace('name = "small"', "name = 5"), "scene.name"),
    ("date for float", E(S, "piston", "stroke_m", "1979-05-27"), "piston.stroke_m"),
    # ranges
    ("negative diameter", E(S, "bed", "particle_diameter_m", "-0.001"), "bed.particle_diameter_m"),
    ("zero diameter", E(S, "bed", "particle_diameter_m", "0.0"), "bed.particle_diameter_m"),
    ("negative friction", E(S, "friction", "tube_wall", "-0.1"), "friction.tube_wall"),
    ("friction above 10", E(S, "friction", "particle", "11.0"), "friction.particle"),
    ("zero piston speed", E(S, "piston", "speed_m_s", "0.0"), "piston.speed_m_s"),
    ("poisson 0.5", E(S, "material", "poisson_ratio", "0.5"), "material.poisson_ratio"),
    ("restitution 0", E(S, "material", "restitution", "0.0"), "material.restitution"),
    ("restitution above 1", E(S, "material", "restitution", "1.5"), "material.restitution"),
    ("modulus below the floor", E(S, "material", "youngs_modulus_pa", "1e6"), "material.youngs_modulus_pa"),
    ("phi0 above 0.74", E(S, "bed", "solid_fraction", "0.8"), "bed.solid_fraction"),
    ("phi0 zero", E(S, "bed", "solid_fraction", "0.0"), "bed.solid_fraction"),
    ("seed zero", S.replace("seed = 15485863", "seed = 0"), "scene.seed"),
    ("frames zero", E(S, "output", "frames", "0"), "output.frames"),
    ("negative processes", S + "\n[numerics]\nprocesses = -1\n", "numerics.processes"),
    ("processes 1000", S + "\n[numerics]\nprocesses = 1000\n", "numerics.processes"),
    ("unknown section shape", S.replace("[tube]", '[tube]\nsection = "hexagon"'), "tube.section"),
    ("unknown packing method", S + '\n[packing]\nmethod = "magic"\n', "packing.method"),
    ("dt fraction above 2", S + "\n[numerics]\ndt_fraction_rayleigh = 3.0\n", "numerics.dt_fraction_rayleigh"),
    # NaN and infinities
    ("nan density", E(S, "material", "density_kg_m3", "nan"), "material.density_kg_m3"),
    ("inf length", E(S, "bed", "length_m", "inf"), "bed.length_m"),
    ("-inf stroke", E(S, "piston", "stroke_m", "-inf"), "piston.stroke_m"),
    ("nan friction", E(S, "friction", "tube_wall", "nan"), "friction.tube_wall"),
    ("inf target", E(S, "piston", "target_stress_pa", "inf"), "piston.target_stress_pa"),
    # overflow and absurd magnitudes
    ("density 1e300", E(S, "material", "density_kg_m3", "1e300"), "material.density_kg_m3"),
    ("modulus 1e300", E(S, "material", "youngs_modulus_pa", "1e300"), "material.youngs_modulus_pa"),
    ("diameter 1e-100", E(S, "bed", "particle_diameter_m", "1e-100"), "bed.particle_diameter_m"),
    ("seed 1e20", S.replace("seed = 15485863", "seed = 99999999999999999999"), "scene.seed"),
    ("seed above INT_MAX", S.replace("seed = 15485863", "seed = 4294967311"), "scene.seed"),
    ("length 1e300", E(S, "bed", "length_m", "1e300"), "bed.length_m"),
    ("piston 1e-300 m/s", E(S, "piston", "speed_m_s", "1e-300"), "piston.speed_m_s"),
    ("piston 1e6 m/s", E(S, "piston", "speed_m_s", "1e6"), "piston.speed_m_s"),
    ("too many grains", E(E(E(S, "bed", "length_m", "500.0"), "piston", "stroke_m", "0.1"), "tube", "diameter_m", "0.1"),
     "bed.length_m"),
    ("too many piston steps", E(S, "piston", "speed_m_s", "1e-9"), "piston.speed_m_s"),
    ("pour for ever", S + "\n[pour]\nmax_time_s = 1e4\n", "pour.max_time_s"),
    ("deposition denser than any", S.replace("solid_fraction = 0.55", "solid_fraction = 0.7")
     + '\n[packing]\nmethod = "deposition"\n', "bed.solid_fraction"),
    ("lattice denser than its bulk", S.replace("solid_fraction = 0.55", "solid_fraction = 0.6")
     + '\n[packing]\nmethod = "lattice"\nlattice = "sc"\n', "bed.solid_fraction"),
    ("cohesion 1e300", S + "\n[physics]\ncohesion_energy_density_j_m3 = 1e300\n", "physics.cohesion_energy_density_j_m3"),
    # contradictions
    ("tube narrower than two grains", E(S, "tube", "diameter_m", "0.0015"), "tube.diameter_m"),
    ("stroke longer than bed", E(S, "piston", "stroke_m", "0.03"), "piston.stroke_m"),
    ("bed shorter than two grains", E(E(S, "bed", "length_m", "0.0015"), "piston", "stroke_m", "0.001"), "bed.length_m"),
    ("rectangle widths on a circle", S.replace("[tube]", "[tube]\nwidth_x_m = 0.006"), "tube.width_x_m"),
    ("rectangle without width", S.replace("diameter_m = 0.006", 'section = "rectangle"'), "tube.width_x_m"),
    ("heating without wall friction",
     E(E(S, "friction", "tube_wall", "0.0"), "output", "fit_frames", "2\nfriction_length_fit = false\nwall_heating = true"),
     "output.wall_heating"),
    ("fit without wall friction", E(S, "friction", "tube_wall", "0.0"), "output.friction_length_fit"),
    ("hold without a target load", E(E(S, "piston", "target_stress_pa", "0.0"), "piston", "speed_m_s", "0.1\nhold_frames = 3"),
     "piston.hold_frames"),
    ("unload without a target load", E(E(S, "piston", "target_stress_pa", "0.0"), "piston", "speed_m_s", "0.1\nunload = true"),
     "piston.unload"),
    ("unload with the friction fit", E(S, "piston", "speed_m_s", "0.1\nunload = true"), "piston.unload"),
    ("hold with restart files", E(E(S, "piston", "speed_m_s", "0.1\nhold_frames = 3"), "output", "fit_frames",
                                  "2\nrestart_every_frames = 5"), "piston.hold_frames"),
    ("slice wider than half the bed", E(S, "output", "fit_frames", "2\nslice_width_m = 0.015"), "output.slice_width_m"),
    ("fit window empty", E(S, "output", "fit_frames", "2\nfit_exclude_piston_m = 1.0"), "output.fit_exclude_piston_m"),
    ("unsafe time step", S + "\n[numerics]\ndt_fraction_rayleigh = 0.5\n", "numerics.dt_fraction_rayleigh"),
    ("distribution with the pour", S + '\n[distribution]\nkind = "monodisperse"\ndiameter_m = 0.001\n', "distribution"),
    ("lattice of two sizes", S.replace("solid_fraction = 0.55", "solid_fraction = 0.3\nsize_ratio = 2.0")
     + '\n[packing]\nmethod = "lattice"\n', "packing.method"),
    # hostile strings
    ("newline command in name", S.replace('name = "small"', 'name = "x\\nshell touch PWNED\\n#"'), "scene.name"),
    ("dollar in name", S.replace('name = "small"', 'name = "${HOME}"'), "scene.name"),
    ("quote in name", S.replace('name = "small"', "name = \"it's\""), "scene.name"),
    ("path in name", S.replace('name = "small"', 'name = "../.."'), "scene.name"),
    ("slash in name", S.replace('name = "small"', 'name = "a/b"'), "scene.name"),
    ("ampersand in name", S.replace('name = "small"', 'name = "a&b"'), "scene.name"),
    ("empty name", S.replace('name = "small"', 'name = ""'), "scene.name"),
    ("hash in name", S.replace('name = "small"', 'name = "a#b"'), "scene.name"),
    ("newline in description", S.replace('name = "small"', 'name = "small"\ndescription = "a\\nshell ls"'),
     "scene.description"),
    ("control char in description", S.replace('name = "small"', 'name = "small"\ndescription = "a\\u0007b"'),
     "scene.description"),
]


@pytest.mark.parametrize("name,text,needle", CASES, ids=[c[0] for c in CASES])
def test_malformed_scene_exits_2_one_line_nothing_created(tmp_path, capsys, monkeypatch, name, text, needle):
    from tubedem.run import pipeline

    def must_not_run(*a, **k):
        raise AssertionError(f"scene {name!r} was accepted and started a run")

    monkeypatch.setattr(pipeline.Run, "execute", must_not_run)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert needle in lines[0], lines[0]
    assert "Traceback" not in captured.err and captured.out == ""
    assert not out.exists()


def test_the_table_covers_at_least_sixty_inputs():
    assert len(CASES) >= 60
