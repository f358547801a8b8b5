"""Which LIGGGHTS commands each physical effect needs: the one table of tubedem.

A scene declares the physics of one experiment; every effect below is off unless a scene key or a
stage calls for it, and then adds exactly its commands to the rendered input of that stage: an
include file of inputs/, a contact sub-model on ``pair_style gran`` and the walls, keywords of the
wall fixes, dump columns and thermo columns. Each effect lists the stages and the scene keys that
turn it on (:class:`When`); the keys are dotted paths of ``tubedem.scene.SCHEMA``, the table's
content, checked when this module is imported. ``active_effects`` says, for a scene and a stage,
which effects are on and why; render.py turns that into the input script.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from tubedem.scene import SCHEMA, Scene

STAGES = ("pour", "perturb", "preload", "piston")


def _positive(v) -> bool:
    return v > 0


def _below_one(v) -> bool:
    return v < 1.0


@dataclass(frozen=True)
class When:
    """An effect is on in ``stage`` when the scene key ``key`` (a dotted path of the schema) passes
    ``test``; with no key it is always on in that stage, and ``note`` is the reason."""

    stage: str
    key: str | None = None
    test: Callable[[Any], bool] = bool
    note: str = ""                    # why the key turns the effect on (or, with no key, the reason)

    def reason(self, scene: Scene, stage: str) -> str | None:
        if stage != self.stage:
            return None
        if self.key is None:
            return self.note
        value = scene[self.key]       # the table names keys by path: the one place that reads them so
        if not self.test(value):
            return None
        text = ("true" if value else "false") if isinstance(value, bool) else repr(value)
        return f"{self.key} = {text}" + (f" ({self.note})" if self.note else "")


@dataclass(frozen=True)
class Effect:
    name: str
    doc: str
    when: tuple[When, ...]                     # the stages and scene keys that turn it on
    include: str | None = None                 # inputs/inc.<name> holding its commands
    pair_model: str = ""                       # appended to pair_style gran (and the walls)
    wall_keywords: dict[str, str] = field(default_factory=dict)  # wall fix ID -> keywords
    dump_columns: tuple[str, ...] = ()
    thermo: tuple[str, ...] = ()               # (variable name = expression) for thermo output
    profile_columns: tuple[str, ...] = ()      # profiles.csv columns it feeds

    def why(self, scene: Scene, stage: str) -> str | None:
        """Every reason it is on in ``stage``, joined; None when it is off."""
        on = [r for r in (w.reason(scene, stage) for w in self.when) if r]
        return "; ".join(on) if on else None


def _friction(key: str) -> tuple[When, ...]:
    """A contact's friction: the pour's for every contact while pouring, its own in the piston stage."""
    return When("pour", "pour.friction", _positive), When("piston", key, _positive)


def _piston(key: str, test: Callable[[Any], bool] = bool, note: str = "") -> When:
    return When("piston", key, test, note)


EFFECTS: tuple[Effect, ...] = (
    Effect("gravity", "gravity along -z",
           (When("pour", note="stage pour needs it"), _piston("physics.gravity_in_piston_stage")),
           include="inc.gravity"),
    Effect("grain_friction", "tangential history between grains (Coulomb friction mu_p)",
           (*_friction("friction.particle"), When("preload", "friction.particle", _positive))),
    Effect("tube_wall_friction", "tangential history on the tube wall (mu_w)", _friction("friction.tube_wall")),
    Effect("piston_friction", "tangential history on the piston", (_piston("friction.piston", _positive),)),
    Effect("end_plate_friction", "tangential history on the end plate", _friction("friction.end_plate")),
    Effect("rolling_resistance", "constant directional torque rolling friction (cdt)",
           (_piston("physics.rolling_friction", _positive),), include="inc.rolling", pair_model="rolling_friction cdt"),
    Effect("cohesion", "simplified JKR cohesion (sjkr)",
           (_piston("physics.cohesion_energy_density_j_m3", _positive),), include="inc.cohesion",
           pair_model="cohesion sjkr"),
    Effect("damping", "viscous normal and tangential damping from the restitution coefficient",
           (When("pour", note="stage pour settles the bed with it"), When("perturb", "material.restitution", _below_one),
            When("preload", "material.restitution", _below_one), _piston("material.restitution", _below_one))),
    Effect("per_atom_stress", "per-atom contact virial (compute stress/atom virial) for the slice stresses",
           (_piston("output.stress_profiles"),
            _piston("output.friction_length_fit", note="the fit needs the axial stress"),
            _piston("output.wave_tracking", note="the front is tracked on the pressure")),
           include="inc.stress", dump_columns=("mass", *(f"c_virial[{i}]" for i in range(1, 7))),
           profile_columns=("sigma_zz_pa", "sigma_rr_pa", "pressure_pa")),
    Effect("wall_forces", "stored wall forces on the tube and the end plate (store_force yes)",
           (_piston("output.wall_stress_profiles"),
            _piston("output.friction_length_fit", note="the fit needs the wall normal stress for K"),
            _piston("output.wall_heating", note="the frictional power needs the wall forces"),
            _piston("output.stability_checks", note="the momentum balance needs the wall forces")),
           include="inc.wallforces", wall_keywords={"tube": "store_force yes", "bottom": "store_force yes"},
           dump_columns=("f_force_tube[1]", "f_force_tube[2]", "f_force_tube[3]"),
           thermo=("F_end", "F_tube"), profile_columns=("wall_normal_pa", "wall_shear_pa")),
    Effect("velocities", "grain velocities in the dumps",
           (_piston("output.velocity_profiles"),
            _piston("output.stress_profiles", note="the kinetic part of the stress, about the slice mean flow"),
            _piston("output.friction_length_fit", note="the kinetic part of the stress, about the slice mean flow"),
            _piston("output.wall_heating", note="the frictional power needs the slip velocity"),
            _piston("output.wave_tracking", note="the particle velocity behind the front")),
           dump_columns=("vx", "vy", "vz"), profile_columns=("vz_m_s",)),
    Effect("wall_heating", "frictional power at the tube wall per grain (Hill & Kapila section 5)",
           (_piston("output.wall_heating"),), include="inc.heating", dump_columns=("v_wall_power",),
           thermo=("P_wall",), profile_columns=("wall_heat_flux_w_m2",)),
    Effect("stability_instruments", "energy and momentum budget every step, time-step check (check/timestep/gran)",
           (_piston("output.stability_checks"),), include="inc.budget",
           thermo=("E_kin", "E_rot", "P_z", "W_blk", "Fp_blk", "Fe_blk", "Ft_blk", "dt_R", "dt_H")),
    Effect("restart_files", "LIGGGHTS restart files of the piston stage: to resume a killed run, and the state "
           "the step-halving replay starts from",
           (_piston("output.restart_every_frames", _positive),
            _piston("output.step_halving_replay", note="the replay starts from a restart file of the stroke's end")),
           include="inc.restart"),
    Effect("vtk", "VTK dumps of the grains for ParaView", (_piston("output.vtk"),), include="inc.vtk"),
)


def _check_table() -> None:
    """Every stage and scene key the table names exists: a typo here must fail at import, not turn
    an effect silently off."""
    paths = {k.path for k in SCHEMA}
    for e in EFFECTS:
        for w in e.when:
            if w.stage not in STAGES or (w.key is not None and w.key not in paths):
                raise ImportError(f"effect {e.name}: names stage {w.stage!r} and scene key {w.key!r}; "
                                  f"allowed: stages {', '.join(STAGES)} and the keys of tubedem.scene.SCHEMA")


_check_table()

BY_NAME = {e.name: e for e in EFFECTS}


def active_effects(scene: Scene, stage: str) -> dict[str, str]:
    """Effect name -> the reason it is on, for the effects a stage of a scene needs."""
    if stage not in STAGES:
        raise ValueError(f"stage {stage!r}: must be one of {', '.join(STAGES)}")
    return {e.name: why for e in EFFECTS if (why := e.why(scene, stage))}
