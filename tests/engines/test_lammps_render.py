"""The piston stage rendered for LAMMPS (tubedem.engines.lammps): the contact law mapped onto
LIGGGHTS' (docs/theory.md 2.7), the thermo and dump columns under LIGGGHTS' names so that every
analysis reads either engine, only the effects a scene calls for, refusals of what LAMMPS does not
render (one line, exit 2, before anything runs), and no scene text becoming a command."""
from __future__ import annotations

import math
import tomllib

import pytest

from helpers import SMALL_SCENE, run_cli
from helpers.lmpscript import Script
from test_render_injection import HOSTILE, STRING_KEYS, _commands
from tubedem.engines.lammps import lammps_values, render_piston, tangential_damping_ratio
from tubedem.engines.render import render_stage
from tubedem.engines.stages import nominal_values
from tubedem.errors import SceneError, UserInputError
from tubedem.scene import from_dict


def scene(**edits):
    data = tomllib.loads(SMALL_SCENE)
    data.setdefault("numerics", {})["engine"] = "lammps"
    for path, value in edits.items():
        section, key = path.split("__")
        data.setdefault(section, {})[key] = value
    return from_dict(data)


def values(sc):
    return lammps_values(nominal_values(sc)["piston"], sc, 0.0005, 0.02)


def lammps(sc) -> Script:
    return Script(render_piston(sc, values(sc)))


def test_the_contact_law_is_liggghts_hertz_with_its_damping_and_friction():
    s = lammps(scene())
    (pc,) = s.named("pair_coeff")
    assert s.pair_style() == ["pair_style", "granular"]
    e, nu = 6.3e9, 0.22
    assert pc[3:7] == ["hertz/material", repr(e), "0.5", repr(nu)]
    # tangential: Mindlin k_t = 8 G* a (NULL), damping sqrt(S_t/S_n) of the normal one, mu_p
    i = pc.index("tangential")
    assert pc[i + 1:i + 5] == ["mindlin", "NULL", repr(tangential_damping_ratio(nu)), "0.5"]
    # sqrt(8 G*/(2 E*)) with E* = E/(2(1 - nu^2)), G* = G/(2(2 - nu)), G = E/(2(1 + nu))
    e_star, g_star = e / (2 * (1 - nu**2)), e / (2 * (1 + nu)) / (2 * (2 - nu))
    assert tangential_damping_ratio(nu) == pytest.approx(math.sqrt(8 * g_star / (2 * e_star)), rel=1e-12)
    assert pc[-2:] == ["damping", "coeff_restitution"]
    tube, bottom = s.fix("tube"), s.fix("bottom")
    assert tube[3:6] == ["wall/gran", "granular", "hertz/material"] and "zcylinder" in tube and "contacts" in tube
    assert tube[tube.index("mindlin") + 3] == "0.3"                      # mu_w
    assert bottom[bottom.index("tangential") + 1] == "linear_nohistory"  # a frictionless plate
    # the piston: a plane region moved by its displacement, its normal into the bed
    (region,) = s.named("region")
    assert region[2:9] == ["plane", "0.0", "0.0", "0.02", "0.0", "0.0", "-1.0"] and "move" in region
    assert s.fix("pistonwall")[3] == "wall/gran/region"
    # per-atom stress without the walls, as LIGGGHTS'
    # the contact virial alone (no ke): the kinetic part is formed about the slice's mean flow in Python
    assert [c for c in s.named("compute") if c[1] == "virial"][0][3:] == ["stress/atom", "NULL", "pair"]


def test_frictionless_and_elastic_contacts_have_no_tangential_force_and_no_damping():
    s = lammps(scene(friction__particle=0.0, friction__tube_wall=0.0, material__restitution=1.0,
                     output__friction_length_fit=False))
    for cmd in (s.named("pair_coeff")[0], s.fix("tube"), s.fix("bottom"), s.fix("pistonwall")):
        i = cmd.index("tangential")
        assert cmd[i + 1:i + 4] == ["linear_nohistory", "0.0", "0.0"]
        assert cmd[cmd.index("hertz/material") + 2] == "1.0"            # e = 1: coeff_restitution damps nothing


def test_both_engines_write_the_same_thermo_and_dump_columns():
    sc = scene()
    lig = Script(render_stage(sc, "piston", nominal_values(sc)["piston"]))
    lmp = lammps(sc)
    strip = [t[2:] if t.startswith("v_") else t for t in lmp.named("thermo_style")[0][2:]]
    assert strip == [t[2:] if t.startswith("v_") else t for t in lig.named("thermo_style")[0][2:]]
    cols = lmp.dump_columns()
    modify = lmp.named("dump_modify")[0]
    names = dict(zip(modify[modify.index("colname") + 1::3], modify[modify.index("colname") + 2::3]))
    assert [names.get(c, c) for c in cols] == lig.dump_columns()


def test_only_the_effects_a_scene_calls_for():
    s = lammps(scene(output__stability_checks=False, output__friction_length_fit=False,
                     output__wall_stress_profiles=False, output__stress_profiles=False))
    assert not [c for c in s.named("compute") if c[1] in ("stress", "ke_t", "end_force")]
    assert s.named("thermo_style")[0][2:] == ["step", "atoms", "ke", "v_F_pist"]


@pytest.mark.parametrize("edit, key", [
    ({"output__restart_every_frames": 5}, "restart_files"),
])
def test_what_lammps_does_not_render_is_refused(edit, key):
    with pytest.raises(SceneError, match=key):
        render_piston(scene(**edit), values(scene()))


def test_the_command_line_refuses_it_in_one_line_before_anything_runs(tmp_path):
    text = SMALL_SCENE + '\n[numerics]\nengine = "lammps"\n'
    path = tmp_path / "s.toml"
    path.write_text(text.replace("[output]", "[output]\nrestart_every_frames = 5"))
    proc = run_cli("run", path, "--out", tmp_path / "run")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "restart_files" in proc.stderr
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("key", STRING_KEYS)
def test_hostile_strings_add_no_lammps_command(key):
    benign = scene()
    for text in HOSTILE:
        hostile = scene()
        hostile.values[key] = text
        try:
            script = render_piston(hostile, values(benign))
        except (UserInputError, ValueError, KeyError):
            continue
        assert "PWNED" not in "\n".join(_commands(script))
        assert _commands(script) == _commands(render_piston(benign, values(benign))), key


def test_render_engine_lammps_writes_the_piston_stage_and_refuses_what_lammps_cannot(tmp_path):
    """``tubedem render --engine lammps``: in.piston.lmp, LAMMPS' own piston stage for the nominal bed (the
    granular pair style, the scene's wall friction); a rectangular tube is refused in one line, exit 2, and
    nothing is written."""
    sc = tmp_path / "small.toml"
    sc.write_text(SMALL_SCENE)
    proc = run_cli("render", sc, "--engine", "lammps", "--out", tmp_path / "lmp")
    assert proc.returncode == 0, proc.stderr
    text = (tmp_path / "lmp" / "in.piston.lmp").read_text()
    assert proc.stdout.strip() == str(tmp_path / "lmp" / "in.piston.lmp")
    assert "pair_style granular" in text and "variable mu_wall            index 0.3" in text
    assert not (tmp_path / "lmp" / "in.pour").exists()
    rect = tmp_path / "rect.toml"
    rect.write_text(SMALL_SCENE.replace("diameter_m = 0.006", 'section = "rectangle"\nwidth_x_m = 0.006'))
    proc = run_cli("render", rect, "--engine", "lammps", "--out", tmp_path / "rect")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "tube.section" in proc.stderr
    assert not (tmp_path / "rect").exists()


def test_binary_frames_are_lammps_binary_dumps():
    """output.dump_format = 'binary': LAMMPS writes dump.<step>.bin, which names its own columns (today's format),
    under LIGGGHTS' column names (colname), as the text frames do."""
    text = render_piston(scene(output__dump_format="binary"), values(scene(output__dump_format="binary")))
    dumps = [line for line in text.splitlines() if line.startswith("dump ")]
    assert dumps and all("dumps/dump.*.bin" in line for line in dumps)


def test_wall_heating_is_inc_heating_on_the_walls_contacts():
    """output.wall_heating on LAMMPS: the frictional power of inputs/inc.heating, -F_wall . v_contact per grain,
    with the tube force read from fix tube's contacts (columns 2-4), dumped and totalled as on LIGGGHTS."""
    text = render_piston(scene(output__wall_heating=True), values(scene(output__wall_heating=True)))
    power = [line for line in text.splitlines() if line.startswith("variable wall_power")]
    assert power == ["variable wall_power atom -(f_tube[2]*v_vcx+f_tube[3]*v_vcy+f_tube[4]*v_vcz)"]
    assert "f_force_tube" not in text.replace("colname", "")[:text.find("dump ")]
    assert "v_P_wall" in next(line for line in text.splitlines() if line.startswith("thermo_style"))
    assert any(line.startswith("dump ") and "v_wall_power" in line for line in text.splitlines())


def test_a_held_or_unloaded_piston_freezes_or_turns_its_displacement():
    """piston.hold_frames and piston.unload on LAMMPS: the piston moves by its displacement, so a hold fixes the
    displacement where the target stopped it and an unloading runs it back from there at the loading speed;
    the velocity the budget reads follows (0, then +u), and the log lines that date the turn are LIGGGHTS'."""
    held = render_piston(scene(piston__hold_frames=2), values(scene(piston__hold_frames=2))).splitlines()
    i = held.index("include inputs/inc.target")
    assert held[i + 2:i + 4] == ["variable piston_dz equal $(v_piston_dz:%.17g)", "variable piston_vz equal 0.0"]
    assert any(line.startswith('print "tubedem: piston held from step ${final_step}') for line in held)
    edits = {"piston__hold_frames": 2, "piston__unload": True, "output__friction_length_fit": False}
    both = render_piston(scene(**edits), values(scene(**edits)))
    assert both.index("variable piston_vz equal 0.0") < both.index("variable piston_vz equal ${piston_speed}")
    assert "variable piston_dz equal $(v_piston_dz:%.17g)+${piston_speed}*(step-$(step))*dt" in both
    assert 'print "tubedem: piston reversed from step ${final_step}"' in both


def test_rolling_resistance_is_an_sds_spring_capped_at_mu_r():
    """physics.rolling_friction on LAMMPS: every contact family (grains, tube, end plate, piston) gets `rolling sds
    k 0 mu_r`, the spring's stiffness from tubedem.engines.lammps.rolling_stiffness (tests/engines/test_contact_law.py
    measures the cap against LIGGGHTS' cdt)."""
    sc = scene(physics__rolling_friction=0.1)
    text = render_piston(sc, values(sc))
    lines = [line for line in text.splitlines() if line.startswith(("pair_coeff", "fix tube", "fix bottom", "fix pistonwall"))]
    assert len(lines) == 4 and all("rolling sds ${rolling_k} 0.0 ${rolling_friction}" in line for line in lines)
    assert "variable rolling_k" in text and "variable rolling_friction" in text
    assert "rolling" not in render_piston(scene(), values(scene()))


def test_cohesion_is_dmt_with_viscoelastic_damping():
    """physics.cohesion_energy_density_j_m3 on LAMMPS: every contact family's normal model becomes DMT with the
    surface energy that stands for sjkr, damped viscoelastically (LAMMPS takes coeff_restitution with a
    non-cohesive model only); tests/engines/test_contact_law.py measures both against LIGGGHTS on one contact."""
    sc = scene(physics__cohesion_energy_density_j_m3=1e4)
    text = render_piston(sc, values(sc))
    lines = [line for line in text.splitlines() if line.startswith(("pair_coeff", "fix tube", "fix bottom", "fix pistonwall"))]
    assert len(lines) == 4
    assert all("dmt ${youngs_modulus} ${cohesion_eta} ${poisson} ${cohesion_gamma}" in line
               and "damping viscoelastic" in line and "coeff_restitution" not in line for line in lines)
    assert "variable cohesion_gamma" in text and "variable cohesion_eta" in text
