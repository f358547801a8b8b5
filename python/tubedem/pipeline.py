"""The stages of one run of a scene, each writing into the run directory.

scene -> pour (LIGGGHTS) -> shrink (Python) -> perturb (LIGGGHTS) -> piston (LIGGGHTS) ->
per-slice profiles -> friction-length comparison -> summary.json and plots. The run directory is a
contract: ``inputs/`` (the scripts, the scene and the piston mesh that ran, plus ``run_*.sh`` to
repeat each stage), ``logs/``, ``packing/``, ``dumps/``, ``profiles.csv``, ``summary.json`` and PNG
plots. ``summary.json`` is written last and only on success; a failed run leaves ``FAILED``.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import time
from pathlib import Path

import numpy as np

from . import __version__
from .compare import fit_friction_length
from .dumps import iter_dumps, read_dump
from .engine import Liggghts, Stage
from .geometry import CircularSection
from .logs import Log
from .packing import (max_overlap_over_radius, mean_free_path_m, next_prime,
                      particle_count, pour_radius_m, random_velocities, shrink_to_solid_fraction,
                      sphere_volume, write_data, PackingError)
from .scene import Scene, SceneError
from .slices import SliceAverager, write_profiles_csv
from .stl import write_piston
from .timestep import hertz_time_s, rayleigh_time_s

FILL_VOLUME_FRACTION = 0.22   # grains per insertion-region volume: insert/pack places them at once


def _processes(scene: Scene, n_particles: int) -> int:
    p = scene["numerics.processes"]
    if p > 0:
        return p
    return 2 if n_particles >= 1500 and (os.cpu_count() or 1) >= 2 else 1


def _seeds(seed: int) -> dict[str, int]:
    """Three distinct primes above 10000, as LIGGGHTS' insertion fixes require."""
    a = next_prime(seed)
    b = next_prime(a + 1)
    return {"seed": a, "seed_template": b, "seed_distribution": next_prime(b + 1)}


def _box(section: CircularSection, z_top: float):
    h = 1.05 * section.radius_m
    return [(-h, h), (-h, h), (-1e-4, z_top)]


class Run:
    """One run of ``scene`` into ``out``; ``execute()`` runs every stage and returns the summary."""

    def __init__(self, scene: Scene, out: str | Path, progress: bool | None = None, echo=print):
        self.scene = scene
        self.out = Path(out)
        self.section = CircularSection(scene["tube.diameter_m"])
        self.engine = Liggghts(self.out, progress=progress)
        self.echo = echo
        self.summary: dict = {}
        self.wall: dict[str, float] = {}
        self.steps: dict[str, int] = {}

    # ---------------------------------------------------------------------------------------
    def execute(self) -> dict:
        self._prepare_dir()
        try:
            self.pour()
            self.shrink()
            self.perturb()
            self.piston()
            self.analyse()
        except BaseException as exc:
            (self.out / "FAILED").write_text(f"{exc.__class__.__name__}: {exc}\n")
            raise
        return self.summary

    def _prepare_dir(self) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        for stale in ("summary.json", "FAILED", "profiles.csv", "report.md"):
            (self.out / stale).unlink(missing_ok=True)
        for d in ("dumps", "packing", "logs", "inputs"):
            shutil.rmtree(self.out / d, ignore_errors=True)
        for png in self.out.glob("*.png"):
            png.unlink()
        for d in ("dumps", "packing", "logs", "inputs"):
            (self.out / d).mkdir()
        (self.out / "inputs" / "scene.toml").write_text(self.scene.text or "")

    def _stage(self, stage: Stage) -> Log:
        steps = f"up to {stage.total_steps}" if stage.name == "pour" else str(stage.total_steps)
        self.echo(f"[{stage.name}] {steps} steps of LIGGGHTS on {stage.processes} process(es)")
        log = self.engine.run(stage)
        self.wall[stage.name] = stage.wall_time_s
        self.steps[stage.name] = int(sum(log.n_steps))
        return log

    # -- stage 1a: pour -----------------------------------------------------------------------
    def pour(self) -> None:
        s, sec = self.scene, self.section
        phi0 = s["bed.solid_fraction"]
        self.n = particle_count(phi0, sec.area_m2, s["bed.length_m"], s["bed.particle_diameter_m"])
        r_pour = pour_radius_m(s.particle_radius_m, phi0)
        r_fill = sec.radius_m - 1.02 * r_pour
        if r_fill <= 0.5 * r_pour:
            raise SceneError(f"scene key tube.diameter_m = {sec.diameter_m:g}: too narrow to pour grains of "
                             f"{2 * r_pour:g} m (the pour diameter for this phi0); allowed: > {2 * (1.02 + 0.5) * r_pour:g}")
        fill_h = self.n * float(sphere_volume(r_pour)) / (math.pi * r_fill**2 * FILL_VOLUME_FRACTION)
        fill_lo = 1.5 * r_pour
        self.box_height = fill_lo + fill_h + 3.0 * r_pour
        dt = 0.15 * rayleigh_time_s(r_pour, s["material.density_kg_m3"], s["pour.youngs_modulus_pa"],
                                    s["material.poisson_ratio"])
        chunk = max(100, int(round(0.005 / dt)))
        max_chunks = max(1, int(math.ceil(s["pour.max_time_s"] / (chunk * dt))))
        self.processes = _processes(s, self.n)
        stage = Stage("pour", "in.pour", {
            "out_dir": "packing", "tube_radius": sec.radius_m, "box_height": self.box_height,
            "fill_z_lo": fill_lo, "fill_z_hi": fill_lo + fill_h, "n_particles": self.n, "radius": r_pour,
            "density": s["material.density_kg_m3"], "youngs_modulus": s["pour.youngs_modulus_pa"],
            "poisson": s["material.poisson_ratio"], "restitution": s["pour.restitution"],
            "friction": s["pour.friction"], "dt": dt, "gravity": s["pour.gravity_m_s2"],
            "chunk_steps": chunk, "max_chunks": max_chunks, "v_rest": s["pour.rest_speed_m_s"],
            **_seeds(s["scene.seed"]), "thermo_every": max(1, chunk // 4), "skin": 0.4 * r_pour,
        }, total_steps=chunk * max_chunks, processes=self.processes)
        log = self._stage(stage)
        vrms = log.column("vrms")[-1]
        if not vrms < s["pour.rest_speed_m_s"]:
            raise PackingError(f"scene key pour.max_time_s = {s['pour.max_time_s']:g}: the bed did not come to rest "
                               f"(rms speed {vrms:.3g} m/s > pour.rest_speed_m_s); allowed: a longer time")
        self.dt_pour = dt

    # -- stage 1b: shrink ---------------------------------------------------------------------
    def shrink(self) -> None:
        s = self.scene
        f = read_dump(self.out / "packing" / "poured.dump")[-1]
        self.poured = f
        sh = shrink_to_solid_fraction(f["z"], f["radius"], self.section.area_m2, s["bed.solid_fraction"])
        self.shrunk = sh
        self.shrink_overlap = max_overlap_over_radius(f["x"], f["y"], f["z"], sh.radius)
        self.radius = sh.radius
        rng = np.random.default_rng(s["scene.seed"])
        v = random_velocities(f.n_atoms, s["perturb.speed_m_s"], rng)
        self.top = sh.lid_z_m + 4.0 * float(sh.radius.max())
        write_data(self.out / "packing" / "shrunk.data", f["id"], f["type"], f["x"], f["y"], f["z"], sh.radius,
                   s["material.density_kg_m3"], _box(self.section, self.top), v)
        r = float(sh.radius.mean())
        self.dt = s["numerics.dt_fraction_rayleigh"] * rayleigh_time_s(
            float(sh.radius.min()), s["material.density_kg_m3"], s["material.youngs_modulus_pa"], s["material.poisson_ratio"])
        number_density = f.n_atoms / (self.section.area_m2 * sh.lid_z_m)
        self.mfp = mean_free_path_m(number_density, 2 * r)

    # -- stage 1c: perturb --------------------------------------------------------------------
    def _material_vars(self) -> dict:
        s = self.scene
        return {"youngs_modulus": s["material.youngs_modulus_pa"], "poisson": s["material.poisson_ratio"],
                "restitution": s["material.restitution"], "dt": self.dt, "tube_radius": self.section.radius_m,
                "skin": 0.4 * float(self.radius.max())}

    def perturb(self) -> None:
        s = self.scene
        speed, n_mfp = s["perturb.speed_m_s"], s["perturb.mean_free_paths"]
        steps = int(math.ceil(n_mfp * self.mfp / (speed * self.dt))) if speed > 0 and n_mfp > 0 else 0
        self.perturb_time_s = steps * self.dt
        if steps:
            self._stage(Stage("perturb", "in.perturb", {
                **self._material_vars(), "out_dir": "packing", "data": "packing/shrunk.data",
                "lid_z": self.shrunk.lid_z_m, "steps": steps, "thermo_every": max(1, steps // 50),
            }, total_steps=steps, processes=self.processes))
            f = read_dump(self.out / "packing" / "perturbed.dump")[-1]
        else:
            f = self.poured
            f.columns["radius"] = self.radius
        self.packing = f
        write_data(self.out / "packing" / "packing.data", f["id"], f["type"], f["x"], f["y"], f["z"], f["radius"],
                   s["material.density_kg_m3"], _box(self.section, self.top))
        ov = max_overlap_over_radius(f["x"], f["y"], f["z"], f["radius"])
        wall_ov = float(np.max(-self.section.wall_gap(f["x"], f["y"], f["radius"]) / f["radius"]))
        self.packing_stats = {
            "n_particles": int(f.n_atoms),
            "phi0": self.shrunk.solid_fraction,
            "poured_solid_fraction": self.shrunk.poured_solid_fraction,
            "shrink_factor": self.shrunk.factor,
            "particle_diameter_m": float(2 * np.mean(f["radius"])),
            "bed_length_m": self.shrunk.lid_z_m,
            "mean_free_path_m": self.mfp,
            "perturb_time_s": self.perturb_time_s,
            "max_overlap_after_shrink_over_radius": self.shrink_overlap,
            "max_overlap_over_radius": ov,
            "max_wall_overlap_over_radius": max(0.0, wall_ov),
        }
        (self.out / "packing" / "packing.json").write_text(json.dumps(self.packing_stats, indent=2) + "\n")
        self.echo(f"[packing] {f.n_atoms} grains, phi0 = {self.shrunk.solid_fraction:.4f} "
                  f"(poured {self.shrunk.poured_solid_fraction:.4f}), d = {2e3 * np.mean(f['radius']):.4g} mm, "
                  f"max overlap {100 * ov:.2g}% of r")

    # -- stage 2: piston ----------------------------------------------------------------------
    def piston(self) -> None:
        s = self.scene
        stl = write_piston(self.out / "inputs" / "piston.stl", self.shrunk.lid_z_m, self.section.radius_m)
        v = s["piston.speed_m_s"]
        steps = int(math.ceil(s["piston.stroke_m"] / (v * self.dt)))
        every = max(1, steps // s["output.frames"])
        steps = every * int(math.ceil(steps / every))
        mu = s["friction.particle"], s["friction.tube_wall"], s["friction.piston"]
        self.piston_log = self._stage(Stage("piston", "in.piston", {
            **self._material_vars(), "out_dir": ".", "data": "packing/packing.data",
            "piston_stl": f"inputs/{stl.name}", "piston_speed": v, "steps": steps, "dump_every": every,
            "thermo_every": max(1, every // 5), "mu_particle": mu[0], "mu_wall": mu[1], "mu_plate": mu[2],
        }, total_steps=steps, processes=self.processes))
        self.piston_steps = steps

    # -- stage 3 and 4: profiles and comparison -----------------------------------------------
    def analyse(self) -> None:
        t0 = time.perf_counter()
        s, sec = self.scene, self.section
        lid = self.shrunk.lid_z_m
        n_sl = max(1, int(round(lid / s.slice_width_m)))
        edges = np.linspace(0.0, lid, n_sl + 1)
        res = SliceAverager(sec, edges, time_per_step_s=self.dt).run(
            str(self.out / "dumps" / "dump.*.txt")).results
        write_profiles_csv(res, self.out / "profiles.csv", time_per_step_s=self.dt)

        v = s["piston.speed_m_s"]
        d = 2.0 * float(np.mean(self.radius))
        ex_p = s["output.fit_exclude_piston_m"] or 2.0 * d
        ex_e = s["output.fit_exclude_end_m"] or 2.0 * d
        times = res.timesteps * self.dt
        z_p = lid - v * times
        lo_edge, hi_edge = edges[:-1], edges[1:]
        xs, sz, sn, tw = [], [], [], []
        last = range(max(0, len(times) - s["output.fit_frames"]), len(times))
        for k in last:
            inside = (lo_edge >= ex_e) & (hi_edge <= z_p[k] - ex_p) & (res.wall_normal_pa[k] > 0)
            xs.append(z_p[k] - res.z_centres_m[inside])
            sz.append(res.sigma_zz_pa[k][inside])
            sn.append(res.wall_normal_pa[k][inside])
            tw.append(res.wall_shear_pa[k][inside])
        xs, sz, sn, tw = map(np.concatenate, (xs, sz, sn, tw))
        fit = fit_friction_length(xs, sz, sn, tw, delta_m=sec.delta_m, mu_w=s["friction.tube_wall"],
                                  x_min_m=ex_p, x_max_m=float(z_p[-1] - ex_e))
        self.wall["analysis"] = time.perf_counter() - t0
        self.summary = self._summary(fit, res, z_p)
        from .report import make_report
        make_report(self.out, self.summary)
        tmp = self.out / ".summary.json.tmp"
        tmp.write_text(json.dumps(self.summary, indent=2) + "\n")
        os.replace(tmp, self.out / "summary.json")

    def _quasi_static(self) -> dict:
        """Piston speed against the bed's wave speed, from the piston stress-stroke curve."""
        s, log = self.scene, self.piston_log
        step = log.column("Step").astype(float)
        sigma_p = log.column("F_pist") / self.section.area_m2
        travel = step * self.dt * s["piston.speed_m_s"]
        length = self.shrunk.lid_z_m - travel
        last = travel >= 0.75 * travel[-1]
        strain = travel[last] / length[last]
        if np.ptp(strain) <= 0 or sigma_p[-1] <= 0:
            return {"bed_wave_speed_m_s": float("nan"), "piston_mach": float("nan"), "dynamic_stress_ratio": float("nan")}
        modulus = np.polyfit(strain, sigma_p[last], 1)[0]
        rho_bulk = s["material.density_kg_m3"] * self.shrunk.solid_fraction * self.shrunk.lid_z_m / length[-1]
        c = math.sqrt(max(modulus, 0.0) / rho_bulk)
        return {"bed_wave_speed_m_s": c,
                "piston_mach": s["piston.speed_m_s"] / c if c > 0 else float("inf"),
                "dynamic_stress_ratio": rho_bulk * c * s["piston.speed_m_s"] / float(sigma_p[-1]),
                "piston_stress_final_pa": float(sigma_p[-1])}

    def _summary(self, fit, res, z_p) -> dict:
        s, log = self.scene, self.piston_log
        f_p = log.column("F_pist")
        f_end = log.column("F_end")
        f_tube = log.column("F_tube")
        ref = np.abs(f_p[-1])
        balance = float(abs(f_p[-1] - f_end[-1] - f_tube[-1]) / ref) if ref > 0 else float("nan")
        r = float(np.mean(self.radius))
        rho, E, nu = s["material.density_kg_m3"], s["material.youngs_modulus_pa"], s["material.poisson_ratio"]
        out = {
            "tubedem_version": __version__,
            "scene": s["scene.name"],
            "scene_file": s.source,
            **self.packing_stats,
            **fit.as_dict(),
            "delta_m": self.section.delta_m,
            "mu_w": s["friction.tube_wall"],
            "mu_p": s["friction.particle"],
            "mu_piston": s["friction.piston"],
            "mu_end_plate": s["friction.end_plate"],
            "tube_diameter_m": self.section.diameter_m,
            "tube_over_particle_diameter": self.section.diameter_m / (2 * r),
            "piston_speed_m_s": s["piston.speed_m_s"],
            "piston_stroke_m": s["piston.stroke_m"],
            "youngs_modulus_pa": E,
            "poisson_ratio": nu,
            "density_kg_m3": rho,
            "restitution": s["material.restitution"],
            "timestep_s": self.dt,
            "timestep_over_rayleigh": self.dt / rayleigh_time_s(float(np.min(self.radius)), rho, E, nu),
            "timestep_over_hertz": self.dt / hertz_time_s(r, rho, E, nu, max(s["piston.speed_m_s"], 1e-6)),
            "pour_timestep_s": self.dt_pour,
            "force_balance_rel_error": balance,
            "piston_force_final_n": float(f_p[-1]),
            "end_plate_force_final_n": float(f_end[-1]),
            "tube_wall_force_final_n": float(f_tube[-1]),
            **self._quasi_static(),
            "frames": int(len(res.timesteps)),
            "slices": int(len(res.z_centres_m)),
            "slice_width_m": float(res.dz_m[0]),
            "steps": dict(self.steps),
            "stage_wall_time_s": dict(self.wall),
            "processes": self.processes,
        }
        return out
