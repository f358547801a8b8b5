"""Overlap-relaxation packings in a walled tube at a prescribed solid fraction.

The grain packing of Menikoff & Kober (section 4.1): the number and sizes of the
grains are fixed first and the length of the box follows from the target porosity,
L = sum(V_i) / (A phi0). The grains are placed at random in order of decreasing size, the only
constraint being that a new centre does not lie inside an existing grain (less than 50% overlap
between pairs); then every grain is moved away from the grains it overlaps, by displacements
proportional to the overlaps and shared between the two grains in inverse proportion to their
masses (mass proportional to volume), limited to 10% of the grain's diameter per iteration, until
the overlaps vanish. The tube wall and the two end plates are hard: after each iteration every
centre is put back inside the region where its grain fits. With ``periodic_z`` there are no end
plates: the bed is periodic along the tube with period L (minimum-image distances, centres wrapped
into [0, L)), the packing of the uniaxial-strain cell (``tubedem.run.cell``), whose grains all lie
as far from an end as the bed's interior does. Neighbour pairs come from scipy
cKDTree queries between size classes and are kept, Verlet style, until some grain has moved
half the skin; each iteration is vectorised over the pairs.
"""
from __future__ import annotations

import math
import time

import numpy as np

from tubedem.errors import PackingError
from tubedem.geometry import CircularSection, RectangularSection
from tubedem.packing.bed import Bed
from tubedem.packing.distributions import SizeDistribution
from tubedem.packing.shrink import sphere_volume
from tubedem.packing.stats import _size_classes, near_pairs

__all__ = ["relax", "place_random", "relaxation_phi_limit", "MAX_STEP_FRACTION"]

MAX_STEP_FRACTION = 0.10   # largest displacement per iteration, in grain diameters (Menikoff & Kober)


def _project_inside(pos, r, section, length_m, periodic_z: bool = False):
    """Put every centre back where its grain lies inside the section and between the end plates
    (``periodic_z``: wrapped into [0, length_m) instead)."""
    if isinstance(section, CircularSection):
        rho = np.hypot(pos[:, 0], pos[:, 1])
        lim = section.radius_m - r
        out = rho > lim
        if out.any():
            f = lim[out] / rho[out]
            pos[out, 0] *= f
            pos[out, 1] *= f
    elif isinstance(section, RectangularSection):
        hx, hy = section.half_widths_m
        np.clip(pos[:, 0], -(hx - r), hx - r, out=pos[:, 0])
        np.clip(pos[:, 1], -(hy - r), hy - r, out=pos[:, 1])
    else:
        raise TypeError(f"unsupported section {section!r}")
    if periodic_z:
        _wrap(pos[:, 2], length_m)
    else:
        np.clip(pos[:, 2], r, length_m - r, out=pos[:, 2])


def _wrap(z, length_m):
    """z into [0, length_m), in place."""
    np.mod(z, length_m, out=z)
    z[z >= length_m] = 0.0


def _min_image(dv, length_m):
    """Separation vectors ``dv`` (n, 3) to their nearest periodic image along z, in place."""
    dv[:, 2] -= length_m * np.round(dv[:, 2] / length_m)
    return dv


def _periodic_pairs(pos, r, extra_m, section, length_m):
    """All pairs (i, j), i < j, closer than r_i + r_j + extra_m along the periodic z (minimum image)."""
    from scipy.spatial import cKDTree

    h = section.half_extent_m
    # x and y shifted into [0, 2h] in a box of 4h, wider than any cutoff: no false pairs across it
    data = np.column_stack([pos[:, 0] + h, pos[:, 1] + h, pos[:, 2]])
    tree = cKDTree(data, boxsize=[4.0 * h, 4.0 * h, length_m])
    pairs = tree.query_pairs(2.0 * float(r.max()) + extra_m, output_type="ndarray")
    if pairs.size == 0:
        return np.empty(0, np.int64), np.empty(0, np.int64)
    i, j = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    dv = _min_image(pos[i] - pos[j], length_m)
    keep = np.sqrt(np.einsum("ij,ij->i", dv, dv)) < r[i] + r[j] + extra_m
    return i[keep], j[keep]


def place_random(section, radii_m: np.ndarray, length_m: float, rng: np.random.Generator,
                 periodic_z: bool = False) -> np.ndarray:
    """Centres for ``radii_m`` (in the given order), uniform where each grain fits, none inside a grain placed before.

    A grid of cells of side at least r_max holds the grains placed so far; each candidate centre is
    drawn from ``rng`` until it lies outside all of them (along a periodic z, by minimum image).
    """
    r = np.asarray(radii_m, float)
    n = r.size
    rmax = float(r.max())
    c = rmax
    h = section.half_extent_m
    nxy = max(1, int(math.ceil(2 * h / c)))
    # periodic: whole cells of side >= c along z, so that the neighbours across the seam are one cell away
    nz = max(1, int(length_m // c)) if periodic_z else max(1, int(math.ceil(length_m / c)))
    cz = length_m / nz if periodic_z else c
    cap = 4
    cells = np.full((nxy, nxy, nz, cap), -1, np.int64)
    count = np.zeros((nxy, nxy, nz), np.int64)
    pos = np.empty((n, 3))
    batch = 64
    for i in range(n):
        ri = r[i]
        while True:
            # draw a batch of candidates for this grain; the first that lies outside every grain wins
            x, y = section.random_xy(batch, rng, margin_m=ri)
            z = length_m * rng.random(batch) if periodic_z else ri + (length_m - 2.0 * ri) * rng.random(batch)
            chosen = -1
            for k in range(batch):
                ix = min(nxy - 1, max(0, int((x[k] + h) // c)))
                iy = min(nxy - 1, max(0, int((y[k] + h) // c)))
                iz = min(nz - 1, max(0, int(z[k] // cz)))
                zs = np.unique([(iz - 1) % nz, iz, (iz + 1) % nz]) if periodic_z else slice(max(0, iz - 1), iz + 2)
                blk = cells[max(0, ix - 1):ix + 2, max(0, iy - 1):iy + 2, zs].ravel()
                ids = blk[blk >= 0]
                if ids.size:
                    d = pos[ids] - (x[k], y[k], z[k])
                    if periodic_z:
                        _min_image(d, length_m)
                    if np.any(np.einsum("ij,ij->i", d, d) < r[ids] ** 2):
                        continue
                chosen = k
                break
            if chosen >= 0:
                break
        pos[i] = (x[chosen], y[chosen], z[chosen])
        if count[ix, iy, iz] == cap:
            cells = np.concatenate([cells, np.full(cells.shape, -1, np.int64)], axis=3)
            cap *= 2
        cells[ix, iy, iz, count[ix, iy, iz]] = i
        count[ix, iy, iz] += 1
    return pos


def relaxation_phi_limit(distribution: SizeDistribution) -> float:
    """Rough solid fraction above which the relaxation jams (does not clear its overlaps in 20,000 iterations).

    Measured with this module for 20,000 grains in a tube of 20 mean diameters with its end
    plates: 0.60 relaxes and 0.61 does not for monodisperse and +-10% uniform sizes, 0.62 relaxes
    and 0.63 does not for log-normal sigma = 0.3 (cv = 0.31). It rises with the coefficient of
    variation cv of the diameters, as random close packing does, and is lower in narrower tubes;
    used for the reachable range in the messages.
    """
    cv = distribution.std_m / distribution.mean_m
    return 0.605 + 0.065 * min(cv, 0.6)


def relax(section, distribution: SizeDistribution, n: int, solid_fraction: float,
          rng: np.random.Generator | int, *, tolerance: float = 1e-4, max_iterations: int = 20000,
          skin_fraction: float = 0.3, key: str = "bed.solid_fraction", progress=None,
          periodic_z: bool = False) -> Bed:
    """Overlap relaxation of ``n`` grains from ``distribution`` at solid fraction ``solid_fraction``.

    The bed fills the section from z = 0 to L = sum(V) / (A phi0), so phi0 is exact. The grains
    are relaxed with every radius enlarged by the relative amount ``tolerance``, and iterations
    stop when the real grains overlap nobody (the enlarged ones by at most ``tolerance``
    (r_i + r_j)), far below 0.1% of the smallest radius; a target that does not relax within
    ``max_iterations`` raises :class:`PackingError` naming ``key`` and the reachable range, and
    one more than 0.03 above :func:`relaxation_phi_limit` is refused at once. ``progress(iteration, max_overlap_over_rmin)``
    is called every 100 iterations when given. The grains come out sorted by decreasing size.
    With ``periodic_z`` the bed is periodic along the tube, from z = 0 to L, with no end plates.
    """
    t0 = time.perf_counter()
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    limit = relaxation_phi_limit(distribution)
    if not 0.0 < solid_fraction < limit + 0.03:
        raise PackingError(f"scene key {key} = {solid_fraction:g}: out of reach of overlap relaxation (jamming); "
                           f"reachable range 0 < phi0 < about {limit:.2f} for this size distribution")
    d = np.sort(distribution.sample(n, rng))[::-1].copy()
    r = 0.5 * d
    if r.max() >= section.inradius_m:
        raise PackingError(f"a grain of {d.max():g} m does not fit in the section (inner half-width "
                           f"{section.inradius_m:g} m)")
    length = float(np.sum(sphere_volume(r))) / (section.area_m2 * solid_fraction)
    if length < 2.0 * r.max():
        raise PackingError(f"scene key {key} = {solid_fraction:g}: {n} grains make a bed of {length:g} m, "
                           f"shorter than the largest grain; allowed: more grains or a lower phi0")
    if periodic_z and length < 6.0 * float(d.max()):
        raise PackingError(f"scene key {key} = {solid_fraction:g}: {n} grains make a periodic cell of {length:g} m, "
                           f"shorter than 6 largest diameters (the minimum image needs it); allowed: more grains")
    pos = place_random(section, r, length, rng, periodic_z)

    def pairs(p, cut):
        return _periodic_pairs(p, re, cut, section, length) if periodic_z else near_pairs(p, re, cut, classes)

    def sep(dv):
        return _min_image(dv, length) if periodic_z else dv
    t_place = time.perf_counter() - t0

    rmin = float(r.min())
    eps = tolerance                     # relative enlargement during relaxation
    re = r * (1.0 + eps)
    mass = r**3
    skin_min = skin_fraction * rmin
    skin = 2.0 * MAX_STEP_FRACTION * float(d.mean())
    classes = _size_classes(r)
    step_max = MAX_STEP_FRACTION * d
    ref = pos.copy()
    i, j = pairs(pos, skin)
    last_step = skin
    builds = 1
    it = 0
    history = []
    while True:
        dv = sep(pos[i] - pos[j])
        dist = np.sqrt(np.einsum("ij,ij->i", dv, dv))
        h = re[i] + re[j] - dist
        ov = h > 0.0
        worst_real = float(np.max(h - eps * (r[i] + r[j]), initial=0.0)) / rmin
        if it % 100 == 0:
            history.append((it, worst_real))
            if progress is not None:
                progress(it, worst_real)
        if worst_real <= 0.0:
            break
        if it >= max_iterations:
            raise PackingError(f"scene key {key} = {solid_fraction:g}: out of reach of overlap relaxation (the "
                               f"grains jam: overlaps of {worst_real:.2g} of the smallest radius remain after "
                               f"{it} iterations); reachable range 0 < phi0 < about {limit:.2f} for this size "
                               f"distribution")
        a, b, hh, dd, v = i[ov], j[ov], h[ov], dist[ov], dv[ov]
        u = v / np.maximum(dd, 1e-300)[:, None]
        wa = mass[b] / (mass[a] + mass[b])
        disp = np.zeros_like(pos)
        for k in range(3):
            disp[:, k] = (np.bincount(a, wa * hh * u[:, k], minlength=n)
                          - np.bincount(b, (1.0 - wa) * hh * u[:, k], minlength=n))
        norm = np.sqrt(np.einsum("ij,ij->i", disp, disp))
        scale = np.minimum(1.0, step_max / np.maximum(norm, 1e-300))
        step = disp * scale[:, None]
        pos += step
        _project_inside(pos, r, section, length, periodic_z)
        it += 1
        last_step = math.sqrt(float(np.einsum("ij,ij->i", step, step).max()))
        drift = sep(pos - ref)
        moved = np.einsum("ij,ij->i", drift, drift)
        if float(moved.max()) > (0.5 * skin) ** 2:
            # the skin follows the steps: about 20 iterations between builds, never below skin_min
            skin = min(2.0 * MAX_STEP_FRACTION * float(d.mean()), max(skin_min, 40.0 * last_step))
            i, j = pairs(pos, skin)
            ref = pos.copy()
            builds += 1
    dv = sep(pos[i] - pos[j])
    dist = np.sqrt(np.einsum("ij,ij->i", dv, dv))
    real = r[i] + r[j] - dist
    info = {"generator": "relaxation", "iterations": it, "neighbour_builds": builds,
            "max_overlap_over_min_radius": max(0.0, float(real.max(initial=0.0)) / rmin),
            "length_m": length, "placement_time_s": t_place, "time_s": time.perf_counter() - t0,
            "tolerance": tolerance, "history": history, "periodic_z": periodic_z}
    return Bed(pos, r, section, 0.0, length, "relaxation", info)
