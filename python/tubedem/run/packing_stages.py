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

import numpy as np

from tubedem.engines.stages import perturb_values, piston_dt, pour_values
from tubedem.errors import PackingError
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
        "max_overlap_over_radius": ov,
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
