"""The summary contract: every top-level key summary.json may hold, with its unit, meaning and writer.

summary.json is written once per run by :class:`tubedem.run.measure.Measurements` (strict JSON,
non-finite numbers as null); :data:`SUMMARY` is its schema beside the scene's (``tubedem schema
--summary`` prints it). ``when`` says which runs carry a key: ``always``, or the scene key or effect
that turns it on. A key missing from this table is a key nobody documented, and the engine tests
refuse it (:func:`undocumented_keys`). Nested values (``stability``, ``wave_gauges``, ``steps``...)
are documented as one key each, their layout in the analysis that writes them.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SummaryField", "SUMMARY", "undocumented_keys", "summary_markdown"]


@dataclass(frozen=True)
class SummaryField:
    name: str
    unit: str          # SI, "-" for a pure number, "" for text or a table
    meaning: str
    writer: str        # the module that computes it
    when: str = "always"


_M = "run/measure.py"
_P = "run/packing_stages.py"
_F = "analysis/friction.py, analysis/friction_error.py"
_W = "analysis/waves.py"
_FIT = "output.friction_length_fit"
_WAVE = "output.wave_tracking"


def _f(name, unit, meaning, writer=_M, when="always"):
    return SummaryField(name, unit, meaning, writer, when)


SUMMARY: tuple[SummaryField, ...] = (
    # --- provenance ---------------------------------------------------------------------------
    _f("tubedem_version", "", "the tubedem version that wrote the run"),
    _f("piston_engine", "", "the engine of the piston stage: liggghts or lammps (numerics.engine)"),
    _f("piston_engine_version", "", "the engine's version line from its log"),
    _f("scene", "", "scene.name"),
    _f("scene_file", "", "the scene file the run was started from"),
    _f("processes", "-", "MPI processes of the LIGGGHTS stages (numerics.processes or the bed size)"),
    _f("effects", "", "the effects the piston stage turned on, each with the scene key that asked for it",
       "engines/effects.py"),
    _f("profile_columns", "", "the columns profiles.csv holds", "engines/render.py"),
    _f("stress_definition", "", "which stress the profiles hold: 'relative' (contact virial plus the kinetic part "
       "about each slice's mean flow), 'full' (LIGGGHTS' stress/atom with the full velocity) or none",
       "analysis/grain_stress.py"),
    # --- the bed --------------------------------------------------------------------------------
    _f("n_particles", "-", "grains in the bed", _P),
    _f("phi0", "-", "solid fraction of the bed the piston stage starts from (after the shrink, or the preload)", _P),
    _f("poured_solid_fraction", "-", "solid fraction of the bed as poured or generated, before the shrink", _P),
    _f("packing_method", "", "packing.method", _P),
    _f("shrink_factor", "-", "the radii's factor that brought the poured bed to bed.solid_fraction", _P),
    _f("particle_diameter_m", "m", "mean grain diameter", _P),
    _f("bed_length_m", "m", "bed length the piston stage starts from (the lid, or the preload's face)", _P),
    _f("mean_free_path_m", "m", "mean free path of the shrunk bed, the perturbation's length scale", _P),
    _f("perturb_time_s", "s", "simulated time of the perturbation stage", _P),
    _f("max_overlap_after_shrink_over_radius", "-", "largest grain-grain overlap over the smaller radius right "
       "after the shrink", _P),
    _f("packing_max_overlap_over_radius", "-", "largest grain-grain overlap over the smaller radius of the bed the piston "
       "stage starts from (the stroke's own is stability.max_overlap_over_radius)", _P),
    _f("max_wall_overlap_over_radius", "-", "largest grain-wall overlap over the radius of that bed", _P),
    _f("packing_from_run", "", "the run directory (its name) whose packing stages built this run's bed (run --packing)",
       "run/shared_packing.py", "--packing"),
    _f("phi0_before_preload", "-", "solid fraction before the preload stage", _P, "[preload]"),
    _f("bed_length_before_preload_m", "m", "bed length before the preload stage", _P, "[preload]"),
    _f("preload_stress_pa", "Pa", "axial stress the preload pressed the bed to", _P, "[preload]"),
    _f("preload_stroke_m", "m", "how far the preload's face moved in", _P, "[preload]"),
    _f("preload_rms_speed_m_s", "m/s", "rms grain speed when the preload ended (the bed at rest: near 0)", _P, "[preload]"),
    _f("preload_face_overlap_over_radius", "-", "largest overlap of the top grains with the preload's face", _P,
       "[preload]"),
    # --- the tube, materials and piston (the scene's values as the run used them) ----------------
    _f("delta_m", "m", "the section's hydraulic length A/P (D/4 for a circle)", "geometry.py"),
    _f("tube_section", "", "the section: kind, sizes, area_m2, perimeter_m", "geometry.py"),
    _f("tube_diameter_m", "m", "4 A/P (a rectangle's hydraulic diameter stands in for D)"),
    _f("tube_over_particle_diameter", "-", "tube_diameter_m over particle_diameter_m"),
    _f("mu_w", "-", "friction.tube_wall"),
    _f("mu_p", "-", "friction.particle"),
    _f("mu_piston", "-", "friction.piston"),
    _f("mu_end_plate", "-", "friction.end_plate"),
    _f("youngs_modulus_pa", "Pa", "material.youngs_modulus_pa"),
    _f("poisson_ratio", "-", "material.poisson_ratio"),
    _f("density_kg_m3", "kg/m^3", "material.density_kg_m3"),
    _f("restitution", "-", "material.restitution"),
    _f("piston_speed_m_s", "m/s", "piston.speed_m_s"),
    _f("piston_stroke_m", "m", "piston.stroke_m"),
    _f("piston_held_from_step", "-", "step from which the piston was held (piston.hold_frames), else null",
       "run/piston.py"),
    _f("piston_reversed_from_step", "-", "step from which the piston backed out (piston.unload), else null",
       "run/piston.py"),
    # --- time step ------------------------------------------------------------------------------
    _f("timestep_s", "s", "the piston stage's time step", "timestep.py"),
    _f("timestep_over_rayleigh", "-", "the step over the smallest grain's Rayleigh time", "timestep.py"),
    _f("timestep_over_hertz", "-", "the step over the Hertz contact time at the largest impact speed", "timestep.py"),
    _f("steps_per_hertz_collision", "-", "steps per Hertz contact time", "timestep.py"),
    _f("pour_timestep_s", "s", "the pour's time step (null for a Python packing)", _P),
    # --- the stroke -------------------------------------------------------------------------------
    _f("piston_force_final_n", "N", "piston force on the last thermo line"),
    _f("piston_stress_final_pa", "Pa", "piston force over the section's area on the stroke's last line"),
    _f("end_plate_force_final_n", "N", "end plate force on the last thermo line", when="wall_forces effect"),
    _f("tube_wall_force_final_n", "N", "axial tube wall force on the last thermo line", when="wall_forces effect"),
    _f("force_balance_rel_error", "-", "|F_piston - F_end - F_wall| / |F_piston| on the last line",
       when="wall_forces effect"),
    _f("bed_wave_speed_m_s", "m/s", "sqrt(dsigma/deps / rho) from the last quarter of the piston's stress-strain "
       "curve (null when it does not rise)"),
    _f("piston_mach", "-", "piston speed over bed_wave_speed_m_s"),
    _f("dynamic_stress_ratio", "-", "rho c u_p over the final piston stress: how far from quasi-static"),
    _f("frames", "-", "dump frames analysed"),
    _f("slices", "-", "slices along the tube"),
    _f("slice_width_m", "m", "slice width"),
    _f("steps", "", "steps run per stage", "run/context.py"),
    _f("stage_wall_time_s", "s", "wall time per stage (and of the analysis), a table by stage", "run/context.py"),
    _f("stable", "-", "stability.stable: no instrument over its limit (null without the instruments)"),
    _f("stability", "", "the stability instruments: residuals, overlaps, lost grains, the contact step, limits, "
       "violations, costs", "analysis/stability.py", "output.stability_checks"),
    # --- the friction length (Hill & Kapila 4.2) ---------------------------------------------------
    _f("friction_length_fit_m", "m", "decay length l of the axial stress, fitted over the fit window", _F, _FIT),
    _f("friction_length_fit_ci95_m", "m", "its 95% interval (bootstrap over slices and frames)", _F, _FIT),
    _f("friction_length_theory_m", "m", "delta/(mu_w K), Janssen's length with the measured K", _F, _FIT),
    _f("friction_length_theory_ci95_m", "m", "its 95% interval", _F, _FIT),
    _f("friction_length_rel_error", "-", "(l_fit - delta/(mu_w K)) / (delta/(mu_w K))", _F, _FIT),
    _f("friction_length_mobilised_m", "m", "delta/(mu_mob K), with the friction the wall mobilised", _F, _FIT),
    _f("friction_length_mobilised_rel_error", "-", "(l_fit - delta/(mu_mob K)) / (delta/(mu_mob K))", _F, _FIT),
    _f("K", "-", "wall normal over axial stress, the fit window's mean", _F, _FIT),
    _f("K_ci95", "-", "its 95% interval", _F, _FIT),
    _f("K_median", "-", "its median over the window's slices", _F, _FIT),
    _f("K_slope_per_m", "1/m", "slope of K along the bed", _F, _FIT),
    _f("K_slope_ci95_per_m", "1/m", "its 95% interval", _F, _FIT),
    _f("mu_mobilised", "-", "wall shear over wall normal stress, the window's mean (<= mu_w)", _F, _FIT),
    _f("mu_mobilised_ci95", "-", "its 95% interval", _F, _FIT),
    _f("mu_mobilised_median", "-", "its median over the window's slices", _F, _FIT),
    _f("piston_stress_fit_pa", "Pa", "the fit's axial stress at the piston", _F, _FIT),
    _f("fit_r2", "-", "R^2 of the log-linear fit", _F, _FIT),
    _f("fit_slices", "-", "slices in the fit window", _F, _FIT),
    _f("fit_frames", "-", "frames in the fit window (output.fit_frames)", _F, _FIT),
    _f("fit_x_range_m", "m", "distance from the piston covered by the window", _F, _FIT),
    _f("friction_error_parts", "", "the error of l_fit against delta/(mu_w K) split into its parts", _F, _FIT),
    _f("friction_error_dominant", "", "the largest of those parts", _F, _FIT),
    # --- the compaction front (Borg & Vogler 3-4) ---------------------------------------------------
    _f("wave_field", "", "the profile column the front is tracked on", _W, _WAVE),
    _f("wave_level", "-", "the level between ahead and behind that marks the front", _W, _WAVE),
    _f("wave_frames_used", "-", "frames the front's speed is fitted over", _W, _WAVE),
    _f("wave_speed_m_s", "m/s", "Us, the front's speed", _W, _WAVE),
    _f("wave_speed_stderr_m_s", "m/s", "its standard error", _W, _WAVE),
    _f("wave_speed_mass_balance_m_s", "m/s", "Us from the mass jump with the measured phi behind (null if unresolved)",
       _W, _WAVE),
    _f("wave_particle_velocity_m_s", "m/s", "up, the mean velocity behind the front", _W, _WAVE),
    _f("wave_behind_pa", "Pa", "the tracked field behind the front", _W, _WAVE),
    _f("wave_sigma_zz_behind_pa", "Pa", "axial contact stress behind the front", _W, _WAVE),
    _f("wave_mean_flow_flux_behind_pa", "Pa", "rho u_z^2 of the mean flow behind the front (in no contact)", _W, _WAVE),
    _f("wave_sigma_momentum_balance_pa", "Pa", "rho_s phi0 Us up from the mass jump's Us (null if unresolved)", _W, _WAVE),
    _f("wave_sigma_momentum_balance_measured_pa", "Pa", "rho_s phi0 Us up with the tracked Us", _W, _WAVE),
    _f("wave_solid_fraction_ahead", "-", "solid fraction ahead of the front", _W, _WAVE),
    _f("wave_solid_fraction_behind", "-", "solid fraction behind the front", _W, _WAVE),
    _f("wave_solid_fraction_behind_mass_balance", "-", "phi behind from the mass jump, phi0 Us/(Us - up)", _W, _WAVE),
    _f("wave_rise_time_s", "s", "10-90% rise time of the front at a fixed slice", _W, _WAVE),
    _f("wave_thickness_m", "m", "10-90% thickness of the front", _W, _WAVE),
    _f("wave_thickness_growth_m_s", "m/s", "how fast the 10-90% thickness grows (0 for a steady front)", _W, _WAVE),
    _f("wave_stress_over_momentum_rate", "-", "the impulse of the contact stress plus the mean flow's flux across a "
       "plane ahead of the piston over the momentum the bed beyond it gains (1: the stress carries the momentum)",
       _W, _WAVE),
    _f("wave_strain_rate_max_per_s", "1/s", "largest axial strain rate across the front", _W, _WAVE),
    _f("wave_gauges", "", "Lagrangian gauges: arrival times, Us, the front's spread and rise", "analysis/gauges.py", _WAVE),
    _f("wave_structure", "", "the front's structure: cell stresses, deviators, sideways velocities",
       "analysis/wave_structure.py", _WAVE),
    # --- wall heating (Hill & Kapila 5) ---------------------------------------------------------
    _f("wall_heat_flux_max_w_m2", "W/m^2", "largest frictional heat flux into the wall", when="wall_heating effect"),
    _f("wall_temperature_rise_max_k", "K", "largest wall surface temperature rise at the last frame",
       when="wall_heating effect"),
    _f("wall_temperature_rise_max_z_m", "m", "where it is", when="wall_heating effect"),
    _f("wall_frictional_power_final_w", "W", "frictional power at the wall on the last thermo line",
       when="wall_heating effect"),
    _f("time_to_melt_s", "s", "time the wall first reaches heating.melt_temperature_rise_k (null: not reached)",
       when="heating.melt_temperature_rise_k > 0"),
)

_NAMES = {f.name for f in SUMMARY}
assert len(_NAMES) == len(SUMMARY), "a summary key is listed twice"


def undocumented_keys(summary: dict) -> list[str]:
    """The top-level keys of ``summary`` that :data:`SUMMARY` does not hold."""
    return sorted(k for k in summary if k not in _NAMES)


def summary_markdown() -> str:
    rows = ["| key | unit | meaning | written by | present |", "|---|---|---|---|---|"]
    for f in SUMMARY:
        rows.append(f"| `{f.name}` | {f.unit or ' '} | {f.meaning} | {f.writer} | {f.when} |")
    return "\n".join(rows)
