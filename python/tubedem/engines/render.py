"""Render the LIGGGHTS input script of each stage from a scene and the effects it calls for.

The script declares every value as ``variable X index value`` (so ``-var X ...`` overrides it by
hand), then composes the stage from the include files (includes.py), the walls and pour region of
the tube's shape (tube.py) and the contact models of the active effects (effects.py): nothing an
effect that is off would add appears in it. The scripts in inputs/ are this renderer's output for
the default scene, beside a copy of the include files (``tubedem render``), so the files a user runs by hand and the ones a run
writes cannot drift apart (a test checks it).
"""
from __future__ import annotations

import re
from pathlib import Path

from tubedem.engines.effects import BY_NAME, EFFECTS, active_effects
from tubedem.engines.includes import include_text
from tubedem.engines.tube import TUBES, tube_commands
from tubedem.errors import SceneError
from tubedem.io.dumps import COLUMNS_FILE
from tubedem.scene import Scene

VAR_DOCS = {
    "out_dir": "directory the stage writes its results to",
    "data": "LIGGGHTS data file of the bed to start from",
    "piston_stl": "STL mesh of the piston face, in metres",
    "tube_radius": "m, inner radius of the tube",
    "tube_half_x": "m, half the inner width of the tube along x",
    "tube_half_y": "m, half the inner width of the tube along y",
    "box_half": "m, half-width of the simulation box",
    "box_height": "m, height of the simulation box",
    "fill_z_lo": "m, bottom of the insertion region",
    "fill_z_hi": "m, top of the insertion region",
    "n_particles": "number of grains",
    "radius": "m, radius of the poured grains (shrunk later)",
    "radius_small": "m, radius of the small poured grains (shrunk later)",
    "large_mass_fraction": "share of the solid mass in large grains",
    "seed_template_small": "small-grain template seed (prime > 10000, distinct)",
    "density": "kg/m^3, grain density",
    "youngs_modulus": "Pa, Young's modulus of every type",
    "poisson": "Poisson's ratio of every type",
    "restitution": "coefficient of restitution of every contact",
    "mu_particle": "grain-grain friction coefficient",
    "mu_wall": "grain-tube wall friction coefficient",
    "mu_plate": "grain-end plate friction coefficient",
    "mu_piston": "grain-piston friction coefficient",
    "rolling_friction": "coefficient of rolling friction (cdt)",
    "cohesion_energy_density": "J/m^3, cohesion energy density (sjkr)",
    "dt": "s, time step",
    "gravity": "m/s^2, gravity along -z",
    "v_insert": "m/s, initial downward speed of the inserted grains",
    "chunk_steps": "steps per settling check",
    "v_rest": "m/s, rms speed below which the bed is at rest",
    "seed": "insertion seed (prime > 10000)",
    "seed_template": "particle template seed (prime > 10000, distinct)",
    "seed_distribution": "particle distribution seed (prime > 10000, distinct)",
    "lid_z": "m, lid on top of the bed (where the piston face starts)",
    "steps": "number of time steps",
    "piston_speed": "m/s, piston speed along -z",
    "dump_every": "steps between dumped frames",
    "target_force": "N, the piston stage stops once the piston force exceeds it",
    "max_chunks": "chunks of steps before giving up",
    "max_checks": "target-force checks, one per thermo_every steps, before giving up",
    "hold_steps": "steps the piston is held still once the target force is reached",
    "settle_gamma": "N s/m, the viscous drag on every grain through the preload stage (m/tau, preload.settle_damping_s)",
    "preload_force": "N, the piston force the preload's servo holds",
    "servo_window": "steps over which the preload's servo averages the piston force",
    "unload_force": "N, the unloading ends once the piston force falls below it",
    "unload_checks": "force checks of the unloading, one per thermo_every steps, before it ends anyway",
    "restart_every": "steps between restart files",
    "thermo_every": "steps between thermo lines",
    "skin": "m, neighbour-list skin",
}

STAGE_DOC = {
    "pour": "pour spheres into the walled tube under gravity until they rest "
            "(Borg & Vogler, section 2, first step of pour-shrink-perturb)",
    "perturb": "perturb the shrunk bed: random grain velocities (in the data file), gravity off, "
               "between the end plate and a lid (Borg & Vogler section 2, third step)",
    "preload": "press the bed with a frictionless piston between frictionless walls (the grains keep their "
               "friction) to the preload stress under a force servo, which then holds it while the bed settles: "
               "the bed the piston stage starts from has a sound speed (Hill & Kapila, section 4.3)",
    "piston": "a planar piston pushes the bed at constant speed against a fixed end plate "
              "(Hill & Kapila, section 4.2)",
}


def _models(on: dict, friction_effect: str | None) -> tuple[str, str]:
    """Contact models of one contact family (normal, tangential, cohesion, rolling) and the model
    keywords, which LIGGGHTS wants after everything else on a wall/gran line."""
    tangential = "history" if friction_effect and friction_effect in on else "no_history"
    parts = ["model hertz", f"tangential {tangential}"]
    for name in ("cohesion", "rolling_resistance"):
        if name in on:
            parts.append(BY_NAME[name].pair_model)
    return " ".join(parts), ("" if "damping" in on else "tangential_damping off")


def _wall(on: dict, fix_id: str, friction_effect: str, wall: str) -> str:
    models, keywords = _models(on, friction_effect)
    family = "tube" if fix_id.startswith("tube") else fix_id       # the four walls of a rectangle
    kw = [e.wall_keywords[family] for e in EFFECTS if e.name in on and family in e.wall_keywords]
    return " ".join([f"fix {fix_id} all wall/gran {models} {wall}", *kw, keywords]).rstrip()


def dump_columns(on: dict, section_kind: str = "circle") -> list[str]:
    cols = ["id", "type", "x", "y", "z"]
    cols += list(BY_NAME["velocities"].dump_columns) if "velocities" in on else []
    cols.append("radius")
    for name in ("per_atom_stress", "wall_forces", "wall_heating"):
        if name in on:
            own = TUBES[section_kind].wall_force_columns if name == "wall_forces" else None
            cols += own or BY_NAME[name].dump_columns
    return cols


def frame_suffix(scene: Scene) -> str:
    """The file suffix of the piston stage's frames: ``bin`` for output.dump_format = 'binary', else ``txt``."""
    return "bin" if scene.output.dump_format == "binary" else "txt"


def write_frame_columns(scene: Scene, directory) -> None:
    """columns.txt beside binary frames (they carry no column names); nothing for text frames."""
    if frame_suffix(scene) == "bin":
        on = active_effects(scene, "piston")
        (Path(directory) / COLUMNS_FILE).write_text(" ".join(dump_columns(on, scene.section.kind)) + "\n")


def profile_columns(on: dict) -> list[str]:
    cols = ["step", "time_s", "z_m", "solid_fraction"]
    for e in EFFECTS:
        if e.name in on:
            cols += e.profile_columns
    if "sigma_zz_pa" in cols and "wall_normal_pa" in cols:      # the per-slice K and mu_mob
        at = cols.index("wall_shear_pa") + 1
        cols[at:at] = ["K", "mu_mobilised"]
    if "sigma_zz_pa" in cols and "vz_m_s" in cols:              # the mean flow's flux, left out of the stress
        cols.insert(cols.index("vz_m_s") + 1, "mean_flow_flux_pa")
    return cols + ["count"]


def _includes(on: dict, names) -> list[str]:
    return [f"include inputs/{BY_NAME[n].include}" for n in names if n in on]


_SCRIPT_WORD = re.compile(r"[A-Za-z0-9_.+-/]+")   # what a value in a script may hold: no blank, $, quote, # or &


def _safe_comment(text: str) -> str:
    """Scene text in a script comment, reduced to characters LIGGGHTS cannot read as a command."""
    return re.sub(r"[^A-Za-z0-9_.+ =(),;:<>/-]", "_", text)   # no newline, $, quote, & (line continuation)


def _script_value(name: str, v) -> str:
    text = repr(v) if isinstance(v, float) else str(v)
    if not _SCRIPT_WORD.fullmatch(text):
        raise SceneError(f"stage variable {name} = {text!r}: not a number or a plain path; allowed: "
                         f"letters, digits and _ . + - /")
    return text


def variable_lines(values: dict, docs: dict = VAR_DOCS) -> list[str]:
    """``variable NAME index VALUE  # doc`` for every stage variable, each value a checked plain word."""
    width = max(len(k) for k in values)
    return [f"variable {k:<{width}} index {_script_value(k, v):<24} # {docs[k]}" for k, v in values.items()]


def target_stop(last_dump: list[str], then: list[str] = ()) -> list[str]:
    """The stop at the target load (inputs/inc.target, then ``then``: any hold or unloading) and, when
    it falls between two frames, a frame of its own (``last_dump``: the dump commands of that frame;
    run 0 tallies the per-atom stress). inc.target is LAMMPS syntax too: both engines take these lines."""
    return ["include inputs/inc.target", *then,
            'if "${off_frame} == 0" then "jump SELF piston_end"',
            "undump frames", *last_dump, "run 0 post no", "label piston_end"]


def render_stage(scene: Scene, stage: str, values: dict, restart_file: str | None = None) -> str:
    """The complete input script of ``stage``; ``values`` gives every variable's default.
    With ``restart_file`` the piston stage continues from that LIGGGHTS restart file: a killed
    stage's, or the preload stage's (written at step 0). No scene text
    reaches the script as anything but a comment of safe characters or a checked plain value."""
    on = active_effects(scene, stage)
    tube = tube_commands(scene.section)
    if restart_file is not None:
        _script_value("restart_file", restart_file)
    head = _header(scene, stage, on) + variable_lines(values)
    body = (_start(scene, stage, restart_file) + _contacts(on, stage, values, tube) + _outputs(on, stage, tube)
            + _ending(scene, stage, on, values))
    return "\n".join(head + body) + "\n"


def _header(scene: Scene, stage: str, on: dict) -> list[str]:
    """The script's comment lines: the stage, the effects on, and how to run it by hand."""
    return [f"# tubedem stage {stage} of scene '{_safe_comment(scene.scene.name)}': {STAGE_DOC[stage]}.",
            "# Rendered by tubedem (python/tubedem/engines/render.py, effects from python/tubedem/engines/effects.py).",
            "# Effects on: " + _safe_comment(", ".join(f"{k} ({v})" for k, v in on.items()) or "none"),
            "# Runnable by hand from the repository root or a run directory:",
            f"#   liggghts -in inputs/in.{stage} -var NAME VALUE ...   (SI units throughout)",
            ""]


def _start(scene: Scene, stage: str, restart_file: str | None) -> list[str]:
    """Where the stage's atoms come from: a restart file, the pour's empty box, or the bed's data file."""
    if restart_file:
        return ["", f"read_restart {restart_file}", "include inputs/inc.reread"]
    body = ["", "include inputs/inc.domain"]
    if stage == "pour":
        body += ["region domain block -${box_half} ${box_half} -${box_half} ${box_half} -0.0001 ${box_height} units box"]
        grid = scene.pour.processor_grid
        if grid not in ("across", "auto"):
            raise ValueError(f"pour.processor_grid = {grid!r}; allowed: 'across', 'auto'")
        if grid == "across":        # the bed settles in the lowest third of the tall box
            body.append("processors * * 1")
        body.append("create_box 4 domain")
    else:
        body += ["read_data ${data}"]
    return body


def _contacts(on: dict, stage: str, values: dict, tube) -> list[str]:
    """The neighbour list, the contact law, the walls, the piston and the integrator."""
    body = ["neighbor      ${skin} bin", "neigh_modify  delay 0", ""]
    if values.get("youngs_modulus", 0) > 1e9:   # LIGGGHTS refuses stiffer grains in SI without it
        body.append("hard_particles yes")
    body += ["include inputs/inc.materials", *_includes(on, ["rolling_resistance", "cohesion"]),
             "pair_style gran " + " ".join(p for p in _models(on, "grain_friction") if p), "pair_coeff * *",
             "timestep ${dt}", "",
             *(_wall(on, fix_id, "tube_wall_friction", wall) for fix_id, wall in tube.walls),
             _wall(on, "bottom", "end_plate_friction", "primitive type 3 zplane 0.0")]
    if stage == "perturb":
        body.append(_wall({k: v for k, v in on.items() if k != "wall_forces"}, "lid", "", "primitive type 3 zplane ${lid_z}"))
    body += _includes(on, ["gravity"])
    if stage == "pour":
        body += tube.fill_region
        body.append("include inputs/inc.insert_bidisperse" if "radius_small" in values else "include inputs/inc.insert")
    if stage == "preload":
        body.append("include inputs/inc.servo")
    if stage in ("preload", "piston"):
        body += ["include inputs/inc.piston",
                 _wall(on, "pistonwall", "piston_friction", "mesh n_meshes 1 meshes piston")]
    return body + ["fix integr all nve/sphere", ""]


def _outputs(on: dict, stage: str, tube) -> list[str]:
    """The per-atom and wall-force computes, the instruments, and the thermo line."""
    body = _includes(on, ["per_atom_stress"])
    if "wall_forces" in on:
        body.append(f"include inputs/{tube.wall_forces_include}")
    body += _includes(on, ["wall_heating", "stability_instruments"])
    thermo = ["step", "atoms", "ke"]
    if stage in ("pour", "perturb"):
        body.append("variable vrms equal sqrt(2.0*ke/(mass(all)+1.0e-300))")
        thermo.append("v_vrms")
    else:
        thermo.append("v_F_pist")
        for name in ("wall_forces", "wall_heating", "stability_instruments"):
            if name in on:
                thermo += [f"v_{t}" for t in BY_NAME[name].thermo]
    # with the instruments on, a lost grain is counted (containment), not a crash; the pour is
    # checked by Python (LIGGGHTS miscounts a two-size insertion and reports a false loss)
    lost = "ignore" if "stability_instruments" in on or stage == "pour" else "error"
    return body + [f"thermo_style custom {' '.join(thermo)}", "thermo ${thermo_every}",
                   f"thermo_modify lost {lost} norm no format float %.15g", ""]


def _ending(scene: Scene, stage: str, on: dict, values: dict) -> list[str]:
    """How the stage runs and ends: settle, the preload's servo and hand-over, the perturbation, or
    the piston stage's frames and its stop."""
    if stage == "pour":
        return ["include inputs/inc.settle"]
    if stage == "preload":
        # inc.target presses to 95% of the preload (block-averaged force), inc.servo_hold holds the force there
        # the restart file hands the pressed bed on with its contacts' tangential springs (a data file loses them)
        # the servo moves the piston at a varying speed: its travel is the running mean velocity x time
        # the drag that damps the press's standing wave (preload.settle_damping_s), set before the first run: a
        # fix added before a run without a setup (pre no, as the hold's) would not act
        return [*(["fix settledrag all viscous ${settle_gamma}"] if "settle_gamma" in values else []),
                "fix servoavg all ave/time 1 1 1 v_F_pist ave window ${servo_window}",
                "fix pistontravel all ave/time 1 1 1 v_piston_vz ave running",
                "variable piston_travel equal -f_pistontravel*step*dt",
                "include inputs/inc.target",
                "include inputs/inc.servo_hold",
                *(["unfix settledrag"] if "settle_gamma" in values else []),
                'print "tubedem: preload held, piston force ${F_avg} N (block average), piston travel ${piston_travel} m"',
                "write_dump all custom ${out_dir}/preloaded.dump id type x y z vx vy vz radius modify sort id "
                'format "%d %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g"',
                # without the piston's fixes (the piston stage places its own mesh on the pressed face)
                # and at step 0, the piston stage's first
                "unfix pistonwall", "unfix movepiston", "unfix piston", "unfix servoavg", "unfix pistontravel",
                "unfix pistonavg", "reset_timestep 0", "write_restart ${out_dir}/preloaded.restart"]
    if stage == "perturb":
        return ["run ${steps}",
                "write_dump all custom ${out_dir}/perturbed.dump id type x y z vx vy vz radius modify sort id "
                'format "%d %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g"']
    return _piston_frames(scene, on, values)


def _piston_frames(scene: Scene, on: dict, values: dict) -> list[str]:
    """The piston stage's dumped frames, its run to the stroke, target, hold or unloading, and the
    replay's restart file."""
    cols = dump_columns(on, scene.section.kind)
    ext = frame_suffix(scene)
    # full double precision: overlaps of stiff grains are 1e-7 of their positions (a binary dump
    # writes the doubles themselves, and takes no format)
    fmt = " ".join("%d" if c in ("id", "type") else "%.17g" for c in cols)
    modify = "sort id" if ext == "bin" else f'sort id format "{fmt}"'
    body = [f"dump frames all custom ${{dump_every}} ${{out_dir}}/dumps/dump.*.{ext} {' '.join(cols)}",
            f"dump_modify frames {modify}", *_includes(on, ["vtk", "restart_files"]), ""]
    if "hold_steps" in values and "unload_force" not in values:
        # held frames fall on the frame interval: the stop itself needs no frame of its own
        body += ["include inputs/inc.target", "include inputs/inc.hold"]
    elif "target_force" in values:
        # a stop between two frames writes its own frame (run 0 tallies the per-atom stress)
        body += target_stop([f"dump last all custom 1 ${{out_dir}}/dumps/dump.*.{ext} {' '.join(cols)}",
                             f"dump_modify last {modify}"],
                            [*(["include inputs/inc.hold"] if "hold_steps" in values else []),
                             *(["include inputs/inc.unload"] if "unload_force" in values else [])])
    else:
        body.append("run ${steps}")
    if scene.output.step_halving_replay:
        # the state the replay starts from, written once the stroke is over: a restart file
        # written during the run would re-sort the atoms and send the run on another trajectory
        body.append("write_restart restart/piston.*.restart")
    return body


def write_stage(scene: Scene, stage: str, values: dict, path: str | Path) -> Path:
    p = Path(path)
    p.write_text(render_stage(scene, stage, values))
    return p


def explain(scene: Scene) -> str:
    """Which effects each stage has on, why, and the LIGGGHTS commands each adds."""
    lines = [f"scene {scene.scene.name} ({scene.source or 'no file'})"]
    for stage in ("pour", "perturb", *(("preload",) if scene.preload.stress_pa > 0 else ()), "piston"):
        on = active_effects(scene, stage)
        lines.append(f"\nstage {stage}:")
        for e in EFFECTS:
            if e.name not in on:
                continue
            lines.append(f"  {e.name:<20} on: {on[e.name]}")
            lines.append(f"  {'':<20} {e.doc}")
            for cmd in _effect_commands(e):
                lines.append(f"  {'':<22}{cmd}")
        off = [e.name for e in EFFECTS if e.name not in on]
        lines.append(f"  off: {', '.join(off) if off else 'none'}")
    return "\n".join(lines)


def _effect_commands(e) -> list[str]:
    cmds = []
    if e.include:
        text = include_text(e.include)
        cmds += [l for l in text.replace("&\n", " ").splitlines() if l.strip() and not l.startswith("#")]
    if e.pair_model:
        cmds.append(f"(pair_style gran and wall/gran) ... {e.pair_model}")
    if e.name.endswith("_friction") or e.name == "grain_friction":
        cmds.append("(contact model) tangential history instead of no_history")
    if e.name == "damping":
        cmds.append("(contact model) restitution < 1, instead of tangential_damping off with restitution 1")
    for fix_id, kw in e.wall_keywords.items():
        cmds.append(f"(fix {fix_id}) {kw}")
    if e.dump_columns:
        cmds.append("(dump frames) columns " + " ".join(e.dump_columns))
    return cmds
