"""The sizes, steps and variable values of each LIGGGHTS stage, from the scene and the bed so far.

Shared by the run (with the bed it actually produced) and by ``tubedem render`` (with the nominal
bed: the requested diameter and length), so both render the same scripts. The pour follows Borg &
Vogler (section 2): grains a little larger than asked, inserted at once into a region of the tube
and settled under gravity. Time steps are fractions of the Rayleigh time (tubedem.timestep); the
perturbation lasts a number of mean free paths; the piston stage's frames fall on thermo steps.
"""
from __future__ import annotations

import math
from dataclasses import replace

from tubedem.engines.effects import active_effects
from tubedem.engines.tube import tube_commands
from tubedem.errors import SceneError
from tubedem.packing.shrink import mean_free_path_m, pour_radius_m, sphere_volume
from tubedem.scene import Scene

FILL_VOLUME_FRACTION = 0.22   # grains per insertion-region volume: insert/pack places them at once
NEVER_STEPS = 2_000_000_000   # an interval no stage reaches (LIGGGHTS refuses "restart 0" with a file name)
POUR_WALL_CLEARANCE = 1.02    # insertion region kept this many pour radii off the walls


def seeds(seed: int, bidisperse: bool = False) -> dict[str, int]:
    """Distinct primes above 10000, as LIGGGHTS' insertion fixes require."""
    a = next_prime(seed)
    b = next_prime(a + 1)
    c = next_prime(b + 1)
    out = {"seed": a, "seed_template": b, "seed_distribution": c}
    if bidisperse:
        out["seed_template_small"] = next_prime(c + 1)
    return out


def grain_count(scene: Scene, sizes=None) -> int:
    """The grains of ``sizes`` (default the scene's size distribution) filling the bed at phi0,
    phi0 A L over the mean grain volume: the one count of a bed, poured or generated."""
    sizes = scene.size_distribution() if sizes is None else sizes
    return sizes.count_for_bed(scene.bed.solid_fraction, scene.section.area_m2, scene.bed.length_m)


def pour_counts(scene: Scene) -> tuple[int, int]:
    """(large, small) grains of the pour, which pours the sizes of [bed] (a [distribution] table is
    for the Python generators): the bed's count split as its composition, at least one of each
    size in a bidisperse bed (small: 0 for a monodisperse bed)."""
    sizes = replace(scene, distribution_table=None).size_distribution()
    n = grain_count(scene, sizes)
    if scene.bed.size_ratio == 1.0:
        return n, 0
    n_large, n_small = sizes.counts(n)
    return max(1, int(n_large)), max(1, int(n_small))


def material_values(scene: Scene, stage: str, dt: float, radius_max: float) -> dict:
    on = active_effects(scene, stage)
    m, f, p = scene.material, scene.friction, scene.pour
    pour, piston = stage == "pour", stage == "piston"
    v = tube_commands(scene.section).variables(scene.section)
    v |= {
         "youngs_modulus": p.youngs_modulus_pa if pour else m.youngs_modulus_pa,
         "poisson": m.poisson_ratio,
         "restitution": p.restitution if pour else (m.restitution if "damping" in on else 1.0),
         "mu_particle": p.friction if pour else (f.particle if piston or stage == "preload" else 0.0),
         "mu_wall": p.friction if pour else (f.tube_wall if piston else 0.0),
         "mu_plate": p.friction if pour else (f.end_plate if piston else 0.0),
         "mu_piston": f.piston if piston else 0.0}
    if "rolling_resistance" in on:
        v["rolling_friction"] = scene.physics.rolling_friction
    if "cohesion" in on:
        v["cohesion_energy_density"] = scene.physics.cohesion_energy_density_j_m3
    if "gravity" in on:
        v["gravity"] = p.gravity_m_s2
    v["dt"] = dt
    v["skin"] = 0.4 * radius_max
    return v


def pour_values(scene: Scene) -> tuple[dict, dict]:
    """Variables of the pour stage and the sizing behind them."""
    s, sec, m = scene, scene.section, scene.material
    phi0, ratio = s.bed.solid_fraction, s.bed.size_ratio
    n_large, n_small = pour_counts(s)
    n = n_large + n_small
    r_pour = pour_radius_m(s.particle_radius_m, phi0)
    r_pour_small = r_pour / ratio
    margin = POUR_WALL_CLEARANCE * r_pour
    if sec.inradius_m - margin <= 0.5 * r_pour:
        key = s.width_key
        raise SceneError(f"scene key {key} = {s[key]:g}: too narrow to pour grains of {2 * r_pour:g} m (the pour "
                         f"diameter for this phi0); allowed: > {2 * (POUR_WALL_CLEARANCE + 0.5) * r_pour:g}")
    solid = n_large * float(sphere_volume(r_pour)) + n_small * float(sphere_volume(r_pour_small))
    fill_h = solid / (sec.inset_area_m2(margin) * FILL_VOLUME_FRACTION)
    fill_lo = 1.5 * r_pour
    box_height = fill_lo + fill_h + 3.0 * r_pour
    dt = s.pour_step_s(r_pour_small)
    chunk = max(100, int(round(0.005 / dt)))
    max_chunks = max(1, int(math.ceil(s.pour.max_time_s / (chunk * dt))))
    values = {"out_dir": "packing", **material_values(s, "pour", dt, r_pour),
              "box_half": 1.05 * sec.half_extent_m, "box_height": box_height, "fill_z_lo": fill_lo,
              "fill_z_hi": fill_lo + fill_h, "n_particles": n, "radius": r_pour, "density": m.density_kg_m3,
              "v_insert": 0.5, "chunk_steps": chunk, "max_chunks": max_chunks, "v_rest": s.pour.rest_speed_m_s,
              **seeds(s.scene.seed, bidisperse=n_small > 0), "thermo_every": max(1, chunk // 4)}
    if n_small:
        values["radius_small"] = r_pour_small
        values["large_mass_fraction"] = s.bed.large_volume_fraction
    return values, {"n_particles": n, "radius_pour_m": r_pour, "dt_s": dt, "max_steps": chunk * max_chunks}


def piston_dt(scene: Scene, radius_min_m: float) -> float:
    """The step of the perturb and piston stages: numerics.dt_fraction_rayleigh Rayleigh times of
    the smallest grain (``scene.timestep_fractions`` checks the same step for the nominal bed)."""
    return scene.piston_step_s(radius_min_m)


def perturb_values(scene: Scene, radius_min_m: float, radius_max_m: float, lid_z_m: float,
                   mean_free_path: float) -> tuple[dict, int]:
    dt = piston_dt(scene, radius_min_m)
    speed, n_mfp = scene.perturb.speed_m_s, scene.perturb.mean_free_paths
    steps = int(math.ceil(n_mfp * mean_free_path / (speed * dt))) if speed > 0 and n_mfp > 0 else 0
    return {"out_dir": "packing", "data": "packing/shrunk.data", **material_values(scene, "perturb", dt, radius_max_m),
            "lid_z": lid_z_m, "steps": steps, "thermo_every": max(1, steps // 50)}, steps


PRELOAD_MAX_STRAIN = 0.2      # the preload gives up (an error) once its piston has pressed in this share of the bed
PRELOAD_CHECKS = 200          # force checks (thermo blocks) over that stroke
PRELOAD_REACHED = 0.95        # the press ends, and the hold begins, at this share of the preload force


def preload_values(scene: Scene, radius_min_m: float, radius_max_m: float, lid_z_m: float) -> tuple[dict, int]:
    """Variables of the preload stage (a frictionless piston presses the bed to preload.stress_pa under a
    force servo, which then holds the force for preload.settle_s) and its most steps."""
    s = scene
    dt = piston_dt(s, radius_min_m)
    stroke_steps = int(math.ceil(PRELOAD_MAX_STRAIN * lid_z_m / (s.preload.speed_m_s * dt)))
    thermo = max(1, stroke_steps // PRELOAD_CHECKS)
    hold = thermo * max(1, int(math.ceil(s.preload.settle_s / (dt * thermo))))   # whole servo blocks
    values = {"out_dir": "packing", "data": "packing/packing.data", "piston_stl": "inputs/preload.stl",
              **material_values(s, "preload", dt, radius_max_m), "piston_speed": s.preload.speed_m_s,
              "dump_every": thermo, "thermo_every": thermo,
              "preload_force": s.preload.stress_pa * s.section.area_m2,
              "target_force": PRELOAD_REACHED * s.preload.stress_pa * s.section.area_m2,
              "servo_window": max(1, thermo // 10), "max_checks": max(1, stroke_steps // thermo), "hold_steps": hold}
    if s.preload.settle_damping_s > 0:
        d = s.bed.particle_diameter_m
        values["settle_gamma"] = s.material.density_kg_m3 * math.pi * d**3 / 6.0 / s.preload.settle_damping_s
    return values, stroke_steps + hold


def piston_values(scene: Scene, radius_min_m: float, radius_max_m: float, start_step: int = 0,
                  piston_stl: str = "inputs/piston.stl") -> tuple[dict, int, int]:
    """Variables of the piston stage, its planned steps and the steps between frames. From
    ``start_step`` (a restart file's) the stage runs what is left of the stroke (or of the
    target-force checks), with the piston mesh ``piston_stl`` placed where the face is then."""
    s = scene
    dt = piston_dt(s, radius_min_m)
    steps = int(math.ceil(s.piston.stroke_m / (s.piston.speed_m_s * dt)))
    every = max(1, steps // s.output.frames)
    thermo = max(1, every // 5)
    every = thermo * max(1, every // thermo)       # frames fall on thermo steps (the budgets need both)
    steps = every * int(math.ceil(steps / every))
    values = {"out_dir": ".", "data": "packing/packing.data", "piston_stl": piston_stl,
              **material_values(s, "piston", dt, radius_max_m), "piston_speed": s.piston.speed_m_s,
              "steps": max(every, steps - start_step), "dump_every": every, "thermo_every": thermo}
    if s.output.restart_every_frames > 0:
        values["restart_every"] = every * s.output.restart_every_frames
    elif s.output.step_halving_replay:
        # no restart file during the stroke (writing one re-sorts the atoms: the run would take
        # another trajectory); the replay's is written at the end (render.py)
        values["restart_every"] = NEVER_STEPS
    if s.piston.target_stress_pa > 0:
        values["target_force"] = s.piston.target_stress_pa * s.section.area_m2
        values["max_checks"] = max(1, steps // thermo - start_step // thermo)
        del values["steps"]
        if s.piston.hold_frames > 0:
            values["hold_steps"] = every * s.piston.hold_frames
            steps += values["hold_steps"]
        if s.piston.unload:
            # back out at the loading speed until the block-averaged force is 1% of the target;
            # at most as many blocks as the stroke in had
            values["unload_force"] = 0.01 * values["target_force"]
            values["unload_checks"] = values["max_checks"]
            steps += values["unload_checks"] * thermo
    return values, steps, every


def nominal_values(scene: Scene) -> dict[str, dict]:
    """Every stage's variables for the nominal bed (requested diameter, length, phi0)."""
    r, r_small, length = scene.particle_radius_m, scene.small_radius_m, scene.bed.length_m
    mfp = mean_free_path_m(sum(pour_counts(scene)) / (scene.section.area_m2 * length), 2 * r)
    return {"pour": pour_values(scene)[0],
            "perturb": perturb_values(scene, r_small, r, length, mfp)[0],
            **({"preload": preload_values(scene, r_small, r, length)[0]} if scene.preload.stress_pa > 0 else {}),
            "piston": piston_values(scene, r_small, r)[0]}


def next_prime(n: int) -> int:
    """Smallest prime >= max(n, 10007): LIGGGHTS insists on prime seeds above 10000."""
    n = max(int(n), 10007)
    while True:
        if n % 2 and all(n % k for k in range(3, int(n**0.5) + 1, 2)):
            return n
        n += 1
