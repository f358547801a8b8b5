"""The packing stages of a run: the bed poured in LIGGGHTS and shrunk, or built in Python; then perturbed.

Borg & Vogler's pour-shrink-perturb (section 2): :func:`pour` settles grains under gravity in
LIGGGHTS and reads the poured bed back, :meth:`~tubedem.packing.bed.Bed.shrunk_to` shrinks it to
phi0 (a Python generator, :func:`generate`, delivers a bed at phi0 instead), and :func:`perturb`
gives every grain a random velocity and lets the bed move between the end plate and a lid for a
few mean free paths (the beds of Menikoff & Kober's relaxation and lattice are used as built).
Each stage takes and returns a :class:`~tubedem.packing.bed.Bed`; the last ends in the
:class:`~tubedem.run.results.BedResult` the piston stage starts from, with packing/packing.data,
packing.json and packing.png written.
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

import re

from tubedem.engines.stages import PRELOAD_MAX_STRAIN, perturb_values, piston_dt, pour_values, preload_values
from tubedem.engines.stl import write_piston
from tubedem.errors import PackingError
from tubedem.io.atomic import write_json_atomic
from tubedem.io.dumps import read_dump
from tubedem.packing.bed import Bed
from tubedem.packing.shrink import max_overlap_over_radius, mean_free_path_m, random_velocities
from tubedem.run.context import RunContext, processes_for
from tubedem.run.results import BedResult

UNPERTURBED_METHODS = ("relaxation", "lattice")   # Menikoff & Kober's beds are used as built


def pour(ctx: RunContext) -> tuple[Bed, int, float]:
    """The LIGGGHTS pour and the poured bed; returns (bed, MPI processes, the pour's step in s)."""
    s = ctx.scene
    values, info = pour_values(s)
    n = info["n_particles"]
    processes = processes_for(s, n)
    log = ctx.liggghts("pour", values, info["max_steps"], processes).checked().log
    vrms = log.column("vrms")[-1]
    if not vrms < s.pour.rest_speed_m_s:
        raise PackingError(f"scene key pour.max_time_s = {s.pour.max_time_s:g}: the bed did not come to rest "
                           f"(rms speed {vrms:.3g} m/s > pour.rest_speed_m_s); allowed: a longer time")
    f = read_dump(ctx.dir.path / "packing" / "poured.dump")[-1]
    if f.n_atoms < 0.99 * n:
        raise PackingError(f"scene key bed.solid_fraction = {s.bed.solid_fraction:g}: the pour placed only "
                           f"{f.n_atoms} of {n} grains; allowed: a longer tube.diameter_m or fewer grains")
    ctx.check_frame(f, "pour", f.n_atoms)
    return Bed.from_frame(f, s.section, generator="pour"), processes, info["dt_s"]


def generate(ctx: RunContext) -> tuple[Bed, int]:
    """The bed of the scene's Python generator at phi0; returns (bed, MPI processes of the later stages)."""
    from tubedem.run.generate import build_packing

    t0 = time.perf_counter()
    ctx.echo(f"[generate] {ctx.scene.packing.method} packing in Python")
    bed = build_packing(ctx.scene)
    ctx.wall["generate"] = time.perf_counter() - t0
    return bed, processes_for(ctx.scene, bed.n)


def perturb(ctx: RunContext, bed: Bed, processes: int, dt_pour_s: float | None) -> BedResult:
    """The perturbation of the bed at phi0 (shrunk.data, with its random velocities), the bed the
    piston stage starts from (packing.data) and its statistics."""
    s, sec = ctx.scene, ctx.scene.section
    packing = ctx.dir.path / "packing"
    rng = np.random.default_rng(s.scene.seed)
    bed.write_data(packing / "shrunk.data", s.material.density_kg_m3,
                   random_velocities(bed.n, s.perturb.speed_m_s, rng))
    r_min, r_max = float(bed.radii_m.min()), float(bed.radii_m.max())
    dt = piston_dt(s, r_min)
    mfp = mean_free_path_m(bed.number_density_m3, 2 * float(bed.radii_m.mean()))
    values, steps = perturb_values(s, r_min, r_max, bed.z_hi_m, mfp)
    if s.packing.method in UNPERTURBED_METHODS:
        steps = 0
    final = bed
    if steps:
        ctx.liggghts("perturb", values, steps, processes).checked()
        f = read_dump(packing / "perturbed.dump")[-1]
        ctx.check_frame(f, "perturb", bed.n)
        final = Bed.from_frame(f, sec, bed.z_hi_m, bed.generator, bed.info)
    final.write_data(packing / "packing.data", s.material.density_kg_m3)
    stats = _bed_stats(ctx, bed, final, mfp, steps * dt)
    _packing_report(ctx, final, stats)
    return BedResult(n_particles=final.n, radius_m=bed.radii_m, lid_z_m=bed.z_hi_m, solid_fraction=bed.solid_fraction,
                     dt_s=dt, dt_pour_s=dt_pour_s, processes=processes, stats=stats)


def _bed_stats(ctx: RunContext, shrunk: Bed, final: Bed, mfp: float, perturb_time_s: float) -> dict:
    """The packing entries of summary.json, and the one line the run prints about the bed."""
    x, y, z, r = final.x, final.y, final.z, final.radii_m
    ov = max_overlap_over_radius(x, y, z, r)
    wall_ov = float(np.max(-final.section.wall_gap(x, y, r) / r))
    info = shrunk.info
    # the pour's bed before its shrink, or the deposition's (relaxation and lattice have none)
    poured = info.get("poured_solid_fraction", info.get("deposited_solid_fraction"))
    stats = {
        "n_particles": final.n,
        "phi0": shrunk.solid_fraction,
        "poured_solid_fraction": poured,
        "packing_method": ctx.scene.packing.method,
        "shrink_factor": float(info.get("shrink_factor", 1.0)),
        "particle_diameter_m": float(2 * np.mean(r)),
        "bed_length_m": shrunk.z_hi_m,
        "mean_free_path_m": mfp,
        "perturb_time_s": perturb_time_s,
        "max_overlap_after_shrink_over_radius": max_overlap_over_radius(shrunk.x, shrunk.y, shrunk.z, shrunk.radii_m),
        "packing_max_overlap_over_radius": ov,
        "max_wall_overlap_over_radius": max(0.0, wall_ov),
    }
    ctx.echo(f"[packing] {final.n} grains, phi0 = {stats['phi0']:.4f}, "
             + (f"poured {poured:.4f}, " if poured else "") + f"d = {2e3 * np.mean(r):.4g} mm, "
             f"max overlap {100 * ov:.2g}% of r")
    return stats


def _packing_report(ctx: RunContext, bed: Bed, stats: dict) -> None:
    """packing.json (these numbers plus the statistics of packing/stats.py) and packing.png."""
    from dataclasses import replace

    from tubedem.packing.stats import packing_stats, plot_packing, write_packing_json

    # the bed as the piston stage gets it: the generator's own report is not part of it
    full = packing_stats(replace(bed, generator=ctx.scene.packing.method, info={}), ctx.scene.size_distribution())
    full.update(stats)
    full["radial_distribution"] = _rdf(bed)
    write_packing_json(full, ctx.dir.path / "packing" / "packing.json")
    plot_packing(full, ctx.dir.path / "packing" / "packing.png")


def _rdf(bed: Bed) -> dict:
    """g(r) of the grain centres out to 3 mean diameters, or 0.45 of the tube's half-width in a narrow
    tube (MDAnalysis' InterRDF, analysis/mda.py), and its first peak: at contact, r = d, for a dense bed."""
    from tubedem.analysis.mda import radial_distribution

    d = float(2 * np.mean(bed.radii_m))
    r_max = min(3.0 * d, 0.45 * float(bed.section.half_extent_m))      # reference grains r_max inside the wall
    # a long bed: the slab of RDF_MAX_GRAINS grains about its middle (g(r) is a bulk property)
    z_lo, z_hi = 0.0, bed.z_hi_m
    keep = np.ones(bed.n, bool)
    if bed.n > RDF_MAX_GRAINS:
        z_mid, half = 0.5 * bed.z_hi_m, 0.5 * bed.z_hi_m * RDF_MAX_GRAINS / bed.n
        z_lo, z_hi = z_mid - half, z_mid + half
        keep = (bed.z >= z_lo) & (bed.z <= z_hi)
    try:
        g = radial_distribution(np.column_stack([bed.x[keep], bed.y[keep], bed.z[keep]]), bed.section, r_max_m=r_max,
                                n_bins=60, z_lo_m=z_lo, z_hi_m=z_hi, radii_m=bed.radii_m[keep])
    except ValueError as exc:           # a bed too narrow or short to hold a reference grain 3 d inside
        return {"note": str(exc)}
    k = int(np.argmax(g.g))
    return {"r_m": g.r_m.tolist(), "g": g.g.tolist(), "first_peak_r_over_d": float(g.r_m[k] / d),
            "first_peak_g": float(g.g[k]), "n_reference": float(g.n_reference), "z_range_m": [float(z_lo), float(z_hi)]}


RDF_MAX_GRAINS = 5000       # g(r) of a longer bed from the slab about its middle holding this many


_HELD_RE = re.compile(r"^tubedem: preload held, piston force (\S+) N \(block average\), piston travel (\S+) m", re.M)
_PRESSED_RE = re.compile(r"^tubedem: piston stage ends at step (\d+) with piston force (\S+) N", re.M)


def preload(ctx: RunContext, bed: BedResult) -> BedResult:
    """The bed pressed to preload.stress_pa by a frictionless piston between frictionless walls (the
    grains keep their friction) under a force servo, which then holds the preload for preload.settle_s. The piston stage starts from the
    stage's restart file (the contacts' tangential springs with it; packing.data is the pressed bed
    too, without them), its piston on the pressed face; phi0 and the bed length are the pressed bed's,
    preload_stress_pa the block-averaged piston stress at the end of the hold (the bed as built:
    before_preload.data)."""
    s, packing = ctx.scene, ctx.dir.path / "packing"
    (packing / "packing.data").replace(packing / "before_preload.data")
    values, steps = preload_values(s, float(bed.radius_m.min()), float(bed.radius_m.max()), bed.lid_z_m)
    values["data"] = "packing/before_preload.data"
    write_piston(ctx.dir.path / values["piston_stl"], bed.lid_z_m, s.section.half_extent_m)
    ctx.liggghts("preload", values, steps, bed.processes).checked()
    text = (ctx.dir.path / "logs" / "log.preload").read_text(encoding="utf-8", errors="replace")
    pressed, held = _PRESSED_RE.search(text), _HELD_RE.search(text)
    if pressed is None or held is None:
        raise PackingError(f"stage preload: its log {ctx.dir.path / 'logs' / 'log.preload'} does not say where the "
                           f"piston stopped")
    if not float(pressed.group(2)) > values["target_force"]:    # the press never came within PRELOAD_REACHED of it
        raise PackingError(f"scene key preload.stress_pa = {s.preload.stress_pa:g}: the piston pressed "
                           f"{1e3 * float(held.group(2)):.3g} mm into the bed (its most: {100 * PRELOAD_MAX_STRAIN:g}% "
                           f"at full speed) and carried {float(pressed.group(2)) / s.section.area_m2:.3g} Pa; "
                           f"allowed: a smaller preload.stress_pa")
    force, face = float(held.group(1)), bed.lid_z_m - float(held.group(2))     # the settled bed's, after the hold
    f = read_dump(packing / "preloaded.dump")[-1]
    ctx.check_frame(f, "preload", bed.n_particles)
    pressed_bed = Bed.from_frame(f, s.section, face, s.packing.method)
    pressed_bed.write_data(packing / "packing.data", s.material.density_kg_m3)
    phi = pressed_bed.solid_fraction
    ov = max_overlap_over_radius(pressed_bed.x, pressed_bed.y, pressed_bed.z, pressed_bed.radii_m)
    stats = bed.stats | {"phi0": phi, "bed_length_m": face, "phi0_before_preload": bed.stats["phi0"],
                         "bed_length_before_preload_m": bed.lid_z_m, "preload_stress_pa": force / s.section.area_m2,
                         "preload_stroke_m": bed.lid_z_m - face, "packing_max_overlap_over_radius": ov,
                         "preload_rms_speed_m_s": float(np.sqrt(np.mean(f["vx"] ** 2 + f["vy"] ** 2 + f["vz"] ** 2))),
                         # the top grains' overlap with the face: > 0 where the piston stage's piston starts
                         "preload_face_overlap_over_radius": float(np.max((pressed_bed.z + pressed_bed.radii_m - face)
                                                                          / pressed_bed.radii_m))}
    ctx.echo(f"[preload] pressed to {force / s.section.area_m2:.4g} Pa over {1e3 * (bed.lid_z_m - face):.3g} mm: "
             f"phi0 = {phi:.4f}, max overlap {100 * ov:.2g}% of r")
    _write_preload_json(packing, stats)
    return replace(bed, lid_z_m=face, solid_fraction=phi, stats=stats, restart_file="packing/preloaded.restart")


def _write_preload_json(packing, stats: dict) -> None:
    keys = ("phi0_before_preload", "bed_length_before_preload_m", "preload_stress_pa", "preload_stroke_m", "phi0",
            "bed_length_m", "packing_max_overlap_over_radius", "preload_rms_speed_m_s", "preload_face_overlap_over_radius")
    write_json_atomic(packing / "preload.json", {k: stats[k] for k in keys}, indent=1)
