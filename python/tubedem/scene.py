"""Scene files: the TOML schema of one piston-compaction experiment, its defaults and validation.

This is the only module that knows the TOML keys: :data:`SCHEMA` lists each once, with its type,
unit, default, range and whether only the analysis reads it. Code reads a validated scene through
typed, frozen section objects named as the TOML tables, ``scene.friction.tube_wall`` for
``[friction] tube_wall``, so a key's name is spelled where it is declared and nowhere else; the
dotted path (``scene["friction.tube_wall"]``) is for code that takes a key from the user (sweeps,
knobs). A scene is validated completely before anything runs; every user mistake becomes a
:class:`~tubedem.errors.SceneError` whose message is one line naming the key and what is allowed,
which the command line turns into exit status 2. Units are SI and are part of the key names
(``_m``, ``_pa``, ``_m_s``, ``_kg_m3``); dimensionless keys say so in their doc.
"""
from __future__ import annotations

from tubedem.errors import SceneError, value_range

import math
import re
import tomllib
from dataclasses import dataclass, field, make_dataclass
from pathlib import Path
from typing import Any

REQUIRED = object()
POUR_DT_FRACTION = 0.15       # pour time step, in Rayleigh times of the soft pour material


@dataclass(frozen=True)
class Key:
    section: str
    name: str
    type: type
    default: Any
    doc: str
    unit: str = "-"
    lo: float | None = None          # inclusive lower bound
    hi: float | None = None          # inclusive upper bound
    lo_open: bool = False            # lower bound exclusive
    hi_open: bool = False            # upper bound exclusive
    choices: tuple = ()
    analysis_only: bool = False      # read only by the analysis of a run, never by the engine

    @property
    def path(self) -> str:
        return f"{self.section}.{self.name}"

    def allowed(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        tname = {float: "a number", int: "an integer", str: "a string", bool: "true or false"}[self.type]
        return value_range(tname, self.lo, self.hi, unit=self.unit, lo_open=self.lo_open, hi_open=self.hi_open)


# Every key a scene may hold. Material defaults are soda-lime glass: density 2500 kg/m^3,
# Young's modulus 63 GPa, Poisson's ratio 0.22 (typical handbook values, e.g. CRC Handbook /
# manufacturers' data for soda-lime glass beads).
SCHEMA: tuple[Key, ...] = (
    Key("scene", "name", str, "scene", "Short name, used in titles and file names."),
    Key("scene", "description", str, "", "One line saying what the scene is for."),
    Key("scene", "seed", int, 32452867, "Random seed of the packing; LIGGGHTS wants a prime above 10000, the nearest one is used.", lo=1, hi=2_000_000_000),

    Key("material", "density_kg_m3", float, 2500.0, "Grain density.", "kg/m^3", lo=0, lo_open=True, hi=1e5),
    Key("material", "youngs_modulus_pa", float, 63e9, "Grain Young's modulus (LIGGGHTS floor 5e6 Pa).", "Pa", lo=5e6, hi=1e13),
    Key("material", "poisson_ratio", float, 0.22, "Grain Poisson's ratio.", lo=0, hi=0.5, hi_open=True),
    Key("material", "restitution", float, 0.5, "Coefficient of restitution of every contact of the perturb and piston stages (1: no damping, the damping effect is off).", lo=0, hi=1, lo_open=True),

    Key("friction", "particle", float, REQUIRED, "Grain-grain Coulomb friction coefficient mu_p.", lo=0, hi=10),
    Key("friction", "tube_wall", float, REQUIRED, "Grain-tube wall friction coefficient mu_w.", lo=0, hi=10),
    Key("friction", "piston", float, 0.0, "Grain-piston friction coefficient.", lo=0, hi=10),
    Key("friction", "end_plate", float, 0.0, "Grain-end plate friction coefficient.", lo=0, hi=10),

    Key("physics", "gravity_in_piston_stage", bool, False, "Gravity (pour.gravity_m_s2, along -z) also during the piston stage."),
    Key("physics", "rolling_friction", float, 0.0, "Coefficient of rolling friction of the cdt model (0: no rolling resistance).", lo=0, hi=1),
    Key("physics", "cohesion_energy_density_j_m3", float, 0.0, "Cohesion energy density of the sjkr model (0: no cohesion).", "J/m^3", lo=0, hi=1e12),

    Key("tube", "section", str, "circle", "Shape of the tube's cross-section (a rectangle's walls are four planes).", choices=("circle", "rectangle")),
    Key("tube", "diameter_m", float, 0.0, "Inner diameter of a circular tube (required for a circle).", "m", lo=0, hi=10.0),
    Key("tube", "width_x_m", float, 0.0, "Inner width along x of a rectangular tube (required for a rectangle).", "m", lo=0, hi=10.0),
    Key("tube", "width_y_m", float, 0.0, "Inner width along y of a rectangular tube (0: a square, width_x_m).", "m", lo=0, hi=10.0),

    Key("bed", "particle_diameter_m", float, REQUIRED, "Grain diameter in the piston stage (after shrinking).", "m", lo=1e-7, hi=1.0),
    Key("bed", "length_m", float, REQUIRED, "Bed length at the target solid fraction (end plate to piston).", "m", lo=0, lo_open=True, hi=1e3),
    Key("bed", "size_ratio", float, 1.0, "Diameter of the large grains over that of the small ones (1: monodisperse; bed.particle_diameter_m is the large one).", lo=1.0, hi=10.0),
    Key("bed", "large_volume_fraction", float, 0.5, "Share of the solid volume in large grains when bed.size_ratio > 1.", lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    Key("bed", "solid_fraction", float, REQUIRED, "Target solid fraction phi0 of the bed after pour-and-shrink.", lo=0.05, hi=0.74, lo_open=True),

    Key("packing", "method", str, "pour", "How the bed is built: 'pour' (LIGGGHTS pour-shrink-perturb), 'deposition' (geometric sequential deposition in Python, then shrink and the LIGGGHTS perturbation), 'relaxation' (Menikoff & Kober overlap relaxation), 'lattice' (a regular lattice with random shrink, the ordered control case).", choices=("pour", "deposition", "relaxation", "lattice")),
    Key("packing", "lattice", str, "fcc", "Lattice of packing.method = 'lattice'.", choices=("fcc", "hcp", "sc")),

    Key("pour", "youngs_modulus_pa", float, 5e6, "Grain modulus while pouring (only the geometry of the poured bed is kept).", "Pa", lo=5e6, hi=1e13),
    Key("pour", "restitution", float, 0.3, "Restitution while pouring (strong damping settles the bed fast).", lo=0, hi=1, lo_open=True),
    Key("pour", "friction", float, 0.0, "Grain and wall friction while pouring (Borg & Vogler pour frictionless).", lo=0, hi=10),
    Key("pour", "gravity_m_s2", float, 9.81, "Gravity while pouring, along -z.", "m/s^2", lo=0, lo_open=True, hi=1e4),
    Key("pour", "rest_speed_m_s", float, 0.002, "The bed is at rest when the rms grain speed falls below this.", "m/s", lo=0, lo_open=True, hi=1e3),
    Key("pour", "processor_grid", str, "across", "How LIGGGHTS splits the pour's box over its MPI processes: 'across' the tube (processors * * 1: the poured bed ends in the lowest third of the box, where a split along the tube leaves all but one process idle), 'auto' (LIGGGHTS' own choice, along the box's longest side).", choices=("across", "auto")),
    Key("pour", "max_time_s", float, 2.0, "Give up pouring (error) after this much simulated time.", "s", lo=0, lo_open=True, hi=1e3),

    Key("perturb", "speed_m_s", float, 0.1, "Speed of the random velocity given to every grain after shrinking.", "m/s", lo=0, hi=1e4),
    Key("perturb", "mean_free_paths", float, 2.0, "Perturbation time in mean free paths travelled at that speed (Borg & Vogler: 2).", lo=0, hi=1e3),

    Key("preload", "stress_pa", float, 0.0, "Before the piston stage, press the bed with a frictionless piston between frictionless walls (the grains keep their friction) to this axial stress under a force servo, hold it there for preload.settle_s, and start the piston stage from the pressed bed, handed on in a restart file: Hill & Kapila's bed with a sound speed ahead (a bed at zero load has none). phi0 and the bed length of the run are then the pressed bed's (0: no preload; LIGGGHTS piston stage only).", "Pa", lo=0, hi=1e10),
    Key("preload", "speed_m_s", float, 0.5, "Largest piston speed of the preload (the servo slows it near the preload).", "m/s", lo=0, lo_open=True, hi=100),
    Key("preload", "settle_s", float, 5e-4, "Time the servo holds the pressed bed at the preload before the piston stage (it settles).", "s", lo=0, hi=10),
    Key("preload", "settle_damping_s", float, 0.0, "A viscous drag of this time constant on every grain through the preload stage, press and hold (fix viscous, gamma = m/tau for a grain of bed.particle_diameter_m), damps the standing wave the press leaves in the bed; it is removed before the piston stage (0: none, and the bed rings into the piston stage). Measured (bench/SOUND.md): 0.1 ms cuts the kinetic energy a 30 mm bed hands on fivefold, but leaves a 100 mm bed out of equilibrium after a 1 ms hold; no setting that hands a 100 mm bed on at rest has been found.", "s", lo=0, hi=10),

    Key("piston", "speed_m_s", float, REQUIRED, "Constant piston speed (into the bed, along -z).", "m/s", lo=0, lo_open=True, hi=1e4),
    Key("piston", "stroke_m", float, REQUIRED, "Piston travel during the piston stage (the most, with a target stress).", "m", lo=0, lo_open=True, hi=1e3),
    Key("piston", "target_stress_pa", float, 0.0, "Stop the piston stage once the piston stress exceeds this (0: run the whole stroke).", "Pa", lo=0, hi=1e12),
    Key("piston", "hold_frames", int, 0, "Once piston.target_stress_pa is reached, hold the piston still there and write this many frames more, one per frame interval, of the bed settling under it (0: no hold). Set output.fit_frames to it to fit the held frames.", lo=0, hi=100000),
    Key("piston", "unload", bool, False, "Once piston.target_stress_pa is reached (and any hold is over), move the piston back at piston.speed_m_s, writing frames as before, until its force falls below 1% of the target: the unloading branch of the compaction law (tubedem law)."),

    Key("numerics", "dt_fraction_rayleigh", float, 0.15, "Time step as a fraction of the Rayleigh time of the smallest grain (above 0.35 refused unless numerics.allow_unsafe_timestep).", lo=0, hi=2.0, lo_open=True),
    Key("numerics", "allow_unsafe_timestep", bool, False, "Run even with a step above 0.35 Rayleigh times or fewer than 10 steps per Hertz collision."),
    Key("numerics", "max_energy_residual", float, 0.02, "Stability limit: energy budget residual over the piston work.", lo=0, lo_open=True),
    Key("numerics", "max_momentum_residual", float, 0.02, "Stability limit: axial momentum residual over the piston impulse.", lo=0, lo_open=True),
    Key("numerics", "max_overlap_over_radius", float, 0.05, "Stability limit: largest contact overlap over the grain radius.", lo=0, lo_open=True),
    Key("numerics", "max_contact_step", float, 0.95, "Stability limit: the time step times the contact frequency of the stiffest loaded grain, dt max_i sqrt(sum_c k_c/m_i) (set from bench/INSTRUMENTS.md).", lo=0, lo_open=True),
    Key("numerics", "max_replay_error", float, 0.06, "Stability limit: relative difference of the piston force or the axial stress profile over one frame run at the step and at half of it (output.step_halving_replay; set from bench/INSTRUMENTS.md).", lo=0, lo_open=True),
    Key("numerics", "engine", str, "liggghts", "Engine of the piston stage: 'liggghts' (LIGGGHTS-PUBLIC 3.8) or 'lammps' (the lammps wheel, GRANULAR: the cross-check engine; circular tubes, no restarts, replay, VTK or preload; cohesion and rolling resistance by LAMMPS' nearest models, docs/theory.md 2.7). The packing stages run as for 'liggghts'.", choices=("liggghts", "lammps")),
    Key("numerics", "processes", int, 0, "MPI processes for LIGGGHTS (0: 2 for beds of 1500 grains or more, else 1, on any machine).", lo=0, hi=256),

    Key("output", "stress_profiles", bool, True, "Per-slice axial and radial stress and pressure (needs per-atom stress)."),
    Key("output", "wall_stress_profiles", bool, True, "Per-slice wall normal and shear stress (needs stored wall forces)."),
    Key("output", "velocity_profiles", bool, True, "Per-slice mean axial velocity (needs velocities in the dumps)."),
    Key("output", "friction_length_fit", bool, True, "Fit the Janssen decay length and compare with delta/(mu_w K) (needs both stress profiles)."),
    Key("output", "wave_tracking", bool, False, "Track the compaction front at half the quasi-steady pressure behind it (Borg & Vogler) and fit the wave speed Us (waves.csv; needs stress and velocity profiles)."),
    Key("output", "wall_heating", bool, False, "Frictional power per slice at the wall and the wall temperature it drives (Hill & Kapila section 5)."),
    Key("output", "vtk", bool, False, "VTK dumps of the grains (vtk/) at every frame."),
    Key("output", "stability_checks", bool, True, "Energy budget, momentum balance, containment, overlap and contact-step instruments (instruments.csv, summary.json stability)."),
    Key("output", "step_halving_replay", bool, False, "After the stroke, run one frame more from a restart file at the time step and at half of it and compare the piston force and axial stress profile (two LIGGGHTS runs, three frames of steps; needs output.stability_checks)."),
    Key("output", "restart_every_frames", int, 0, "Write a LIGGGHTS restart file every this many frames of the piston stage, for --resume (0: none).", lo=0, hi=100000),
    Key("output", "dump_format", str, "text", "Format of the piston stage's frames: 'text' (LAMMPS custom text, 17 digits a value) or 'binary' (LAMMPS binary dumps dump.<step>.bin, 8 bytes a value, read without a text parse; their column names in dumps/columns.txt). Both give the same analysis bit for bit.", choices=("text", "binary")),
    Key("output", "frames", int, 20, "Number of dumped frames of the piston stage (evenly spaced, plus the first).", lo=1, hi=100000),
    Key("output", "slice_width_m", float, 0.0, "Width of the averaging slices along z (0: one particle diameter).", "m", lo=0, analysis_only=True),
    Key("output", "fit_exclude_piston_m", float, 0.0, "Length next to the piston left out of the friction-length fit (0: two diameters).", "m", lo=0, analysis_only=True),
    Key("output", "fit_exclude_end_m", float, 0.0, "Length next to the end plate left out of the fit (0: two diameters).", "m", lo=0, analysis_only=True),
    Key("output", "fit_frames", int, 3, "Number of last frames whose profiles are averaged for the fit.", lo=1, hi=100000, analysis_only=True),

    Key("heating", "wall_effusivity_si", float, 8.05e3, "Heat penetration coefficient b_w = sqrt(k rho c) of the tube wall (AISI 304 steel: k 16.2 W/m/K, rho 8000 kg/m^3, c 500 J/kg/K).", "J/(m^2 K s^0.5)", lo=0, lo_open=True, hi=1e7),
    Key("heating", "melt_temperature_rise_k", float, 0.0, "Wall temperature rise to report the time to reach (0: not reported).", "K", lo=0, hi=1e5),
)

_BY_SECTION: dict[str, dict[str, Key]] = {}
for _k in SCHEMA:
    _BY_SECTION.setdefault(_k.section, {})[_k.name] = _k

ANALYSIS_ONLY_KEYS: tuple[str, ...] = tuple(k.path for k in SCHEMA if k.analysis_only)

# One frozen dataclass per TOML table, its fields the table's keys (types from the schema).
SECTION_TYPES: dict[str, type] = {
    section: make_dataclass(section.title().replace("_", ""), [(k.name, k.type) for k in keys.values()],
                            frozen=True, namespace={"__doc__": f"The [{section}] table of a validated scene."})
    for section, keys in _BY_SECTION.items()
}


@dataclass
class Scene:
    """A validated scene: ``scene["tube.diameter_m"]`` or ``scene.get("tube", "diameter_m")``."""

    values: dict[str, Any]
    source: str = ""
    text: str = field(default="", repr=False)
    distribution_table: dict | None = None

    def __getattr__(self, name: str):
        """``scene.<table>``: the frozen section object of that TOML table (``scene.bed.length_m``)."""
        if name in SECTION_TYPES:
            cls = SECTION_TYPES[name]
            return cls(**{k: self.values[f"{name}.{k}"] for k in _BY_SECTION[name]})
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")

    def size_distribution(self):
        """The grain-size distribution: the [distribution] table, else one or two sizes from [bed]."""
        from tubedem.packing.distributions import Discrete, Monodisperse, distribution_from_dict

        if self.distribution_table is not None:
            return distribution_from_dict(self.distribution_table, prefix="distribution")
        d, ratio = self.values["bed.particle_diameter_m"], self.values["bed.size_ratio"]
        if ratio == 1.0:
            return Monodisperse(d)
        f = self.values["bed.large_volume_fraction"]
        numbers = [f / d**3, (1 - f) / (d / ratio) ** 3]
        return Discrete((d, d / ratio), (numbers[0] / sum(numbers), numbers[1] / sum(numbers)))

    def __getitem__(self, path: str) -> Any:
        return self.values[path]

    def get(self, section: str, name: str) -> Any:
        return self.values[f"{section}.{name}"]

    # derived quantities used by several stages
    @property
    def particle_radius_m(self) -> float:
        return 0.5 * self.values["bed.particle_diameter_m"]

    @property
    def section(self):
        """The tube cross-section (geometry.CircularSection or RectangularSection)."""
        from tubedem.geometry import CircularSection, RectangularSection

        if self.values["tube.section"] == "rectangle":
            wx = self.values["tube.width_x_m"]
            return RectangularSection(wx, self.values["tube.width_y_m"] or wx)
        return CircularSection(self.values["tube.diameter_m"])

    def piston_step_s(self, radius_m: float | None = None) -> float:
        """The step of the perturb and piston stages: numerics.dt_fraction_rayleigh Rayleigh times of
        the smallest grain (``radius_m``: the built bed's; default the nominal small radius)."""
        from tubedem.timestep import rayleigh_time_s

        m = self.material
        r = self.small_radius_m if radius_m is None else radius_m
        return self.numerics.dt_fraction_rayleigh * rayleigh_time_s(r, m.density_kg_m3, m.youngs_modulus_pa,
                                                                    m.poisson_ratio)

    def pour_step_s(self, radius_m: float) -> float:
        """The pour's step: POUR_DT_FRACTION Rayleigh times of the soft pour material (``radius_m``: the
        smallest pour radius)."""
        from tubedem.timestep import rayleigh_time_s

        m = self.material
        return POUR_DT_FRACTION * rayleigh_time_s(radius_m, m.density_kg_m3, self.pour.youngs_modulus_pa,
                                                  m.poisson_ratio)

    @property
    def width_key(self) -> str:
        """The key that sets the tube's width: tube.diameter_m, or tube.width_x_m for a rectangle."""
        return "tube.width_x_m" if self.values["tube.section"] == "rectangle" else "tube.diameter_m"

    @property
    def small_radius_m(self) -> float:
        return self.particle_radius_m / self.values["bed.size_ratio"]

    @property
    def slice_width_m(self) -> float:
        w = self.values["output.slice_width_m"]
        return w if w > 0 else self.values["bed.particle_diameter_m"]

    def as_flat_dict(self) -> dict[str, Any]:
        return dict(self.values)


def _check_value(key: Key, value: Any) -> Any:
    if key.type is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if key.type is bool and not isinstance(value, bool) or \
       key.type is not bool and (isinstance(value, bool) or not isinstance(value, key.type)):
        raise SceneError(f"scene key {key.path} = {value!r}: must be {key.allowed()}")
    if key.type in (int, float):
        if isinstance(value, float) and not math.isfinite(value):
            raise SceneError(f"scene key {key.path} = {value!r}: must be {key.allowed()}")
        bad = ((key.lo is not None and (value < key.lo or (key.lo_open and value == key.lo)))
               or (key.hi is not None and (value > key.hi or (key.hi_open and value == key.hi))))
        if bad:
            raise SceneError(f"scene key {key.path} = {value!r}: must be {key.allowed()}")
    if key.choices and value not in key.choices:
        raise SceneError(f"scene key {key.path} = {value!r}: must be {key.allowed()}")
    return value


def _close_matches(name: str, options) -> str:
    import difflib
    m = difflib.get_close_matches(name, list(options), n=1)
    return f" (did you mean {m[0]!r}?)" if m else ""


def from_dict(data: dict, source: str = "", text: str = "") -> Scene:
    """Validate a parsed TOML document and fill in defaults."""
    values: dict[str, Any] = {}
    distribution = data.get("distribution")
    for section, body in data.items():
        if section == "distribution":
            continue
        if section not in _BY_SECTION:
            raise SceneError(f"scene section [{section}] is unknown{_close_matches(section, _BY_SECTION)}; "
                             f"allowed sections: {', '.join(_BY_SECTION)}")
        if not isinstance(body, dict):
            raise SceneError(f"scene key {section} must be a [{section}] table, not a value")
        for name, value in body.items():
            keys = _BY_SECTION[section]
            if name not in keys:
                raise SceneError(f"scene key {section}.{name} is unknown{_close_matches(name, keys)}; "
                                 f"allowed in [{section}]: {', '.join(keys)}")
            values[f"{section}.{name}"] = _check_value(keys[name], value)
    for key in SCHEMA:
        if key.path not in values:
            if key.default is REQUIRED:
                raise SceneError(f"scene key {key.path} is missing: it is required, {key.allowed()}")
            values[key.path] = key.default
    scene = Scene(values, source=source, text=text)
    if distribution is not None:
        scene.distribution_table = _check_distribution(distribution, scene)
    _check_consistency(scene)
    return scene


def _check_distribution(table, scene: Scene) -> dict:
    """The [distribution] table: a grain-size distribution for the Python packing generators."""
    from tubedem.packing.distributions import distribution_from_dict
    from tubedem.errors import PackingError

    if not isinstance(table, dict):
        raise SceneError("scene key distribution must be a [distribution] table, not a value")
    if scene["packing.method"] == "pour":
        raise SceneError("scene section [distribution] needs a Python packing generator; allowed with "
                         "packing.method = 'pour': bed.particle_diameter_m and bed.size_ratio")
    try:
        distribution_from_dict(table, prefix="distribution")
    except PackingError as exc:
        raise SceneError(str(exc)) from None
    return table


NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")
MAX_DESCRIPTION_CHARS = 300
MAX_GRAINS = 100_000_000            # per bed: beyond it neither LIGGGHTS' memory here nor the dumps hold
MAX_STEPS_PER_STAGE = 1_000_000_000  # LIGGGHTS counts steps of one run in a 32-bit integer


def _check_strings(s: Scene) -> None:
    """Scene text never becomes a command: names are slugs, descriptions one printable line."""
    name = s["scene.name"]
    if not NAME_PATTERN.fullmatch(name):
        raise SceneError(f"scene key scene.name = {name!r}: must be 1-64 letters, digits or _ . + - "
                         f"(starting with a letter or digit); it names files and run directories")
    d = s["scene.description"]
    if len(d) > MAX_DESCRIPTION_CHARS or not d.isprintable():
        raise SceneError(f"scene key scene.description: must be one line of at most {MAX_DESCRIPTION_CHARS} "
                         f"printable characters (no newline or control character)")


def grain_count_estimate(s: Scene) -> float:
    """Grains filling the bed at phi0, counted as if all had the small diameter (an upper bound)."""
    d = 2.0 * s.small_radius_m
    return s["bed.solid_fraction"] * s.section.area_m2 * s["bed.length_m"] / (math.pi / 6.0 * d**3)


def _check_derived(s: Scene) -> None:
    """The sizes that follow from the keys: grains, steps of each stage and the fit window."""
    n = grain_count_estimate(s)
    if n > MAX_GRAINS:
        raise SceneError(f"scene key bed.length_m = {s['bed.length_m']:g}: the bed holds about {n:.3g} grains; "
                         f"allowed: at most {MAX_GRAINS:.0e} (a shorter bed, a narrower tube or larger grains)")
    r = s.small_radius_m
    dt = s.piston_step_s()
    steps = {"piston.speed_m_s": s.piston.stroke_m / (s.piston.speed_m_s * dt)}
    if s.perturb.speed_m_s > 0:
        mfp = s.section.area_m2 * s.bed.length_m / (math.sqrt(2.0) * math.pi * (2 * r) ** 2 * max(n, 1.0))
        steps["perturb.speed_m_s"] = s.perturb.mean_free_paths * mfp / (s.perturb.speed_m_s * dt)
    if s.packing.method == "pour":
        dt_pour = s.pour_step_s(r)
        steps["pour.max_time_s"] = s.pour.max_time_s / dt_pour
    for key, count in steps.items():
        if not count <= MAX_STEPS_PER_STAGE:
            raise SceneError(f"scene key {key} = {s[key]:g}: the stage would take about {count:.3g} steps of "
                             f"{dt:.3g} s; allowed: at most {MAX_STEPS_PER_STAGE:.0e} steps per stage")
    if s.output.friction_length_fit:
        d = s.bed.particle_diameter_m
        ex_p = s.output.fit_exclude_piston_m or 2.0 * d
        ex_e = s.output.fit_exclude_end_m or 2.0 * d
        final = s.bed.length_m - s.piston.stroke_m
        if ex_p + ex_e + 2.0 * s.slice_width_m > final:
            raise SceneError(f"scene key output.fit_exclude_piston_m = {ex_p:g}: with output.fit_exclude_end_m = "
                             f"{ex_e:g} it leaves less than two slices of the {final:g} m bed left at the end of the "
                             f"stroke; allowed: exclusions that add up to less than {final - 2.0 * s.slice_width_m:g} m")


def _check_packing_target(s: Scene) -> None:
    """Targets no Python generator can reach, refused before anything runs (the reach in a narrow
    tube is lower still; the generator says so)."""
    from tubedem.packing.deposition import DEPOSITION_PHI_LIMIT
    from tubedem.packing.lattice import BULK_SOLID_FRACTION

    method, phi0 = s.packing.method, s.bed.solid_fraction
    if method == "lattice":
        if s.distribution_table is not None or s.bed.size_ratio != 1.0:
            raise SceneError("scene key packing.method = 'lattice': builds one grain size (randomly shrunk); "
                             "allowed: no [distribution] table and bed.size_ratio = 1")
        bulk = BULK_SOLID_FRACTION[s.packing.lattice]
        if phi0 > bulk:
            raise SceneError(f"scene key bed.solid_fraction = {phi0:g}: above the {s.packing.lattice} lattice's "
                             f"bulk solid fraction; allowed: <= {bulk:.4f}")
    if method == "deposition" and phi0 > DEPOSITION_PHI_LIMIT:
        raise SceneError(f"scene key bed.solid_fraction = {phi0:g}: a sequential deposition never packs denser; "
                         f"allowed: <= {DEPOSITION_PHI_LIMIT:g}")


def _check_consistency(s: Scene) -> None:
    _check_strings(s)
    d = s["bed.particle_diameter_m"]
    width_keys = ["tube.diameter_m"] if s["tube.section"] == "circle" else ["tube.width_x_m", "tube.width_y_m"]
    if s[width_keys[0]] == 0:
        raise SceneError(f"scene key {width_keys[0]} is missing: it is required for tube.section = "
                         f"{s['tube.section']!r}, a number in m > 0")
    for key in width_keys:
        if s[key] != 0 and s[key] < 2.0 * d:
            raise SceneError(f"scene key {key} = {s[key]:g}: must be at least two particle "
                             f"diameters (>= {2 * d:g} m for bed.particle_diameter_m = {d:g})")
    other = ["tube.width_x_m", "tube.width_y_m"] if s["tube.section"] == "circle" else ["tube.diameter_m"]
    for key in other:
        if s[key] != 0:
            raise SceneError(f"scene key {key} = {s[key]:g}: belongs to the other section; allowed with "
                             f"tube.section = {s['tube.section']!r}: {', '.join(width_keys)}")
    if s["tube.section"] == "rectangle" and s["output.wall_heating"]:
        raise SceneError("scene key output.wall_heating = true: implemented for circular tubes only; "
                         "allowed: tube.section = 'circle', or wall_heating = false")
    if s["bed.length_m"] < 2.0 * d:
        raise SceneError(f"scene key bed.length_m = {s['bed.length_m']:g}: must be at least two particle diameters (>= {2 * d:g} m)")
    if s["piston.stroke_m"] >= s["bed.length_m"]:
        raise SceneError(f"scene key piston.stroke_m = {s['piston.stroke_m']:g}: must be shorter than bed.length_m = {s['bed.length_m']:g}")
    _check_timestep(s)
    if s["output.wall_heating"] and s["friction.tube_wall"] == 0:
        raise SceneError("scene key output.wall_heating = true: needs wall friction, but friction.tube_wall = 0; "
                         "allowed: wall_heating = false, or friction.tube_wall > 0")
    if s["output.friction_length_fit"] and s["friction.tube_wall"] == 0:
        raise SceneError("scene key output.friction_length_fit = true: the friction length is infinite with "
                         "friction.tube_wall = 0; allowed: friction_length_fit = false, or friction.tube_wall > 0")
    if s["piston.hold_frames"] > 0 and s["piston.target_stress_pa"] == 0:
        raise SceneError(f"scene key piston.hold_frames = {s['piston.hold_frames']}: holds the piston at its target "
                         "load, but piston.target_stress_pa = 0; allowed: hold_frames = 0, or target_stress_pa > 0")
    if s["piston.hold_frames"] > 0 and s["output.restart_every_frames"] > 0:
        raise SceneError(f"scene key piston.hold_frames = {s['piston.hold_frames']}: a held stage cannot be resumed "
                         "from restart files; allowed: hold_frames = 0, or output.restart_every_frames = 0")
    for key in ("physics.rolling_friction", "physics.cohesion_energy_density_j_m3"):
        if s["preload.stress_pa"] > 0 and s[key] > 0:
            raise SceneError(f"scene key {key} = {s[key]:g}: the preload hands its bed to the piston stage in a restart "
                             f"file of a contact model without it; allowed: {key} = 0, or preload.stress_pa = 0")
    if s["piston.unload"]:
        if s["piston.target_stress_pa"] == 0:
            raise SceneError("scene key piston.unload = true: unloads from the target load, but piston.target_stress_pa = 0; "
                             "allowed: unload = false, or target_stress_pa > 0")
        for key in ("output.friction_length_fit", "output.wave_tracking", "output.step_halving_replay"):
            if s[key]:
                raise SceneError(f"scene key piston.unload = true: {key} measures a stroke into the bed, not one "
                                 f"back out of it; allowed: unload = false, or {key} = false")
        if s["output.restart_every_frames"] > 0:
            raise SceneError("scene key piston.unload = true: an unloading stage cannot be resumed from restart files; "
                             "allowed: unload = false, or output.restart_every_frames = 0")
    if s["output.slice_width_m"] > 0.5 * s["bed.length_m"]:
        raise SceneError(f"scene key output.slice_width_m = {s['output.slice_width_m']:g}: must be at most half of bed.length_m")
    _check_packing_target(s)
    _check_derived(s)


MAX_DT_FRACTION_RAYLEIGH = 0.35
MIN_STEPS_PER_HERTZ_COLLISION = 10.0


def timestep_fractions(s: Scene) -> dict[str, float]:
    """The piston-stage step of a scene against the Rayleigh time and the Hertz collision time."""
    from tubedem.timestep import step_fractions

    m = s.material
    return step_fractions(s.piston_step_s(), s.small_radius_m, m.density_kg_m3, m.youngs_modulus_pa, m.poisson_ratio,
                          max(s.piston.speed_m_s, s.perturb.speed_m_s))


def _check_timestep(s: Scene) -> None:
    if s["numerics.allow_unsafe_timestep"]:
        return
    f = timestep_fractions(s)
    if f["timestep_over_rayleigh"] > MAX_DT_FRACTION_RAYLEIGH:
        raise SceneError(f"scene key numerics.dt_fraction_rayleigh = {f['timestep_over_rayleigh']:g}: above the "
                         f"stable limit; allowed: <= {MAX_DT_FRACTION_RAYLEIGH} (or numerics.allow_unsafe_timestep = true)")
    if f["steps_per_hertz_collision"] < MIN_STEPS_PER_HERTZ_COLLISION:
        raise SceneError(f"scene key numerics.dt_fraction_rayleigh = {f['timestep_over_rayleigh']:g}: only "
                         f"{f['steps_per_hertz_collision']:.1f} steps per Hertz collision at {f['hertz_impact_speed_m_s']:g} m/s; "
                         f"allowed: >= {MIN_STEPS_PER_HERTZ_COLLISION:g} steps (a smaller fraction, or numerics.allow_unsafe_timestep = true)")


def load(path: str | Path) -> Scene:
    """Read and validate a scene file; every failure is a one-line :class:`SceneError`."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise SceneError(f"scene file {p}: not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"scene file {p}: cannot be read ({exc.__class__.__name__})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"scene file {p}: not valid TOML ({exc})") from None
    return from_dict(data, source=str(p), text=text)


def schema_markdown() -> str:
    """The schema as a markdown table (for the README)."""
    rows = ["| key | type | unit | default | allowed | meaning |", "|---|---|---|---|---|---|"]
    for k in SCHEMA:
        default = "required" if k.default is REQUIRED else repr(k.default)
        rows.append(f"| `{k.path}` | {k.type.__name__} | {k.unit} | {default} | {k.allowed()} | {k.doc} |")
    return "\n".join(rows)
