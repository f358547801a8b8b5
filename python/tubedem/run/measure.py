"""The measurements of a finished piston stage that fill summary.json: profiles, fit, waves, instruments.

Reads the run directory's dumps once, feeding each frame to the per-slice averages (Borg & Vogler
section 3) and the stability instruments together, then works on the slice results: the
friction-length fit of Hill & Kapila section 4.2, the compaction-front tracking of Borg & Vogler
section 4 and the wall heating of Hill & Kapila section 5; with the piston log, the bed and piston
results and the step-halving replay when there was one (run/probe.py) it assembles summary.json.
Scene values are read through the scene's typed tables.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from tubedem import __version__
from tubedem.analysis.base import run_analyses
from tubedem.analysis.friction import fit_friction_length, window_table
from tubedem.analysis.friction_error import bootstrap, dominant_part, error_parts, estimate, uniformity
from tubedem.analysis.slices import SliceAverager, write_profiles_csv
from tubedem.analysis.stability import GrainMaterial, InstrumentAnalysis, Instruments, Limits, StabilitySetup, thermo_rows
from tubedem.engines.effects import active_effects
from tubedem.engines.render import profile_columns
from tubedem.io.atomic import jsonable, write_csv_atomic, write_json_atomic
from tubedem.io.dumps import frame_files, iter_dumps
from tubedem.run.probe import REPLAY_STAGES, Replay
from tubedem.run.results import BedResult, PistonResult
from tubedem.scene import Scene
from tubedem.timestep import step_fractions

# summary.json's 95% intervals of the friction-length fit -> the bootstrap's names
CI_KEYS = {"friction_length_fit_ci95_m": "friction_length_fit_m", "friction_length_theory_ci95_m": "friction_length_theory_m",
           "K_ci95": "K", "mu_mobilised_ci95": "mu_mobilised"}

WAVE_STRUCTURE_FRAMES = 5      # tracked frames read again for the front's structure

# frames up to this size (a dump file) are read one ahead of the analyses: two frames in memory then
PREFETCH_MAX_FRAME_BYTES = 64 * 2**20

# the effects that dissipate energy: with none on, the energy budget must close by itself
DISSIPATIVE_EFFECTS = ("damping", "grain_friction", "tube_wall_friction", "piston_friction", "end_plate_friction",
                       "rolling_resistance", "cohesion")


class Measurements:
    """The analysis of one piston stage: ``analyse()`` writes the outputs and returns summary.json's dict.
    ``replay``: the step-halving replay of the stage's last frame, when the scene asked for one."""

    def __init__(self, scene: Scene, out: str | Path, bed: BedResult, piston: PistonResult,
                 wall: dict[str, float | None], steps: dict[str, int], replay: Replay | None = None,
                 progress: bool = False):
        self.scene = scene
        self.section = scene.section
        self.out = Path(out)
        self.bed = bed
        self.piston = piston
        self.wall = wall
        self.steps = steps
        self.replay = replay
        self.progress = progress            # a tqdm bar over the frames (a terminal)
        self.summary: dict = {}

    @property
    def _mean_diameter_m(self) -> float:
        return 2.0 * float(np.mean(self.bed.radius_m))

    def analyse(self) -> dict:
        """One pass over the dumps feeding the slice averages and the instruments; then the fit, the
        waves and the wall heating on the slice results; writes the run's outputs and summary.json."""
        t0 = time.perf_counter()
        s, output = self.scene, self.scene.output
        on = active_effects(s, "piston")
        lid = self.bed.lid_z_m
        n_sl = max(1, int(round(lid / s.slice_width_m)))
        slicer = SliceAverager(self.section, np.linspace(0.0, lid, n_sl + 1), density_kg_m3=s.material.density_kg_m3,
                               time_per_step_s=self.bed.dt_s)
        instruments = InstrumentAnalysis(self._stability_setup(on), self.piston.log) \
            if "stability_instruments" in on else None
        files = frame_files(self.out / "dumps")
        frames = iter_dumps(files)
        if self.progress:
            from tqdm.auto import tqdm

            frames = tqdm(frames, total=len(files), desc="  analysis", unit="frame", file=sys.stderr, dynamic_ncols=True)
        small = max((f.stat().st_size for f in files), default=0) <= PREFETCH_MAX_FRAME_BYTES
        run_analyses(frames, *(a for a in (slicer, instruments) if a is not None), prefetch=small)
        res = slicer.results
        write_profiles_csv(res, self.out / "profiles.csv", time_per_step_s=self.bed.dt_s, columns=profile_columns(on))
        z_p = self.piston.motion(lid, s.piston.speed_m_s, self.bed.dt_s).face_z_m(res.timesteps)
        extra = {}
        if output.friction_length_fit and not self.piston.engine_error:
            extra.update(self._fit(res, z_p))
        if output.wave_tracking:
            extra.update(self._waves(res, z_p))
        if "wall_heating" in on:
            extra.update(self._wall_heating(res))
        if self.replay is not None and self.replay.skipped is None:
            self.wall[REPLAY_STAGES[0]] = self.replay.wall_time_s      # both replays
        if instruments is not None:
            extra["stability"] = self._stability(instruments.results, instruments.setup)
            if self.piston.engine_error:
                st = extra["stability"]
                st["stable"] = False
                st["violations"]["engine"] = {"frame": None, "step": int(self.piston.log.column("Step")[-1]),
                                              "error": self.piston.engine_error}
        self.wall["analysis"] = time.perf_counter() - t0
        self.summary = jsonable(self._summary(extra, res, on))      # as summary.json holds it: NaN as None
        from tubedem.analysis.report import make_report
        make_report(self.out, self.summary)
        write_json_atomic(self.out / "summary.json", self.summary, indent=2)
        return self.summary

    def _fit(self, res, z_p) -> dict:
        """The friction-length fit (Hill & Kapila section 4.2) over the last output.fit_frames frames,
        with the 95% intervals of l, K and mu_mob, the parts of its error and the slope of K(x)
        (analysis/friction_error.py)."""
        out, d = self.scene.output, self._mean_diameter_m
        window = {"exclude_piston_m": out.fit_exclude_piston_m or 2.0 * d,
                  "exclude_end_m": out.fit_exclude_end_m or 2.0 * d, "frames": out.fit_frames}
        theory = {"delta_m": self.section.delta_m, "mu_w": self.scene.friction.tube_wall}
        table = window_table(res, z_p, **window)
        fit = fit_friction_length(*table.flat(), **theory, x_min_m=window["exclude_piston_m"],
                                  x_max_m=float(z_p[-1] - window["exclude_end_m"])).as_dict()
        fit["fit_frames"] = min(out.fit_frames, len(z_p))
        try:
            ci = bootstrap(table, **theory)
        except ValueError as exc:            # too few loaded slices for a bootstrap: no interval
            fit["friction_fit_ci_note"] = str(exc)
            ci = {k: (math.nan, math.nan) for k in CI_KEYS.values()}
        for name, key in CI_KEYS.items():
            fit[name] = list(ci[key])
        median = estimate(table, **theory, estimator="median")
        # K and mu_mob as the medians of the per-slice ratios, beside the fit's sigma^2-weighted slopes: where
        # K varies along the bed the two differ by more than the sampling interval (bench/FRICTION.md)
        fit["K_median"], fit["mu_mobilised_median"] = median["K"], median["mu_mobilised"]
        parts = error_parts(table, **theory)
        fit["friction_error_parts"] = parts
        fit["friction_error_dominant"] = dominant_part(parts)
        u = uniformity(table)
        fit["K_slope_per_m"] = u["K_slope_per_m"]
        fit["K_slope_ci95_per_m"] = list(u["K_slope_ci95_per_m"])
        return fit

    def _waves(self, res, z_p) -> dict:
        """Front tracking and Us (waves.py): waves.csv, wave_front.png and the summary entries."""
        from tubedem.analysis.waves import WAVE_CSV_COLUMNS, WaveTracker, plot_front, stress_over_momentum_rate

        s = self.scene
        # two slices, and never under two grain diameters: a finer slicing resolves the profile
        # better but does not move the fitting window closer to the piston or the end plate
        exclude = 2.0 * max(s.slice_width_m, self._mean_diameter_m)
        tr = WaveTracker(res, z_p, self.bed.lid_z_m, exclude_m=exclude).run(res.profiles())
        write_csv_atomic(self.out / "waves.csv", WAVE_CSV_COLUMNS, tr.results.rows())
        plot_front(tr.results, self.out / "wave_front.png", title=s.scene.name)
        out = tr.summary(s.material.density_kg_m3, s.piston.speed_m_s)
        ratio = stress_over_momentum_rate(res, z_p, tr.results.used, density_kg_m3=s.material.density_kg_m3,
                                          area_m2=self.section.area_m2, perimeter_m=self.section.perimeter_m,
                                          exclude_m=exclude, wall_friction=s.friction.tube_wall)
        out["wave_stress_over_momentum_rate"] = ratio if math.isfinite(ratio) else None
        if tr.results.frames_used >= 3 and "per_atom_stress" in active_effects(s, "piston"):
            out["wave_structure"] = self._wave_structure(res, z_p, tr.results, exclude)
        if tr.results.frames_used >= 3 and "velocities" in active_effects(s, "piston"):
            out["wave_gauges"] = self._gauges(tr.results, exclude)
        return out

    def _gauges(self, waves, exclude_m: float) -> dict:
        """Lagrangian gauges (analysis/gauges.py) at a quarter, half and three quarters of the front's farthest
        tracked depth, one grain diameter thick, ten tracers across: gauges.png and the summary entry."""
        from tubedem.analysis.gauges import LagrangianGauges, plot_gauges

        d, lid = self._mean_diameter_m, self.bed.lid_z_m
        reach = float(np.nanmax(np.where(waves.used, waves.front_m, np.nan)))
        depths = [max(exclude_m, f * reach) for f in (0.25, 0.5, 0.75)]
        g = LagrangianGauges([lid - x for x in depths], d, self.section.half_extent_m, waves.particle_velocity_m_s, lid,
                             time_per_step_s=self.bed.dt_s)
        g.run(iter_dumps(frame_files(self.out / "dumps")))
        plot_gauges(g, self.out / "gauges.png", title=self.scene.scene.name)
        return g.summary(d)

    def _wave_structure(self, res, z_p, waves, exclude_m: float) -> dict:
        """The front's structure on up to WAVE_STRUCTURE_FRAMES tracked frames, read again
        (analysis/wave_structure.py): wave_structure.csv, wave_structure.png, the summary entry."""
        from tubedem.analysis.wave_structure import STRUCTURE_CSV_COLUMNS, WaveStructure, pick_frames, plot_structure
        from tubedem.io.dumps import frame_step

        d, lid = self._mean_diameter_m, self.bed.lid_z_m
        steps = pick_frames(res.timesteps, waves.used, WAVE_STRUCTURE_FRAMES)
        index = {int(t): k for k, t in enumerate(res.timesteps)}
        fronts = {t: (lid - float(waves.front_m[index[t]]), float(z_p[index[t]])) for t in steps}
        behind = max(z_pt - z_f for z_f, z_pt in fronts.values()) - exclude_m
        zone = max(0.5 * float(waves.thickness_median_m), d) if math.isfinite(waves.thickness_median_m) else d
        ahead = max(d, min(4.0 * zone, max(z_f for z_f, _ in fronts.values())))
        ws = WaveStructure(self.section, fronts, bin_m=max(self.scene.slice_width_m, 0.5 * d),
                           behind_m=max(behind, 2.0 * zone), ahead_m=ahead, zone_m=zone,
                           density_kg_m3=self.scene.material.density_kg_m3)
        files = [f for f in frame_files(self.out / "dumps") if frame_step(f) in fronts]
        ws.run(iter_dumps(files))
        write_csv_atomic(self.out / "wave_structure.csv", STRUCTURE_CSV_COLUMNS, ws.rows())
        plot_structure(ws, self.out / "wave_structure.png", title=self.scene.scene.name)
        return ws.summary()

    def _stability_setup(self, on) -> StabilitySetup:
        s = self.scene
        m, num = s.material, s.numerics
        return StabilitySetup(
            section=self.section, piston=self.piston.motion(self.bed.lid_z_m, s.piston.speed_m_s, self.bed.dt_s),
            thermo_every=self.piston.thermo_every,
            material=GrainMaterial(m.youngs_modulus_pa, m.poisson_ratio, m.density_kg_m3),
            gravity_m_s2=s.pour.gravity_m_s2 if "gravity" in on else 0.0,
            dissipative=any(k in on for k in DISSIPATIVE_EFFECTS),
            limits=Limits(num.max_energy_residual, num.max_momentum_residual, num.max_overlap_over_radius,
                          num.max_contact_step),
            n_initial=self.bed.n_particles,
            friction_max=max(s.friction.particle, s.friction.tube_wall, s.friction.end_plate, s.friction.piston))

    def _stability(self, inst: Instruments, setup: StabilitySetup) -> dict:
        """instruments.csv and the summary's stability entry."""
        if self.replay is not None:
            self._judge_replay(inst)
        inst.write_csv(self.out / "instruments.csv")
        out = inst.summary()
        out["dissipation"] = ("closing term W - dKE - dU; residual = energy created (a drop of the cumulative "
                              "dissipation, or a negative one)" if setup.dissipative else
                              "no dissipative effect is on: residual = |W - dKE - dU| / W")
        log = self.piston.log
        out["liggghts_timestep_over_rayleigh_max"] = float(np.max(log.column("dt_R")))
        out["liggghts_timestep_over_hertz_max"] = float(np.max(log.column("dt_H")))
        limits = setup.limits
        out["limits"] = {"energy_residual": limits.energy, "momentum_residual": limits.momentum,
                         "max_overlap_over_radius": limits.overlap, "contact_step": limits.contact_step}
        if self.replay is not None:
            out["step_halving_replay"] = self.replay.as_dict()
            out["limits"]["replay_error"] = self.scene.numerics.max_replay_error
        piston_wall = self.wall.get("piston")
        out["cost_over_piston_stage"] = {k: v / piston_wall for k, v in out["cost_s"].items()} if piston_wall else None
        return out

    def _judge_replay(self, inst: Instruments) -> None:
        """The replay's cost, and its verdict: a difference beyond numerics.max_replay_error, or a
        replay the engine stopped, is a violation at the last frame, where the replay starts."""
        rp, limit = self.replay, self.scene.numerics.max_replay_error
        inst.cost_s["step_halving_replay"] = rp.wall_time_s
        if rp.skipped is None and (rp.engine_error is not None or (rp.error is not None and rp.error > limit)):
            frame = next((r["frame"] for r in inst.rows if r["step"] == rp.start_step), None)
            inst.violations["step_halving_replay"] = {"frame": frame, "step": rp.start_step,
                                                      "time_s": rp.start_step * self.bed.dt_s}
            inst.stable = False

    def _wall_heating(self, res) -> dict:
        """Wall surface temperature rise per slice from the sampled frictional flux (Duhamel;
        Hill & Kapila section 5)."""
        from tubedem.theory.analytics import wall_temperature_rise_slices

        heating = self.scene.heating
        q = np.nan_to_num(res.wall_heat_flux_w_m2)
        t, rise = wall_temperature_rise_slices(res.timesteps * self.bed.dt_s, q, heating.wall_effusivity_si)
        j = int(np.argmax(rise[-1]))
        out = {"wall_heat_flux_max_w_m2": float(q.max()),
               "wall_temperature_rise_max_k": float(rise[-1, j]),
               "wall_temperature_rise_max_z_m": float(res.z_centres_m[j]),
               "wall_frictional_power_final_w": float(self.piston.log.column("P_wall")[-1])}
        melt = heating.melt_temperature_rise_k
        if melt > 0:
            hit = np.nonzero(rise.max(axis=1) >= melt)[0]
            out["time_to_melt_s"] = float(t[hit[0]]) if len(hit) else None
        return out

    def _quasi_static(self) -> dict:
        """Piston speed against the bed's wave speed, from the piston stress-stroke curve."""
        u_p = self.scene.piston.speed_m_s
        step, f_pist = thermo_rows(self.piston.log, "F_pist")
        step = step.astype(float)
        sigma_p = f_pist / self.section.area_m2
        if self.piston.stroke_end_step is not None:     # the stroke: the rows before a hold or unloading
            keep = step <= self.piston.stroke_end_step
            step, sigma_p = step[keep], sigma_p[keep]
        travel = step * self.bed.dt_s * u_p
        length = self.bed.lid_z_m - travel
        last = travel >= 0.75 * travel[-1]
        strain = travel[last] / length[last]
        if np.ptp(strain) <= 0 or sigma_p[-1] <= 0:
            return {"bed_wave_speed_m_s": float("nan"), "piston_mach": float("nan"), "dynamic_stress_ratio": float("nan")}
        modulus = np.polyfit(strain, sigma_p[last], 1)[0]
        rho_bulk = self.scene.material.density_kg_m3 * self.bed.solid_fraction * self.bed.lid_z_m / length[-1]
        c = math.sqrt(max(modulus, 0.0) / rho_bulk)
        return {"bed_wave_speed_m_s": c,
                "piston_mach": u_p / c if c > 0 else float("inf"),
                "dynamic_stress_ratio": rho_bulk * c * u_p / float(sigma_p[-1]),
                "piston_stress_final_pa": float(sigma_p[-1])}

    def _forces(self) -> dict:
        log = self.piston.log
        f_p, f_end, f_tube = log.column("F_pist"), log.column("F_end"), log.column("F_tube")
        ref = abs(f_p[-1])
        return {"force_balance_rel_error": float(abs(f_p[-1] - f_end[-1] - f_tube[-1]) / ref) if ref > 0 else None,
                "end_plate_force_final_n": float(f_end[-1]), "tube_wall_force_final_n": float(f_tube[-1])}

    def _summary(self, extra, res, on) -> dict:
        s, log = self.scene, self.piston.log
        m, fr, piston = s.material, s.friction, s.piston
        r = float(np.mean(self.bed.radius_m))
        # against the smallest grain, as the scene's check before the run
        dt = step_fractions(self.bed.dt_s, float(np.min(self.bed.radius_m)), m.density_kg_m3, m.youngs_modulus_pa,
                            m.poisson_ratio, max(piston.speed_m_s, s.perturb.speed_m_s))
        return {
            "tubedem_version": __version__,
            "piston_engine": s.numerics.engine,
            "piston_engine_version": log.version,
            "scene": s.scene.name,
            "scene_file": s.source,
            **self.bed.stats,
            **extra,
            "delta_m": self.section.delta_m,
            "mu_w": fr.tube_wall,
            "mu_p": fr.particle,
            "mu_piston": fr.piston,
            "mu_end_plate": fr.end_plate,
            "tube_section": self.section.as_dict(),
            # a rectangle's hydraulic diameter 4 A/P stands in for D
            "tube_diameter_m": 4.0 * self.section.delta_m,
            "tube_over_particle_diameter": 4.0 * self.section.delta_m / (2 * r),
            "piston_speed_m_s": piston.speed_m_s,
            "piston_stroke_m": piston.stroke_m,
            "piston_held_from_step": self.piston.held_from_step,
            "piston_reversed_from_step": self.piston.reversed_from_step,
            "youngs_modulus_pa": m.youngs_modulus_pa,
            "poisson_ratio": m.poisson_ratio,
            "density_kg_m3": m.density_kg_m3,
            "restitution": m.restitution,
            **{k: dt[k] for k in ("timestep_s", "timestep_over_rayleigh", "timestep_over_hertz",
                                  "steps_per_hertz_collision")},
            "pour_timestep_s": self.bed.dt_pour_s,
            "piston_force_final_n": float(log.column("F_pist")[-1]),
            **(self._forces() if "wall_forces" in on else {}),
            **self._quasi_static(),
            "stress_definition": res.get("stress_definition"),
            "frames": int(len(res.timesteps)),
            "slices": int(len(res.z_centres_m)),
            "slice_width_m": float(res.dz_m[0]),
            "steps": dict(self.steps),
            "stage_wall_time_s": dict(self.wall),
            "processes": self.bed.processes,
            "stable": extra.get("stability", {}).get("stable", None),
            "effects": active_effects(s, "piston"),
            "profile_columns": profile_columns(on),
        }
