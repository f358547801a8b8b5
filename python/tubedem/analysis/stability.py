"""Instruments that tell a stable piston run from a quietly wrong one, frame by frame.

* Energy budget: piston work W (the exact sum over steps of F_piston u_p dt, from block averages
  that inputs/inc.budget takes every step) against the change of translational and rotational
  kinetic energy (LIGGGHTS computes ke, erotate/sphere) and of the Hertz elastic energy
  (8/15) E* sqrt(R*) delta^(5/2) of every grain-grain and grain-wall contact, from the
  double-precision dumps. LIGGGHTS-PUBLIC's dissipation keywords do nothing, and measuring the
  dissipation independently would need every contact's damping and slip power at every step, so the
  dissipated energy D = W - dKE - dU is the closing term. The residual is then what no dissipation
  can explain: energy created, either as a drop of D (dissipation is cumulative) or as D < 0. With
  no dissipative effect on (no damping, no friction), it is |D| itself. D also holds the energy of
  the Mindlin tangential springs, which no frame records, and a bed unloaded by a piston backing out
  (piston.unload) gives it back: there a drop of D is energy created only beyond what those springs
  can hold. A spring carries at most mu F_n at stiffness k_t = 8 G* a, so it stores at most
  (mu F_n)^2 / (2 k_t) = (5/24) mu^2 (E*/G*) of the Hertz energy (2/5) F_n delta of its contact; the
  allowance is that share of U at the frame where D peaked. A loading bed gets none: there a drop
  of D is suspect.
* Momentum: the change of the bed's axial momentum against the impulse of piston, end plate and
  tube wall (and gravity), relative to the piston impulse.
* Containment (count constant, no centre outside the tube, below the plate or above the piston,
  no NaN/Inf) and overlaps (maximum and 99th percentile over the radius), per frame.
* Contact step: the time step against the fastest loaded grain, dt max_i sqrt(sum_c k_c / m_i)
  (:mod:`tubedem.analysis.contact_step`). It measures how close the integrator is to its stability
  bound at the stiffness the load has built up, so it sees a step that is quietly too large in a
  dissipative run, where the closing-term energy residual cannot, and it rises frames before a
  run loses grains.

:class:`InstrumentAnalysis` is a :class:`~tubedem.analysis.base.FrameAnalysis` over the dump frames
of the piston stage, set up by a :class:`StabilitySetup`; its results are :class:`Instruments`.
"""
from __future__ import annotations

import csv
import io
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tubedem.analysis.base import FrameAnalysis, Results
from tubedem.analysis.contact_step import contact_step_numbers, frame_contacts
from tubedem.geometry import PistonMotion, Section
from tubedem.io.atomic import write_text_atomic
from tubedem.io.dumps import Frame
from tubedem.io.logs import Log

__all__ = ["HERTZ_ENERGY", "MAX_CONTACT_STEP", "GrainMaterial", "InstrumentAnalysis", "Instruments", "Limits",
           "StabilitySetup", "assess", "contact_overlaps", "effective_modulus_pa", "elastic_energy_j", "thermo_rows"]

HERTZ_ENERGY = 8.0 / 15.0     # U = 8/15 E* sqrt(R*) delta^5/2 for F = 4/3 E* sqrt(R* delta) delta


def effective_modulus_pa(youngs_modulus_pa: float, poisson_ratio: float) -> float:
    """E* of two bodies of the same material, as LIGGGHTS' Hertz model takes it."""
    return youngs_modulus_pa / (2.0 * (1.0 - poisson_ratio**2))


def contact_overlaps(frame: Frame, section: Section, piston_z_m: float):
    """(overlap, effective radius, smaller radius) of every grain-grain and grain-wall contact.

    Grain pairs are searched with the cutoff r_i + r_j by size classes (``near_pairs``), then the
    walls of the section, the end plate at z = 0 and the piston face at ``piston_z_m``
    (:func:`~tubedem.analysis.contact_step.frame_contacts`).
    """
    c = frame_contacts(frame, section, piston_z_m)
    return c.delta_m, c.r_eff_m, c.r_min_m


def elastic_energy_j(delta, r_eff, e_star_pa: float) -> float:
    return float(HERTZ_ENERGY * e_star_pa * np.sum(np.sqrt(r_eff) * delta**2.5))


# The largest contact step of a stable run, from measurement (bench/INSTRUMENTS.md, 5 packing seeds
# of each of four scenes): at most 0.85 in the runs at 0.35 Rayleigh times or below (a 20 m/s piston
# into glass at 63 GPa; 0.77 in the quasi-static beds), at least 1.06 in the runs at 0.5 whose stroke
# and wave speed were off by 20-40%; the limit lies between, about 10% from either.
MAX_CONTACT_STEP = 0.95


@dataclass(frozen=True)
class Limits:
    """Largest energy residual (over the piston work), momentum residual (over the piston impulse),
    contact overlap (over the radius) and contact step (dt max_i omega_i) of a stable run."""

    energy: float = 0.02
    momentum: float = 0.02
    overlap: float = 0.05
    contact_step: float = MAX_CONTACT_STEP


@dataclass(frozen=True)
class GrainMaterial:
    youngs_modulus_pa: float
    poisson_ratio: float
    density_kg_m3: float

    @property
    def e_star_pa(self) -> float:
        return effective_modulus_pa(self.youngs_modulus_pa, self.poisson_ratio)


@dataclass(frozen=True)
class StabilitySetup:
    """The piston stage as the instruments see it, besides its frames and its log.

    The piston face follows ``piston`` (:class:`~tubedem.geometry.PistonMotion`: from the top of the
    bed toward -z, held or backing out where it was); the log
    prints a thermo line (with block averages over ``thermo_every`` steps of ``piston.dt_s``) at every
    dumped frame. ``dissipative``: some effect that dissipates energy is on. ``n_initial``: the
    grain count every frame must have (default: that of the first frame).
    """

    section: Section
    piston: PistonMotion
    thermo_every: int
    material: GrainMaterial
    gravity_m_s2: float = 0.0
    dissipative: bool = True
    limits: Limits = Limits()
    n_initial: int | None = None
    friction_max: float = 0.0       # the largest friction coefficient of any contact (tangential springs)


class Instruments(Results):
    """Per-frame instrument readings (``rows``), the verdict (``stable``, ``violations``: instrument
    -> first frame that broke it) and the time they took (``cost_s``)."""

    COLUMNS = ("frame", "step", "time_s", "n_particles", "n_outside", "n_nonfinite",
               "max_overlap_over_radius", "p99_overlap_over_radius", "piston_work_j", "kinetic_energy_j",
               "rotational_energy_j", "elastic_energy_j", "gravity_energy_j", "dissipated_energy_j",
               "energy_residual", "momentum_change_n_s", "impulse_n_s", "momentum_residual", "contact_step")

    def write_csv(self, path: str | Path) -> Path:
        buf = io.StringIO(newline="")
        w = csv.writer(buf)
        w.writerow(self.COLUMNS)
        for row in self.rows:
            w.writerow([row[c] for c in self.COLUMNS])
        return write_text_atomic(path, buf.getvalue())

    def summary(self) -> dict:
        rows = self.rows

        def worst(key):
            vals = [r[key] for r in rows if r[key] is not None and np.isfinite(r[key])]
            return max(vals) if vals else None
        return {"stable": self.stable, "violations": self.violations,
                "energy_residual_max": worst("energy_residual"),
                "momentum_residual_max": worst("momentum_residual"),
                "max_overlap_over_radius": worst("max_overlap_over_radius"),
                "p99_overlap_over_radius": worst("p99_overlap_over_radius"),
                "particles_lost": int(rows[0]["n_particles"] - min(r["n_particles"] for r in rows)) if rows else 0,
                "particles_outside_max": int(worst("n_outside") or 0),
                "nonfinite_values_max": int(worst("n_nonfinite") or 0),
                "piston_work_j": rows[-1]["piston_work_j"] if rows else None,
                "dissipated_energy_j": rows[-1]["dissipated_energy_j"] if rows else None,
                "contact_step_max": worst("contact_step"),
                "cost_s": dict(self.get("cost_s", {}))}


def thermo_rows(log: Log, column: str):
    """(steps, values) of a thermo column over all runs, each step once: a staged run prints its
    first step again at the start of the next run; the first print (end of a run) is kept."""
    steps = log.column("Step")
    vals = log.column(column)
    _, first = np.unique(steps, return_index=True)
    return steps[first], vals[first]


def _cumulative(log: Log, column: str, every: int, dt: float) -> dict[int, float]:
    """step -> sum over steps up to it of the block-averaged quantity times dt."""
    steps, vals = thermo_rows(log, column)
    out, acc = {}, 0.0
    for s, v in zip(steps.tolist(), vals.tolist()):
        if s > 0:
            acc += v * every * dt
        out[int(s)] = acc
    return out


@dataclass
class _Reference:
    """The first frame's readings, from which every change is measured."""

    row: dict
    momentum_n_s: float
    impulse_n_s: float


class InstrumentAnalysis(FrameAnalysis):
    """Every instrument over the dump frames of a piston stage and its ``log``.

    ``_single_frame`` reads a frame into a row (frames past the last thermo line, which a crashed
    run may dump, are skipped); ``_conclude`` turns the rows into residuals and the verdict.
    """

    results_class = Instruments

    def __init__(self, setup: StabilitySetup, log: Log):
        super().__init__()
        self.setup = setup
        self.log = log

    def _prepare(self):
        st, log = self.setup, self.log
        every, dt = st.thermo_every, st.piston.dt_s
        self._work = _cumulative(log, "W_blk", every, dt)
        piston_impulse = _cumulative(log, "Fp_blk", every, dt)
        self._impulse = {k: -a for k, a in piston_impulse.items()}
        for col in ("Fe_blk", "Ft_blk"):
            for k, a in _cumulative(log, col, every, dt).items():
                self._impulse[k] += a
        self._piston_impulse = max(abs(v) for v in piston_impulse.values()) or 1e-300
        steps, self._ke = thermo_rows(log, "E_kin")
        self._erot, self._pz = thermo_rows(log, "E_rot")[1], thermo_rows(log, "P_z")[1]
        self._thermo = {int(s): k for k, s in enumerate(steps.tolist())}
        self._e_star = st.material.e_star_pa
        self._ref: _Reference | None = None
        self._d_max = -math.inf
        self._u_at_d_max = 0.0              # the elastic energy at the frame where D peaked
        self._drops: list[float] = []       # per row: how far D has fallen below its running maximum
        self.results.rows = []
        # s of Python: every per-frame instrument together, and the contact step's part of it
        self.results.cost_s = {"frame_instruments": 0.0, "contact_step": 0.0}

    def _single_frame(self, frame: Frame):
        step = int(frame.timestep)
        i = self._thermo.get(step)
        if i is None:
            return
        st, rows = self.setup, self.results.rows
        t0 = time.perf_counter()
        t = step * st.piston.dt_s
        zp = float(st.piston.face_z_m(step))
        x, y, z, r = frame["x"], frame["y"], frame["z"], frame["radius"]
        nonfinite = int(sum(int((~np.isfinite(a)).sum()) for a in frame.columns.values()))
        with np.errstate(invalid="ignore"):
            outside = int(np.sum(~(st.section.contains(x, y) & (z >= 0.0) & (z <= zp))))
        contacts = frame_contacts(frame, st.section, zp)
        delta, r_eff, r_min = contacts.delta_m, contacts.r_eff_m, contacts.r_min_m
        t1 = time.perf_counter()
        steps = contact_step_numbers(contacts, self._e_star, st.material.density_kg_m3, st.piston.dt_s)
        contact_step = float(steps.max()) if len(steps) else 0.0
        self.results.cost_s["contact_step"] += time.perf_counter() - t1
        ov = delta / r_min if len(delta) else np.zeros(1)
        mass = st.material.density_kg_m3 * 4.0 / 3.0 * math.pi * r**3
        u_el = elastic_energy_j(delta, r_eff, self._e_star)
        u_g = float(np.nansum(mass * st.gravity_m_s2 * z))
        row = {"frame": len(rows), "step": step, "time_s": t, "n_particles": frame.n_atoms, "n_outside": outside,
               "n_nonfinite": nonfinite, "max_overlap_over_radius": float(ov.max()),
               "p99_overlap_over_radius": float(np.percentile(ov, 99)), "elastic_energy_j": u_el,
               "gravity_energy_j": u_g, "piston_work_j": self._work[step],
               "kinetic_energy_j": float(self._ke[i]), "rotational_energy_j": float(self._erot[i]),
               "contact_step": contact_step}
        if self._ref is None:
            self._ref = _Reference(dict(row), float(self._pz[i]), self._impulse[step])
        ref = self._ref.row
        dE = (row["kinetic_energy_j"] - ref["kinetic_energy_j"]) + (row["rotational_energy_j"] - ref["rotational_energy_j"]) \
            + (u_el - ref["elastic_energy_j"]) + (u_g - ref["gravity_energy_j"])
        dissipated = row["piston_work_j"] - ref["piston_work_j"] - dE
        row["dissipated_energy_j"] = dissipated
        row["momentum_change_n_s"] = float(self._pz[i]) - self._ref.momentum_n_s
        gravity_impulse = -float(np.nansum(mass)) * st.gravity_m_s2 * (t - ref["time_s"])
        row["impulse_n_s"] = self._impulse[step] - self._ref.impulse_n_s + gravity_impulse
        rows.append(row)
        if dissipated >= self._d_max:
            self._d_max, self._u_at_d_max = dissipated, u_el
        backing = st.piston.backing(step)
        allowed = tangential_share(st.friction_max, st.material.poisson_ratio) * self._u_at_d_max if backing else 0.0
        self._drops.append(max(self._d_max - dissipated - allowed, 0.0))
        self.results.cost_s["frame_instruments"] += time.perf_counter() - t0

    def _conclude(self):
        st, inst = self.setup, self.results
        rows, limits = inst.rows, st.limits
        w_final = max(abs(rows[-1]["piston_work_j"] - self._ref.row["piston_work_j"]), 1e-300) if rows else 1.0
        n0 = st.n_initial if st.n_initial is not None else (rows[0]["n_particles"] if rows else 0)
        inst.violations = {}
        for row, drop in zip(rows, self._drops):
            if st.dissipative:
                row["energy_residual"] = max(drop, -row["dissipated_energy_j"], 0.0) / w_final
            else:
                row["energy_residual"] = abs(row["dissipated_energy_j"]) / w_final
            row["momentum_residual"] = abs(row["momentum_change_n_s"] - row["impulse_n_s"]) / self._piston_impulse
            checks = {"energy": row["energy_residual"] > limits.energy,
                      "momentum": row["momentum_residual"] > limits.momentum,
                      "overlap": row["max_overlap_over_radius"] > limits.overlap,
                      "containment": row["n_outside"] > 0 or row["n_particles"] != n0,
                      "finite": row["n_nonfinite"] > 0,
                      "contact_step": row["contact_step"] > limits.contact_step}
            for name, bad in checks.items():
                if bad and name not in inst.violations:
                    inst.violations[name] = {"frame": row["frame"], "step": row["step"], "time_s": row["time_s"]}
        inst.stable = not inst.violations


def tangential_share(mu: float, poisson_ratio: float) -> float:
    """The most the Mindlin tangential springs can store, as a share of the contacts' Hertz energy:
    (5/24) mu^2 E*/G*, with E*/G* = 2 (2 - nu)/(1 - nu) for grains of one material."""
    return 5.0 / 24.0 * mu**2 * 2.0 * (2.0 - poisson_ratio) / (1.0 - poisson_ratio)


def assess(frames, log: Log, setup: StabilitySetup) -> Instruments:
    """Run every instrument over the frames of a piston stage and its log."""
    return InstrumentAnalysis(setup, log).run(frames).results
