"""The stress a bin of grains carries: the contact (virial) part plus the kinetic part about the bin's own mean flow.

The stress of a granular continuum is the contact virial plus the momentum flux of the velocity
fluctuations, sum_i m_i (v_i - u)(v_i - u) / V, with u the bin's mass-weighted mean velocity (the
column averages of Borg & Vogler, "Mesoscale calculations of the dynamic behavior of a granular
ceramic", Int. J. Solids Struct. 2008, section 3.2). The mean flow's own flux rho u u is momentum
carried, not a stress: the jump conditions put it on the other side, sigma1 - sigma0 = rho0 Us up
(Menikoff & Kober, "Compaction waves in granular HMX", LA-13546-MS 1999, section 3). LIGGGHTS'
``compute stress/atom`` with its default keywords, and LAMMPS' with ``ke``, sum m v v with each
grain's full velocity, so a slice moving at u reads rho u^2 that no contact holds (up/Us of the
stress behind a shock). tubedem therefore dumps the engine's virial part alone (``stress/atom
virial``, columns ``c_virial[1..6]``) and forms the kinetic part here from the dumped velocities,
about the mean of the bin it averages over (a slice, a cell of the section). Run directories
written before this hold ``c_stress[1..6]`` with the full m v v; for them the bin's mean-flow flux
M u u is subtracted, which gives the same stress (sum m v v - M u u = sum m (v - u)(v - u)). SI units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["VIRIAL", "FULL", "COMPONENTS", "BinnedStress", "binned_stress", "stress_prefix", "grain_contact_stress",
           "DEFINITIONS"]

VIRIAL = "c_virial"          # stress/atom virial: the contact part alone (N m, negative in compression)
FULL = "c_stress"            # stress/atom with its default keywords: virial + m v v with the full velocity
COMPONENTS = ("xx", "yy", "zz", "xy", "xz", "yz")
_AXES = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))

# what the stress of an analysis is, by what the frames hold (summary.json's ``stress_definition``)
DEFINITIONS = {
    "relative": "contact virial + kinetic part about the bin's mass-weighted mean velocity (mean flow removed)",
    "contact": "contact virial only (no velocities in the frames, so no kinetic part)",
    "full": "contact virial + m v v with the full velocity (mean flow included: no velocities to remove it)",
}


def stress_prefix(frame) -> str | None:
    """The per-atom stress columns a frame holds: :data:`VIRIAL`, else :data:`FULL` (an older run), else None."""
    for prefix in (VIRIAL, FULL):
        if f"{prefix}[1]" in frame:
            return prefix
    return None


def _masses(frame, density_kg_m3: float | None) -> np.ndarray:
    if "mass" in frame:
        return np.asarray(frame["mass"], float)
    if density_kg_m3 is None:
        raise ValueError("the grains' masses: the frame has no mass column and no density was given")
    return density_kg_m3 * 4.0 / 3.0 * math.pi * np.asarray(frame["radius"], float) ** 3


@dataclass(frozen=True)
class BinnedStress:
    """Per entry k (grain ``grains[k]`` in bin ``bins[k]``, share ``weights[k]`` of it) the compressive-positive
    stress times volume (N m), (n_entries, 6) in :data:`COMPONENTS` order: ``entries`` = ``contact`` + ``kinetic``.
    Per bin: ``mass_kg``, ``mean_velocity_m_s`` (n_bins, 3; NaN in empty bins) and ``mean_flow`` = M u u (n_bins, 6,
    N m), the mean flow's momentum flux times volume that the stress leaves out. ``definition`` is a key of
    :data:`DEFINITIONS`."""

    entries: np.ndarray
    contact: np.ndarray
    kinetic: np.ndarray
    mass_kg: np.ndarray
    mean_velocity_m_s: np.ndarray
    mean_flow: np.ndarray
    definition: str


def binned_stress(frame, grains, bins, weights, n_bins: int, density_kg_m3: float | None = None,
                  prefix: str | None = None) -> BinnedStress:
    """The stress of ``frame``'s grains binned by the entries (grains, bins, weights), each bin's kinetic part
    about its own mass-weighted mean velocity. ``prefix`` defaults to what the frame holds
    (:func:`stress_prefix`); masses are the frame's ``mass`` column, else ``density_kg_m3`` times the
    grain volume. Raises ValueError when the frame has no per-atom stress."""
    prefix = prefix or stress_prefix(frame)
    if prefix is None or f"{prefix}[1]" not in frame:
        raise ValueError(f"frame at step {frame.timestep} has no per-atom stress columns "
                         f"({VIRIAL}[1..6] or {FULL}[1..6])")
    i = np.asarray(grains, np.int64)
    b = np.asarray(bins, np.int64)
    w = np.asarray(weights, float)
    contact = -w[:, None] * np.stack([np.asarray(frame[f"{prefix}[{k}]"], float)[i] for k in range(1, 7)], axis=1)
    n = i.size
    zero6 = np.zeros((n_bins, 6))
    if not all(c in frame for c in ("vx", "vy", "vz")):
        definition = "contact" if prefix == VIRIAL else "full"
        nan3 = np.full((n_bins, 3), np.nan)
        return BinnedStress(contact, contact, np.zeros((n, 6)), np.zeros(n_bins), nan3, zero6, definition)
    m_e = w * _masses(frame, density_kg_m3)[i]
    v = np.stack([np.asarray(frame[c], float)[i] for c in ("vx", "vy", "vz")], axis=1)
    mass = np.bincount(b, m_e, minlength=n_bins)
    momentum = np.stack([np.bincount(b, m_e * v[:, a], minlength=n_bins) for a in range(3)], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(mass[:, None] > 0, momentum / mass[:, None], np.nan)
    u0 = np.nan_to_num(u)          # empty bins have no entries
    dv = v - u0[b]
    kinetic = np.stack([m_e * dv[:, a] * dv[:, c] for a, c in _AXES], axis=1)
    if prefix == FULL:             # the engine's m v v with the full velocity is in -S: take it out of the contact part
        contact = contact - np.stack([m_e * v[:, a] * v[:, c] for a, c in _AXES], axis=1)
    mean_flow = np.stack([mass * u0[:, a] * u0[:, c] for a, c in _AXES], axis=1)
    return BinnedStress(contact + kinetic, contact, kinetic, mass, u, mean_flow, "relative")


def grain_contact_stress(frame, component: int = 3, density_kg_m3: float | None = None) -> np.ndarray:
    """Each grain's own contact stress times volume, compressive positive (N m), component 1..6 of
    :data:`COMPONENTS`: the virial columns, or an older run's full stress less the grain's m v v."""
    prefix = stress_prefix(frame)
    if prefix is None:
        raise ValueError(f"frame at step {frame.timestep} has no per-atom stress columns")
    s = -np.asarray(frame[f"{prefix}[{component}]"], float)
    if prefix == FULL and all(c in frame for c in ("vx", "vy", "vz")):
        a, c = _AXES[component - 1]
        va, vc = (np.asarray(frame[("vx", "vy", "vz")[k]], float) for k in (a, c))
        s = s - _masses(frame, density_kg_m3) * va * vc
    return s
