"""The knobs of the accuracy-cost study: for each numerical setting (time step, stiffness softening,
section resolution, bed length, frames, slice width, packing seed) what it sets, its value in the
base scene, the values it may take, its default sweep, which end is the most refined, and how a
value edits the scene's TOML dictionary. A knob writes the user's scene key by its dotted path, so
every value then goes through the scene schema; its bounds add what the schema cannot know (the
floor LIGGGHTS puts under Young's modulus). Also here: :class:`StudyInputError` and the parsing of
``--values``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from tubedem.errors import UserInputError
from tubedem.scenetext import SEED_STEP, set_key

LIGGGHTS_MODULUS_FLOOR_PA = 5e6


class StudyInputError(UserInputError):
    """Bad input for one option; the message is one line naming the option and what is allowed."""


@dataclass(frozen=True)
class Knob:
    """One knob: how a value edits the scene dictionary, its reference and allowed range."""

    name: str
    doc: str
    setting: str                                     # what a value sets, for tables
    reference: Callable                              # base Scene -> value of the base scene
    apply: Callable                                  # (raw dict, base Scene, value) -> None
    bounds: Callable                                 # base Scene -> (lo, lo_open, hi)
    defaults: Callable                               # base Scene -> default values
    refined: str = "min"                             # which end is most refined: "min", "max", "" (none)
    integer: bool = False

    def allowed(self, base) -> str:
        lo, lo_open, hi = self.bounds(base)
        kind = "integers" if self.integer else "numbers"
        return f"{kind} {'>' if lo_open else '>='} {lo:g} and <= {hi:g}"

    def check(self, base, value: float) -> None:
        lo, lo_open, hi = self.bounds(base)
        if value < lo or (lo_open and value == lo) or value > hi:
            raise StudyInputError(f"--values {value:g} for --knob {self.name}: must be {self.allowed(base)}"
                                  + self._why_floor(base, value))

    def _why_floor(self, base, value) -> str:
        if self.name == "stiffness" and value < self.bounds(base)[0]:
            e = value * base.material.youngs_modulus_pa
            return (f" (gives material.youngs_modulus_pa = {e:.3g} Pa, below LIGGGHTS' floor "
                    f"{LIGGGHTS_MODULUS_FLOOR_PA:g} Pa)")
        return ""


def _with_reference(values, base, knob_ref) -> list[float]:
    return sorted(set(values) | {knob_ref(base)})


def _apply_bed_length(d, base, value):
    diam = base.bed.particle_diameter_m
    ratio = value / (base.bed.length_m / diam)
    set_key(d, "bed.length_m", value * diam)
    # the stroke (a cap when the scene has a target stress) keeps the same strain of the bed
    set_key(d, "piston.stroke_m", base.piston.stroke_m * ratio)


def _section_ref(b):
    return round(b[b.width_key] / b.bed.particle_diameter_m, 9)


def _apply_section(d, base, value):
    key = base.width_key
    set_key(d, key, float(value) * base.bed.particle_diameter_m)
    if key == "tube.width_x_m" and base.tube.width_y_m:     # a rectangle keeps its aspect ratio
        set_key(d, "tube.width_y_m", base.tube.width_y_m * float(value) / _section_ref(base))


def _length_ref(b):
    return round(b.bed.length_m / b.bed.particle_diameter_m, 9)


def _slices_ref(b):
    return round(b.slice_width_m / b.bed.particle_diameter_m, 9)


def _dt_ref(b):
    return b.numerics.dt_fraction_rayleigh


def _modulus_pa(b):
    return b.material.youngs_modulus_pa


KNOBS: dict[str, Knob] = {k.name: k for k in (
    Knob("dt_fraction", "time step as a fraction of the Rayleigh time", "numerics.dt_fraction_rayleigh",
         _dt_ref,
         lambda d, b, v: set_key(d, "numerics.dt_fraction_rayleigh", float(v)),
         lambda b: (0.0, True, 2.0 if b.numerics.allow_unsafe_timestep else 0.35),
         lambda b: _with_reference([0.02, 0.05, 0.1, 0.25, 0.35], b, _dt_ref), refined="min"),
    Knob("stiffness", "Young's modulus over the base scene's (the time step follows it)",
         "material.youngs_modulus_pa = factor x base",
         lambda b: 1.0,
         lambda d, b, v: set_key(d, "material.youngs_modulus_pa", float(v) * _modulus_pa(b)),
         lambda b: (LIGGGHTS_MODULUS_FLOOR_PA / _modulus_pa(b), False, 1e3),
         lambda b: [v for v in (0.01, 0.1, 0.3, 1.0, 3.0, 10.0)
                    if v * _modulus_pa(b) >= LIGGGHTS_MODULUS_FLOOR_PA], refined="max"),
    Knob("section", "tube diameter (a rectangle's width along x) over particle diameter",
         "tube.diameter_m = value x d", _section_ref, _apply_section,
         lambda b: (0.0, True, 100.0),
         lambda b: _with_reference([4.0, 6.0, 16.0], b, _section_ref), refined="max"),
    Knob("bed_length", "bed length in particle diameters (the stroke scales with it)",
         "bed.length_m = value x d",
         _length_ref, _apply_bed_length,
         lambda b: (0.0, True, 1000.0),
         lambda b: _with_reference([20.0, 60.0], b, _length_ref), refined="max"),
    Knob("frames", "dumped frames of the piston stage", "output.frames",
         lambda b: b.output.frames,
         lambda d, b, v: set_key(d, "output.frames", int(v)),
         lambda b: (1, False, 100000),
         lambda b: _with_reference([10, 80], b, lambda s: s.output.frames), refined="max", integer=True),
    Knob("slices", "slice width in particle diameters", "output.slice_width_m = value x d",
         _slices_ref,
         lambda d, b, v: set_key(d, "output.slice_width_m", float(v) * b.bed.particle_diameter_m),
         lambda b: (0.0, True, 0.5 * b.bed.length_m / b.bed.particle_diameter_m),
         lambda b: _with_reference([0.5, 2.0], b, _slices_ref), refined="min"),
    Knob("seed", "packing realisation (scene.seed)", "scene.seed",
         lambda b: b.scene.seed,
         lambda d, b, v: set_key(d, "scene.seed", int(v)),
         lambda b: (1, False, 2**31 - 1),
         lambda b: [b.scene.seed + SEED_STEP * k for k in range(4)], refined="", integer=True),
)}


def unknown_knob(name: str) -> StudyInputError:
    """The error of a ``--knob`` that is not one of :data:`KNOBS` (nor ``all``)."""
    return StudyInputError(f"--knob {name}: unknown; allowed: {', '.join(KNOBS)}, all")


def parse_values(knob: Knob, text: str) -> list[float]:
    """The distinct values of a ``--values`` list for ``knob``, sorted; raises StudyInputError."""
    items = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not t for t in items):
        raise StudyInputError(f"--values {text!r} for --knob {knob.name}: must be a comma-separated list of "
                              f"numbers, e.g. --values 0.05,0.1,0.2")
    out = []
    for t in items:
        try:
            v = float(t)
        except ValueError:
            raise StudyInputError(f"--values {t!r} for --knob {knob.name}: not a number; allowed: a "
                                  f"comma-separated list of numbers, e.g. --values 0.05,0.1,0.2") from None
        if not math.isfinite(v):
            raise StudyInputError(f"--values {t!r} for --knob {knob.name}: must be a finite number")
        if knob.integer:
            if v != int(v):
                raise StudyInputError(f"--values {t!r} for --knob {knob.name}: must be an integer")
            v = int(v)
        out.append(v)
    return sorted(set(out))
