"""Scenes simulate only the effects they call for: each effect's commands appear in the rendered
input exactly when it is on (checked on the parsed commands, not on substrings)."""
from __future__ import annotations

import re
import tomllib

import pytest

from helpers import SMALL_SCENE, run_cli
from helpers.lmpscript import ROOT, Script
from tubedem.engines.effects import EFFECTS, active_effects
from tubedem.engines.includes import include_files
from tubedem.engines.render import render_stage
from tubedem.scene import from_dict, load
from tubedem.errors import SceneError
from tubedem.engines.stages import nominal_values
from tubedem.engines.tube import TUBES


def scene(**edits):
    data = tomllib.loads(SMALL_SCENE)
    for path, value in edits.items():
        section, key = path.split("__")
        data.setdefault(section, {})[key] = value
    return from_dict(data)


def rendered(sc, stage="piston") -> Script:
    return Script(render_stage(sc, stage, nominal_values(sc)[stage]))


def tangential(cmd: list[str]) -> str:
    return cmd[cmd.index("tangential") + 1]


def test_minimal_piston_stage_has_no_optional_commands():
    sc = scene(friction__particle=0.0, friction__tube_wall=0.0, material__restitution=1.0,
               output__stress_profiles=False, output__wall_stress_profiles=False,
               output__velocity_profiles=False, output__friction_length_fit=False, output__stability_checks=False)
    assert active_effects(sc, "piston") == {}
    s = rendered(sc)
    assert tangential(s.pair_style()) == "no_history" and "tangential_damping" in s.pair_style()
    assert "gravity" not in s.fix_styles()
    assert s.compute_styles() == set()
    assert "store_force" not in s.fix("tube") and "store_force" not in s.fix("bottom")
    assert s.dump_columns() == ["id", "type", "x", "y", "z", "radius"]
    assert s.property_globals() == {"youngsModulus", "poissonsRatio", "coefficientRestitution", "coefficientFriction"}
    assert s.variable("restitution") == "1.0"
    assert all(s.fix(w)[-2:] == ["tangential_damping", "off"] for w in ("tube", "bottom", "pistonwall"))
    assert "check/timestep/gran" not in s.fix_styles()
    # the one averaging fix is the target-load stop's (piston.target_stress_pa), on the piston force alone
    assert [f[1] for f in s.named("fix") if f[3] == "ave/time"] == ["pistonavg"]
    assert s.fix("pistonavg")[-1] == "v_F_pist"


def test_a_stroke_without_target_load_runs_its_steps_without_the_stop_test():
    s = rendered(scene(piston__target_stress_pa=0.0))
    assert s.fix("pistonavg") is None and "last" not in [d[1] for d in s.named("dump")]
    assert s.named("run") == [["run", s.variable("steps")]]


def test_the_target_stop_writes_the_last_frame_with_the_frame_columns():
    s = rendered(scene())
    assert s.dump_columns("last") == s.dump_columns("frames")
    assert ["run", "0", "post", "no"] in s.named("run")


def test_a_hold_stops_the_piston_by_its_velocity_variable_and_writes_frames_on_the_interval():
    s = rendered(scene(piston__hold_frames=3))
    held = Script((ROOT / "inputs" / "inc.hold").read_text())
    assert s.variable("hold_steps") == str(3 * int(s.variable("dump_every")))
    assert "last" not in [d[1] for d in s.named("dump")]            # the held frames are on the interval
    assert ["next", "piston_moving"] in s.named("next")                # inc.hold, included
    assert ["run", s.variable("hold_steps"), "pre", "no", "post", "no"] in s.named("run")
    assert ["next", "piston_moving"] in held.named("next")
    assert held.named("run")[0][2:] == ["pre", "no", "post", "no"]     # no setup: the mesh force is not re-applied
    piston = Script((ROOT / "inputs" / "inc.piston").read_text())
    assert piston.fix("movepiston")[4:] == ["mesh", "piston", "linear/variable", "v_piston_v0", "v_piston_v0",
                                            "v_piston_vz"]
    # without a hold the stop writes its own last frame, as before
    assert "last" in [d[1] for d in rendered(scene()).named("dump")]


def test_stability_instruments_add_budget_and_timestep_check():
    s = rendered(scene())
    assert {"check/timestep/gran", "ave/time"} <= s.fix_styles()
    assert {"ke", "erotate/sphere"} <= s.compute_styles()
    assert s.fix("tube")[-2:] == ["store_force", "yes"]
    assert ["thermo_modify", "lost", "ignore", "norm", "no", "format", "float", "%.15g"] in s.cmds


def test_gravity_only_where_called_for():
    sc = scene()
    assert "gravity" in rendered(sc, "pour").fix_styles()
    assert "gravity" not in rendered(sc, "perturb").fix_styles()
    assert "gravity" not in rendered(sc, "piston").fix_styles()
    assert rendered(scene(physics__gravity_in_piston_stage=True)).fix("gravity")[3] == "gravity"


@pytest.mark.parametrize("key,fix_id", [("friction__particle", None), ("friction__tube_wall", "tube"),
                                        ("friction__piston", "pistonwall"), ("friction__end_plate", "bottom")])
def test_each_friction_switches_its_own_tangential_model(key, fix_id):
    base = dict(friction__particle=0.0, friction__tube_wall=0.0, output__friction_length_fit=False)
    off = rendered(scene(**base))
    on = rendered(scene(**{**base, key: 0.4}))
    pick = (lambda s: s.pair_style()) if fix_id is None else (lambda s: s.fix(fix_id))
    assert tangential(pick(off)) == "no_history" and tangential(pick(on)) == "history"
    others = [f for f in ("tube", "pistonwall", "bottom") if f != fix_id]
    assert all(tangential(on.fix(f)) == "no_history" for f in others)
    if fix_id is not None:
        assert tangential(on.pair_style()) == "no_history"


@pytest.mark.parametrize("key,value,model,prop", [
    ("physics__rolling_friction", 0.05, "rolling_friction", "coefficientRollingFriction"),
    ("physics__cohesion_energy_density_j_m3", 1e4, "cohesion", "cohesionEnergyDensity"),
])
def test_contact_submodels(key, value, model, prop):
    off, on = rendered(scene()), rendered(scene(**{key: value}))
    for fix_id in ("tube", "bottom", "pistonwall"):
        assert model not in off.fix(fix_id) and model in on.fix(fix_id)
    assert model not in off.pair_style() and model in on.pair_style()
    assert prop not in off.property_globals() and prop in on.property_globals()


def test_damping_follows_restitution():
    on, off = rendered(scene()), rendered(scene(material__restitution=1.0))
    assert "tangential_damping" not in on.pair_style() and on.variable("restitution") == "0.5"
    assert off.pair_style()[-2:] == ["tangential_damping", "off"] and off.variable("restitution") == "1.0"


def test_outputs_add_only_their_columns_and_computes():
    quiet = dict(output__friction_length_fit=False, output__stress_profiles=False,
                 output__wall_stress_profiles=False, output__velocity_profiles=False, output__stability_checks=False)
    s = rendered(scene(**quiet))
    assert s.dump_columns() == ["id", "type", "x", "y", "z", "radius"]
    s = rendered(scene(**{**quiet, "output__stress_profiles": True}))
    # the contact virial alone, with the masses and velocities that give the kinetic part about the slice's mean flow
    assert "stress/atom" in s.compute_styles() and [c for c in s.named("compute") if c[1] == "virial"][0][3:] == ["stress/atom", "virial"]
    assert s.dump_columns()[5:] == ["vx", "vy", "vz", "radius", "mass", *(f"c_virial[{i}]" for i in range(1, 7))]
    s = rendered(scene(**{**quiet, "output__wall_stress_profiles": True}))
    assert s.fix("tube")[-2:] == ["store_force", "yes"] and "stress/atom" not in s.compute_styles()
    assert s.dump_columns()[6:] == ["f_force_tube[1]", "f_force_tube[2]", "f_force_tube[3]"]
    s = rendered(scene(**{**quiet, "output__velocity_profiles": True}))
    assert s.dump_columns() == ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"]
    s = rendered(scene(**{**quiet, "output__wall_heating": True}))
    assert "v_wall_power" in s.dump_columns() and "property/atom" in s.compute_styles()
    assert s.dump("vtk") is None
    assert rendered(scene(**{**quiet, "output__vtk": True})).dump("vtk")[3] == "custom/vtk"


def test_every_effect_is_tested_somewhere():
    names = {e.name for e in EFFECTS}
    assert names == {"gravity", "grain_friction", "tube_wall_friction", "piston_friction", "end_plate_friction",
                     "rolling_resistance", "cohesion", "damping", "per_atom_stress", "wall_forces",
                     "velocities", "wall_heating", "vtk", "stability_instruments", "restart_files"}


def test_contradictions_are_refused():
    with pytest.raises(SceneError, match="output.wall_heating"):
        scene(friction__tube_wall=0.0, output__wall_heating=True, output__friction_length_fit=False)
    with pytest.raises(SceneError, match="output.friction_length_fit"):
        scene(friction__tube_wall=0.0)


def test_committed_inputs_are_the_rendered_default_scene():
    sc = load(ROOT / "inputs" / "scenes" / "default.toml")
    for stage, values in nominal_values(sc).items():
        assert (ROOT / "inputs" / f"in.{stage}").read_text() == render_stage(sc, stage, values), \
            f"inputs/in.{stage} is stale: run `tubedem render inputs/scenes/default.toml`"


def test_committed_include_files_are_the_packages():
    """inputs/inc.* are a copy of the package's include files (tubedem/data/inputs), the only source."""
    package = {f.name: f.read_text() for f in include_files()}
    committed = {p.name: p.read_text() for p in (ROOT / "inputs").glob("inc.*")}
    assert len(package) == 22 and "inc.domain" in package
    assert sorted(committed) == sorted(package), \
        ("inputs/inc.* are not the package's include files (python/tubedem/data/inputs, the source): run "
         "`tubedem render inputs/scenes/default.toml` and remove any it does not write")
    for name, text in package.items():
        assert committed[name] == text, f"inputs/{name} is stale: run `tubedem render inputs/scenes/default.toml`"
    every = {e.include for e in EFFECTS if e.include} | {t.wall_forces_include for t in TUBES.values()}
    assert every <= set(package)
    for script in (ROOT / "inputs").glob("in.*"):
        assert set(re.findall(r"^include inputs/(\S+)$", script.read_text(), re.M)) <= set(package), script.name


def test_committed_cell_script_is_the_packages():
    from tubedem.engines.includes import cell_script_text

    assert (ROOT / "inputs" / "in.cell").read_text() == cell_script_text(), \
        "inputs/in.cell is stale: run `tubedem render inputs/scenes/default.toml`"
    used = set(re.findall(r"^include inputs/(\S+)$", cell_script_text(), re.M))
    assert used == {"inc.materials"}


def test_explain_names_effects_reasons_and_commands(small_scene_file):
    proc = run_cli("explain", small_scene_file)
    assert proc.returncode == 0
    piston = proc.stdout.split("stage piston:")[1]
    assert "per_atom_stress" in piston and "output.stress_profiles = true" in piston
    assert "compute virial all stress/atom virial" in piston
    assert "off: gravity" in piston


def test_hard_particles_only_for_stiff_grains():
    soft = rendered(scene(material__youngs_modulus_pa=6.3e8))
    stiff = rendered(scene(material__youngs_modulus_pa=63e9))
    assert soft.named("hard_particles") == [] and stiff.named("hard_particles") == [["hard_particles", "yes"]]
    assert rendered(scene(material__youngs_modulus_pa=63e9), "pour").named("hard_particles") == []


def test_every_example_scene_validates_and_renders():
    for path in sorted((ROOT / "inputs" / "scenes").glob("*.toml")):
        sc = load(path)
        for stage, values in nominal_values(sc).items():
            assert Script(render_stage(sc, stage, values)).named("run"), (path.name, stage)


def test_restart_files_only_when_asked_and_resume_reads_them():
    assert rendered(scene()).named("restart") == []
    sc = scene(output__restart_every_frames=5)
    on = rendered(sc)
    (cmd,) = on.named("restart")
    assert cmd[2] == "restart/piston.*.restart" and int(cmd[1]) == 5 * int(on.variable("dump_every"))
    resumed = Script(render_stage(sc, "piston", nominal_values(sc)["piston"], "restart/piston.100.restart"))
    assert resumed.named("read_restart") == [["read_restart", "restart/piston.100.restart"]]
    assert resumed.named("read_data") == [] and resumed.named("atom_style") == []
    assert ["communicate", "single", "vel", "yes"] in resumed.cmds and ["newton", "off"] in resumed.cmds


def test_rectangular_tube_is_four_plane_walls():
    sc = scene(tube__section="rectangle", tube__diameter_m=0.0, tube__width_x_m=0.006, tube__width_y_m=0.004)
    assert sc.section.delta_m == pytest.approx(0.006 * 0.004 / (2 * (0.006 + 0.004)))
    for stage in ("pour", "perturb", "piston"):
        s = rendered(sc, stage)
        walls = {c[1]: c for c in s.named("fix") if c[3] == "wall/gran" and c[1].startswith("tube")}
        assert set(walls) == {"tube_xlo", "tube_xhi", "tube_ylo", "tube_yhi"}
        assert walls["tube_xlo"][-2:] != ["zcylinder"] and "zcylinder" not in sum(walls.values(), [])
        assert [walls["tube_xhi"][i] for i in (-2, -1)] in (["xplane", "0.003"], ["store_force", "yes"])
    s = rendered(sc)
    assert s.dump_columns()[-2:] == ["v_wall_fn", "v_wall_fz"]
    assert rendered(sc, "pour").named("region")[1][2] == "block"


def test_section_keys_must_match_the_section():
    with pytest.raises(SceneError, match="tube.width_x_m is missing"):
        scene(tube__section="rectangle", tube__diameter_m=0.0)
    with pytest.raises(SceneError, match="tube.width_x_m = 0.006: belongs to the other section"):
        scene(tube__width_x_m=0.006)
