"""The piston stage rendered for LAMMPS (the ``lammps`` wheel, GRANULAR package): the cross-check engine.

The same scene, the same packing.data, the same variables and the same run-directory format as
the LIGGGHTS stage (render.py), so that every analysis reads either engine's run unchanged. The
contact law is mapped so that both integrate the same physics (docs/theory.md, section 2.7):
``pair_style granular`` with ``hertz/material E e nu`` (E* = E / (2 (1 - nu^2)) between grains and
against a wall of the same material, as LIGGGHTS' ``model hertz``), ``damping
coeff_restitution`` (LIGGGHTS' restitution damping; tests/engines/test_contact_law.py), and for friction
``tangential mindlin NULL x_t mu`` with k_t = 8 G* a and a tangential damping x_t = sqrt(S_t/S_n)
= sqrt(2 (1 - nu)/(2 - nu)) times the normal one, as LIGGGHTS' ``tangential history``; with the
friction effect off, no tangential force, as LIGGGHTS' ``tangential no_history`` at mu = 0. The
tube and the end plate are ``fix wall/gran`` primitives, the piston a ``fix wall/gran/region`` on
a plane region moved by a displacement variable (LAMMPS takes the wall's velocity from it); each
wall fix keeps per-atom contact forces (``contacts``: columns 2-4), which give the stored wall
forces of the dumps and the thermo totals under LIGGGHTS' names. The Coulomb cap differs: LAMMPS'
mindlin caps the spring plus damping force, LIGGGHTS' history the spring force alone.

Only the effects this renderer knows are rendered; a scene that asks for another is refused
before anything runs (:func:`check_scene`), so "only the effects a scene calls for" holds here too.
"""
from __future__ import annotations

import math
import os
import shutil
import sys
from pathlib import Path

from tubedem.engines.effects import BY_NAME, active_effects
from tubedem.engines.liggghts import LaunchProfile
from tubedem.engines.render import VAR_DOCS, _safe_comment, dump_columns, frame_suffix, target_stop, variable_lines
from tubedem.errors import SceneError
from tubedem.scene import Scene
from tubedem.timestep import rayleigh_time_s, shear_modulus_pa

__all__ = ["RENDERED_EFFECTS", "check_scene", "render_piston", "lammps_values", "lammps_executable", "lammps_env",
           "lammps_profile", "tangential_damping_ratio"]

# what the LAMMPS stage renders; any other effect of a scene's piston stage is refused
RENDERED_EFFECTS = ("gravity", "grain_friction", "tube_wall_friction", "piston_friction", "end_plate_friction",
                    "damping", "rolling_resistance", "cohesion", "per_atom_stress", "wall_forces", "velocities",
                    "wall_heating", "stability_instruments")

# LIGGGHTS' stored tube force f_force_tube[1..3] is LAMMPS' fix wall/gran contacts, columns 2..4
TUBE_FORCE = {"f_force_tube[1]": "f_tube[2]", "f_force_tube[2]": "f_tube[3]", "f_force_tube[3]": "f_tube[4]"}

LAMMPS_VAR_DOCS = {**VAR_DOCS,
                   "lid_z": "m, the piston face at step 0 (the top of the bed)",
                   "radius_min": "m, the smallest grain radius (for the time-step estimates)",
                   "density": "kg/m^3, grain density",
                   "tangential_damping": "LAMMPS mindlin x_gamma_t: tangential over normal damping, as LIGGGHTS'",
                   "rayleigh_time": "s, Rayleigh time of the smallest grain",
                   "rolling_k": "N/m, LAMMPS' sds rolling spring (its torque capped at mu_r F_n R*, as LIGGGHTS' cdt)",
                   "cohesion_gamma": "J/m^2, LAMMPS' DMT surface energy standing for LIGGGHTS' sjkr (equal pull at 1e-3 r)",
                   "cohesion_eta": "1/(m s), LAMMPS' viscoelastic damping with DMT (LIGGGHTS' restitution damping at 1e-3 r)"}


def lammps_executable() -> str | None:
    """The wheel's ``lmp`` beside this Python (``TUBEDEM_LAMMPS`` overrides)."""
    exe = os.environ.get("TUBEDEM_LAMMPS") or str(Path(sys.prefix) / "bin" / "lmp")
    return exe if os.path.isfile(exe) and os.access(exe, os.X_OK) else shutil.which("lmp")


def lammps_env() -> dict[str, str]:
    """The wheel links MPICH from the ``mpich`` wheel: its library folder on LD_LIBRARY_PATH."""
    lib = str(Path(sys.prefix) / "lib")
    old = os.environ.get("LD_LIBRARY_PATH", "")
    return {"LD_LIBRARY_PATH": f"{lib}:{old}" if old else lib}


def mpich_launcher() -> str:
    """MPICH's mpiexec from the ``mpich`` wheel (not OpenMPI's mpirun, which runs LIGGGHTS)."""
    exe = Path(sys.prefix) / "bin" / "mpiexec"
    return str(exe) if exe.is_file() else "mpiexec"


def lammps_profile(processes: int) -> LaunchProfile:
    """How the LAMMPS stage is launched: the wheel's lmp, under MPICH's mpiexec for several processes."""
    return LaunchProfile(processes, executable=lammps_executable(), engine="LAMMPS", mpi="mpich", env=lammps_env(),
                         launcher=mpich_launcher())


def tangential_damping_ratio(poisson_ratio: float) -> float:
    """LIGGGHTS' tangential over normal damping for one material: sqrt(S_t/S_n) = sqrt(8 G*/(2 E*))
    = sqrt(2 (1 - nu)/(2 - nu)) (E*/G* = 2 (2 - nu)/(1 - nu))."""
    return math.sqrt(2.0 * (1.0 - poisson_ratio) / (2.0 - poisson_ratio))


def check_scene(scene: Scene) -> None:
    """Refuse, in one line naming the key, a scene the LAMMPS stage cannot render."""
    if scene.section.kind != "circle":
        raise SceneError(f"scene key tube.section = {scene.tube.section!r}: numerics.engine = 'lammps' renders a "
                         f"circular tube only; allowed: section = 'circle', or engine = 'liggghts'")
    on = active_effects(scene, "piston")
    other = [k for k in on if k not in RENDERED_EFFECTS]
    if other:
        keys = "; ".join(f"{k} ({on[k]})" for k in other)
        raise SceneError(f"scene key numerics.engine = 'lammps': the LAMMPS stage does not render {keys}; "
                         f"allowed: engine = 'liggghts', or a scene without them")
    if scene.preload.stress_pa > 0:
        raise SceneError("scene key preload.stress_pa: the preloaded bed is handed to the piston stage in a LIGGGHTS "
                         "restart file (its contacts' tangential springs with it); allowed: 0, or numerics.engine = 'liggghts'")


def _contact(on: dict, friction_effect: str, mu: str) -> str:
    """The granular model of one contact family, in pair_coeff / fix wall/gran syntax."""
    tangential = (f"tangential mindlin NULL ${{tangential_damping}} ${{{mu}}}" if friction_effect in on
                  else "tangential linear_nohistory 0.0 0.0")
    rest = "${restitution}" if "damping" in on else "1.0"        # e = 1: no damping
    # LIGGGHTS' cdt holds mu_r F_n R* against rolling; LAMMPS' sds reaches the same cap past a stiff spring
    rolling = " rolling sds ${rolling_k} 0.0 ${rolling_friction}" if "rolling_resistance" in on else ""
    # LIGGGHTS' sjkr pulls with k_c times the contact area (about pi R delta); LAMMPS' nearest is DMT's constant
    # 4 pi gamma R, equal to it at COHESION_OVERLAP (docs/theory.md 2.7)
    if "cohesion" in on:
        # LAMMPS takes coeff_restitution (LIGGGHTS' damping) with a non-cohesive normal model only: with DMT,
        # viscoelastic damping, matched to LIGGGHTS' at the same reference overlap (cohesion_damping)
        eta = "${cohesion_eta}" if "damping" in on else "0.0"
        return f"dmt ${{youngs_modulus}} {eta} ${{poisson}} ${{cohesion_gamma}} {tangential}{rolling} damping viscoelastic"
    return f"hertz/material ${{youngs_modulus}} {rest} ${{poisson}} {tangential}{rolling} damping coeff_restitution"


ROLLING_OVERLAP = 1e-3       # the rolling spring's stiffness: the Mindlin k_t of two mean grains at this overlap over r
COHESION_OVERLAP = 1e-3      # DMT's constant pull equals sjkr's at this overlap over the mean grain's radius


def cohesion_gamma(scene: Scene) -> float:
    """J/m^2, LAMMPS' DMT surface energy standing for LIGGGHTS' sjkr energy density k_c: sjkr pulls two grains of
    radius r with k_c pi delta (4 r - delta)/4 and a grain on a wall with k_c pi delta (2 r - delta), DMT with
    4 pi gamma R* and 4 pi gamma r; both agree at delta = COHESION_OVERLAP r with gamma = k_c delta/2. Above that
    overlap sjkr pulls harder, in proportion, below it DMT does."""
    r = 0.5 * scene.bed.particle_diameter_m
    return 0.5 * scene.physics.cohesion_energy_density_j_m3 * COHESION_OVERLAP * r


def rolling_stiffness(scene: Scene) -> float:
    """N/m, LAMMPS' sds rolling spring: k_t = 8 G* sqrt(R* delta) of two grains of bed.particle_diameter_m at an
    overlap of ROLLING_OVERLAP of their radius, G* = G/(2 (2 - nu)). Past it the torque is capped at
    mu_r F_n R*, LIGGGHTS' cdt torque; the spring only sets how soon a contact reaches that cap."""
    m, r = scene.material, 0.5 * scene.bed.particle_diameter_m
    g_star = shear_modulus_pa(m.youngs_modulus_pa, m.poisson_ratio) / (2.0 * (2.0 - m.poisson_ratio))
    return 8.0 * g_star * math.sqrt(0.5 * r * ROLLING_OVERLAP * r)


def cohesion_damping(scene: Scene) -> float:
    """1/(m s), LAMMPS' viscoelastic eta_n0 (eta_n = eta_n0 a m*) that gives two mean grains at COHESION_OVERLAP
    LIGGGHTS' restitution damping gamma_n = 2 sqrt(5/6) |beta| sqrt(S_n m*), S_n = 2 E* a,
    beta = ln e / sqrt(ln^2 e + pi^2). It grows as a where LIGGGHTS' grows as sqrt(a)."""
    m, r = scene.material, 0.5 * scene.bed.particle_diameter_m
    e_star = m.youngs_modulus_pa / (2.0 * (1.0 - m.poisson_ratio**2))
    a = math.sqrt(0.5 * r * COHESION_OVERLAP * r)
    m_star = 0.5 * m.density_kg_m3 * 4.0 / 3.0 * math.pi * r**3
    ln_e = math.log(m.restitution)
    beta = abs(ln_e) / math.sqrt(ln_e**2 + math.pi**2)
    return 2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(2.0 * e_star * a * m_star) / (a * m_star)


def lammps_values(values: dict, scene: Scene, radius_min_m: float, lid_z_m: float) -> dict:
    """The LIGGGHTS piston stage's variables, less its mesh, plus what LAMMPS needs."""
    m = scene.material
    out = {k: v for k, v in values.items() if k != "piston_stl"}
    if "rolling_friction" in out:
        out["rolling_k"] = rolling_stiffness(scene)
    if "cohesion_energy_density" in out:
        out["cohesion_gamma"] = cohesion_gamma(scene)
        if scene.material.restitution < 1.0:
            out["cohesion_eta"] = cohesion_damping(scene)
    out.update({"lid_z": lid_z_m, "radius_min": radius_min_m, "density": m.density_kg_m3,
                "tangential_damping": tangential_damping_ratio(m.poisson_ratio),
                "rayleigh_time": rayleigh_time_s(radius_min_m, m.density_kg_m3, m.youngs_modulus_pa, m.poisson_ratio)})
    return out


def wall_heating_lines() -> list[str]:
    """inputs/inc.heating (the frictional power each grain dissipates at the tube wall) for LAMMPS: the same
    lines, with LIGGGHTS' stored tube force read from LAMMPS' wall contacts."""
    from tubedem.engines.includes import include_text

    text = include_text("inc.heating")
    for a, b in TUBE_FORCE.items():
        text = text.replace(a, b)
    return ["# as inputs/inc.heating, with the tube force from fix tube's contacts:", *text.splitlines()]


def render_piston(scene: Scene, values: dict) -> str:
    """The complete LAMMPS input script of the piston stage; ``values`` gives every variable's default."""
    check_scene(scene)
    on = active_effects(scene, "piston")
    head = [f"# tubedem stage piston of scene '{_safe_comment(scene.scene.name)}', for LAMMPS: a planar piston pushes "
            "the bed at constant speed against a fixed end plate (Hill & Kapila, section 4.2).",
            "# Rendered by tubedem (python/tubedem/engines/lammps.py, effects from python/tubedem/engines/effects.py).",
            "# Effects on: " + _safe_comment(", ".join(f"{k} ({v})" for k, v in on.items()) or "none"),
            "# Runnable by hand from a run directory, with the lammps wheel's lmp and MPICH's libraries:",
            "#   LD_LIBRARY_PATH=<venv>/lib <venv>/bin/lmp -in inputs/in.piston -var NAME VALUE ...   (SI units throughout)",
            ""]
    head += variable_lines(values, LAMMPS_VAR_DOCS)
    keep = ["contacts"]
    body = ["", "units         si", "atom_style    sphere", "atom_modify   map array", "boundary      f f f",
            "newton        off", "comm_modify   vel yes", "read_data     ${data}",
            "neighbor      ${skin} bin", "neigh_modify  delay 0", "",
            "pair_style granular",
            f"pair_coeff * * {_contact(on, 'grain_friction', 'mu_particle')}",
            "timestep ${dt}", "",
            f"fix tube all wall/gran granular {_contact(on, 'tube_wall_friction', 'mu_wall')} zcylinder ${{tube_radius}} {' '.join(keep)}",
            f"fix bottom all wall/gran granular {_contact(on, 'end_plate_friction', 'mu_plate')} zplane 0.0 NULL {' '.join(keep)}",
            "# the piston: a plane region whose normal points into the bed, moved by its displacement (LAMMPS",
            "# takes the wall velocity of fix wall/gran/region from it); piston_vz is the velocity, m/s",
            "variable piston_vz equal -${piston_speed}",
            "variable piston_dz equal v_piston_vz*step*dt",
            "region piston plane 0.0 0.0 ${lid_z} 0.0 0.0 -1.0 side in move NULL NULL v_piston_dz units box",
            f"fix pistonwall all wall/gran/region granular {_contact(on, 'piston_friction', 'mu_piston')} region piston contacts",
            "# the force on the piston along +z (N): minus the sum of its contact forces on the grains",
            "variable fz_piston atom f_pistonwall[4]",
            "compute piston_fz all reduce sum v_fz_piston",
            "variable F_pist equal -c_piston_fz"]
    if "gravity" in on:
        body.append(f"fix gravity all gravity {scene.pour.gravity_m_s2!r} vector 0.0 0.0 -1.0")
    body += ["fix integr all nve/sphere", ""]
    if "per_atom_stress" in on:
        body += ["# per-atom contact virial times volume (Pa m^3, negative in compression), as inputs/inc.stress:",
                 "# no kinetic term (tubedem forms it about the slice's mean flow from the dumped velocities);",
                 "# the wall contacts left out, as LIGGGHTS' compute stress/atom leaves them",
                 "compute virial all stress/atom NULL pair"]
    if "wall_forces" in on:
        body += ["# wall force totals on the grains along z (N), from the walls' per-atom contact forces",
                 "compute end_force  all reduce sum f_bottom[4]",
                 "compute tube_force all reduce sum f_tube[4]",
                 "variable F_end  equal c_end_force",
                 "variable F_tube equal c_tube_force"]
    thermo = ["step", "atoms", "ke", "v_F_pist"]
    if "wall_forces" in on:
        thermo += ["v_F_end", "v_F_tube"]
    if "wall_heating" in on:
        body += wall_heating_lines()
        thermo += [f"v_{t}" for t in BY_NAME["wall_heating"].thermo]
    if "stability_instruments" in on:
        body += ["# energy and momentum budgets every step, as inputs/inc.budget, and LIGGGHTS' two time-step",
                 "# checks: dt over the Rayleigh time of the smallest grain, and over the Hertz time of a",
                 "# collision at the largest relative speed (twice the fastest grain, plus the piston's)",
                 "compute ke_t all ke", "compute ke_r all erotate/sphere",
                 "variable pz atom mass*vz", "compute p_z all reduce sum v_pz",
                 "variable E_kin equal c_ke_t", "variable E_rot equal c_ke_r", "variable P_z equal c_p_z",
                 "variable pw equal -v_F_pist*v_piston_vz",
                 "fix budget all ave/time 1 ${thermo_every} ${thermo_every} v_pw v_F_pist v_F_end v_F_tube",
                 "variable W_blk  equal f_budget[1]", "variable Fp_blk equal f_budget[2]",
                 "variable Fe_blk equal f_budget[3]", "variable Ft_blk equal f_budget[4]",
                 "variable speed atom sqrt(vx*vx+vy*vy+vz*vz)", "compute vmax all reduce max v_speed",
                 "variable dt_R equal dt/${rayleigh_time}",
                 "variable m_eff equal 0.5*${density}*4.0/3.0*PI*${radius_min}^3",
                 "variable y_eff equal ${youngs_modulus}/(2.0*(1.0-${poisson}^2))",
                 "variable v_rel equal 2.0*c_vmax+${piston_speed}",
                 "variable dt_H equal dt/(2.87*(v_m_eff^2/(0.5*${radius_min}*v_y_eff^2*v_v_rel))^0.2)"]
        thermo += [f"v_{t}" for t in BY_NAME["stability_instruments"].thermo]
    lost = "ignore" if "stability_instruments" in on else "error"
    body += [f"thermo_style custom {' '.join(thermo)}", "thermo ${thermo_every}",
             f"thermo_modify lost {lost} norm no format float %.15g", ""]
    cols = dump_columns(on, scene.section.kind)
    ext = frame_suffix(scene)
    # LIGGGHTS' column names: the tube's stored force is f_force_tube[1..3], LAMMPS' contacts[2..4]
    lmp_cols = [TUBE_FORCE.get(c, c) for c in cols]
    rename = " ".join(f"colname {a} {b}" for a, b in zip(lmp_cols, cols) if a != b)
    def dump(name, every):
        return (f"dump {name} all custom {every} ${{out_dir}}/dumps/dump.*.{ext} {' '.join(lmp_cols)}",
                f"dump_modify {name} sort id format float %.17g {rename}".rstrip())

    body += [*dump("frames", "${dump_every}"), ""]
    hold = HOLD_LINES if "hold_steps" in values else []
    if hold and "unload_force" not in values:
        # held frames fall on the frame interval: the stop itself needs no frame of its own
        body += ["include inputs/inc.target", *hold]
    elif "target_force" in values:
        body += target_stop(list(dump("last", "1")), [*hold, *(UNLOAD_LINES if "unload_force" in values else [])])
    else:
        body.append("run ${steps}")
    return "\n".join(head + body) + "\n"


# The held and the unloaded piston (inputs/inc.hold, inc.unload) for a piston that LAMMPS moves by its
# displacement: the displacement is frozen, or turned back from where it is, by redefining the equal-style
# variables the region and the budget read (LAMMPS keeps a redefined variable's place, so the runs go on
# without a setup); $(...:%.17g) takes the displacement at that step to full precision.
HOLD_LINES = [
    "# the piston held where the target stopped it (as inputs/inc.hold)",
    "variable piston_dz equal $(v_piston_dz:%.17g)",
    "variable piston_vz equal 0.0",
    'print "tubedem: piston held from step ${final_step} for ${hold_steps} steps"',
    "run ${hold_steps} pre no post no"]
UNLOAD_LINES = [
    "# the piston backing out at its loading speed until its block-averaged force falls below unload_force",
    "# (as inputs/inc.unload)",
    "variable piston_dz equal $(v_piston_dz:%.17g)+${piston_speed}*(step-$(step))*dt",
    "variable piston_vz equal ${piston_speed}",
    'print "tubedem: piston reversed from step ${final_step}"',
    "label unload_run",
    "variable uchunk loop ${unload_checks}",
    "  run ${thermo_every} pre no post no",
    '  if "${F_avg} < ${unload_force}" then "jump SELF unload_done"',
    "  next uchunk",
    "  jump SELF unload_run",
    "label unload_done",
    'print "tubedem: piston unloaded at step ${final_step} with piston force ${F_avg} N (block average)"']
