"""The contacts of a frame and the contact step number: the time step against the stiffest loaded grain.

Every grain-grain and grain-wall contact of a dump frame (:func:`frame_contacts`) with its overlap
delta_c and effective radius R*; a Hertz contact's stiffness is dF/d(delta) = 2 E* sqrt(R* delta_c)
(docs/theory.md, section 2.6), so a grain of mass m_i held by its contacts oscillates at
omega_i = sqrt(sum_c k_c / m_i). The contact step number of a frame is S = dt max_i omega_i. The
velocity-Verlet step of ``fix nve/sphere`` is stable for omega dt < 2 in every mode of the contact
network; the network's fastest mode lies above the single-grain omega_i (the neighbours move too, and
the tangential springs and the rotations add their stiffness), and the damping lowers the bound, so
the limit on S is measured (bench/INSTRUMENTS.md), not derived. The Rayleigh and Hertz criteria
fix the step before the run from the grain size and the impact speed; S follows the stiffness the
load builds up (k grows as delta^(1/2)), and rises frame by frame before a run loses grains.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tubedem.geometry import Section
from tubedem.io.dumps import Frame
from tubedem.packing.stats import near_pairs

SPLIT_SEARCH_GRAINS = 20000     # from this many grains the pair search runs as two halves on two threads

__all__ = ["Contacts", "contact_step_numbers", "frame_contacts"]


@dataclass(frozen=True)
class Contacts:
    """The touching contacts of one frame, grain pairs first, then the walls, the end plate and the
    piston: grains ``i`` and ``j`` (``j`` = -1 for a wall), overlap ``delta_m``, effective radius
    ``r_eff_m`` and the smaller radius ``r_min_m``; ``radius_m`` of every finite grain, to which
    ``i`` and ``j`` point."""

    i: np.ndarray
    j: np.ndarray
    delta_m: np.ndarray
    r_eff_m: np.ndarray
    r_min_m: np.ndarray
    radius_m: np.ndarray


def frame_contacts(frame: Frame, section: Section, piston_z_m: float) -> Contacts:
    """Grain pairs within r_i + r_j by size classes (``near_pairs``), then the walls of the section,
    the end plate at z = 0 and the piston face at ``piston_z_m``; grains with a non-finite position
    are left out. A wall contact is kept where its overlap is positive."""
    x, y, z, r = frame["x"], frame["y"], frame["z"], frame["radius"]
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
    x, y, z, r = x[ok], y[ok], z[ok], r[ok]
    pts = np.column_stack([x, y, z])
    i, j = near_pairs(pts, r, halves=2 if len(r) >= SPLIT_SEARCH_GRAINS else 1)
    d = r[i] + r[j] - np.linalg.norm(pts[i] - pts[j], axis=1)
    parts = [(i, j, d, r[i] * r[j] / (r[i] + r[j]), np.minimum(r[i], r[j]))]
    grains = np.arange(len(r))
    for d in (*section.wall_overlaps(x, y, r), r - z, z + r - piston_z_m):
        m = d > 0
        parts.append((grains[m], np.full(int(m.sum()), -1), d[m], r[m], r[m]))
    i, j, d, r_eff, r_min = (np.concatenate(p) for p in zip(*parts))
    return Contacts(i.astype(np.int64), j.astype(np.int64), d, r_eff, r_min, r)


def contact_step_numbers(contacts: Contacts, e_star_pa: float, density_kg_m3: float, dt_s: float) -> np.ndarray:
    """Per grain, dt sqrt(sum_c k_c / m_i) with k_c = 2 E* sqrt(R* delta_c) over its touching
    contacts (0 for a grain that touches nothing)."""
    c = contacts
    n = len(c.radius_m)
    touching = c.delta_m > 0
    k = 2.0 * e_star_pa * np.sqrt(c.r_eff_m[touching] * c.delta_m[touching])
    i, j = c.i[touching], c.j[touching]
    stiffness = np.bincount(i, weights=k, minlength=n)
    grain = j >= 0
    stiffness += np.bincount(j[grain], weights=k[grain], minlength=n)
    mass = density_kg_m3 * 4.0 / 3.0 * math.pi * c.radius_m**3
    return dt_s * np.sqrt(stiffness / mass)
