"""Statistics of a packing of spheres in a walled tube, written as packing.json and a figure.

What Menikoff & Kober (section 4.1 and Fig. 6) and Borg & Vogler (section 2) look at in an
initial bed: the global solid fraction phi; its profile along the axis, raw in thin slices (exact
sphere-slab volumes, :func:`tubedem.slabs.slab_overlaps`) and averaged over a running window of
two mean diameters, with their standard deviations; the profile across the section against the
distance from the wall, which shows the wall layering (annuli of a circle, or bands at one
distance from the nearest plane wall of a rectangle; the volume of each sphere in a band is exact
for planes, spherical caps, and near-exact elsewhere, a quadrature over the sphere's height of
exact disc areas, split where they change form); the mean coordination number (grain-grain
contacts within a relative gap tolerance, for all grains and for the bulk away from the walls and
end plates) and wall contacts; the largest and mean overlaps; the size histogram against the
requested distribution; and the mean free path 1/(sqrt(2) pi d^2 n). Every function takes the
:class:`~tubedem.packing.bed.Bed` the generators return.
"""
from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from tubedem.geometry import CircularSection
from tubedem.io.atomic import write_json_atomic
from tubedem.packing.bed import Bed
from tubedem.packing.shrink import mean_free_path_m, sphere_volume
from tubedem.slabs import slab_overlaps

__all__ = ["packing_stats", "write_packing_json", "plot_packing", "near_pairs",
           "axial_profile", "radial_profile", "coordination", "overlaps", "size_histogram"]


# --------------------------------------------------------------------------- neighbours

def _size_classes(r, ratio=1.5):
    lo = float(r.min())
    k = np.floor(np.log(r / lo) / math.log(ratio) + 1e-12).astype(int)
    return [np.flatnonzero(k == c) for c in np.unique(k)]


def near_pairs(pos, r, extra_m: float = 0.0, classes=None, halves: int = 1):
    """All pairs (i, j), i != j, with |x_i - x_j| < r_i + r_j + extra_m.

    Grains are grouped in size classes (radii within a factor 1.5) and each pair of classes is
    searched with its own cutoff (cKDTree), so wide size distributions do not blow up the search.
    With ``halves`` = 2 the bed is cut at its median z and each half is searched on its own thread
    (cKDTree releases the GIL), a pair across the cut counted once in the lower half; the pairs and
    their order depend on ``halves`` only, not on the cores there are.
    """
    pos = np.asarray(pos, float)
    r = np.asarray(r, float)
    if pos.shape[0] < 2:
        return np.empty(0, np.int64), np.empty(0, np.int64)
    classes = _size_classes(r) if classes is None else classes
    groups = [(idx, float(r[idx].max())) for idx in classes if idx.size]
    jobs = [(a, b) for a in range(len(groups)) for b in range(a, len(groups))]
    z_cut = float(np.median(pos[:, 2])) if halves == 2 else None

    def search(part):
        """The pairs of every class pair in one half (part 0 below the cut, 1 above) or everywhere."""
        ii, jj = [], []
        for a, b in jobs:
            (ia, ra), (ib, rb) = groups[a], groups[b]
            cut = ra + rb + extra_m
            i, j = _class_pairs(pos, ia, ib, cut, a == b, z_cut, part)
            ii.append(i)
            jj.append(j)
        return ii, jj

    if z_cut is None:
        ii, jj = search(None)
    else:
        with ThreadPoolExecutor(2, thread_name_prefix="tubedem-pairs") as pool:
            (ii0, jj0), (ii1, jj1) = pool.map(search, (0, 1))
        ii, jj = ii0 + ii1, jj0 + jj1
    if not ii:
        return np.empty(0, np.int64), np.empty(0, np.int64)
    i = np.concatenate(ii)
    j = np.concatenate(jj)
    d = np.linalg.norm(pos[i] - pos[j], axis=1)
    keep = d < r[i] + r[j] + extra_m
    return i[keep], j[keep]


def _class_pairs(pos, ia, ib, cut, same, z_cut, part):
    """Pairs of grains ``ia`` x ``ib`` (indices into ``pos``) closer than ``cut``; with ``z_cut``,
    those whose ``ia`` grain is in half ``part`` (for one class: the lower half keeps a pair with
    one grain below the cut, the upper half a pair with both above)."""
    none = (np.empty(0, np.int64), np.empty(0, np.int64))
    if z_cut is not None:
        za = pos[ia, 2]
        if same:
            keep_a = za < z_cut + cut if part == 0 else za >= z_cut
            ia, own = ia[keep_a], za[keep_a] < z_cut
        else:
            zb = pos[ib, 2]
            ia = ia[za < z_cut] if part == 0 else ia[za >= z_cut]
            ib = ib[zb < z_cut + cut] if part == 0 else ib[zb >= z_cut - cut]
    if ia.size == 0 or ib.size == 0:
        return none
    ta = cKDTree(pos[ia])
    if same:
        p = ta.query_pairs(cut, output_type="ndarray")
        if not len(p):
            return none
        if z_cut is not None and part == 0:
            p = p[own[p[:, 0]] | own[p[:, 1]]]
        return ia[p[:, 0]], ia[p[:, 1]]
    m = ta.sparse_distance_matrix(cKDTree(pos[ib]), cut, output_type="ndarray")
    if not len(m):
        return none
    return ia[m["i"]], ib[m["j"]]


# --------------------------------------------------------------------------- exact areas

def _lens_area(c, a_disc, a_circ):
    """Area of a disc of radius a_disc whose centre is at distance c from the centre of a circle
    of radius a_circ, inside that circle."""
    c, r1, r2 = np.broadcast_arrays(np.asarray(c, float), np.asarray(a_disc, float), np.asarray(a_circ, float))
    out = np.zeros(c.shape)
    inside = c + r1 <= r2
    contains = c + r2 <= r1
    part = ~inside & ~contains & (c < r1 + r2)
    out[inside] = math.pi * r1[inside] ** 2
    out[contains] = math.pi * r2[contains] ** 2
    if part.any():
        cc, a1, a2 = c[part], r1[part], r2[part]
        t1 = np.clip((cc * cc + a1 * a1 - a2 * a2) / (2.0 * cc * a1), -1.0, 1.0)
        t2 = np.clip((cc * cc + a2 * a2 - a1 * a1) / (2.0 * cc * a2), -1.0, 1.0)
        k = np.maximum((-cc + a1 + a2) * (cc + a1 - a2) * (cc - a1 + a2) * (cc + a1 + a2), 0.0)
        out[part] = a1 * a1 * np.arccos(t1) + a2 * a2 * np.arccos(t2) - 0.5 * np.sqrt(k)
    return out


def _quadrant_area(u, v, a):
    """Area of the disc of radius a centred at the origin with X <= u and Y <= v."""
    a = np.asarray(a, float)
    u = np.clip(u, -a, a)
    v = np.clip(v, -a, a)

    def prim(x):  # integral of sqrt(a^2 - X^2)
        s = np.sqrt(np.maximum(a * a - x * x, 0.0))
        return 0.5 * (x * s + a * a * np.arcsin(np.clip(x / np.where(a > 0, a, 1.0), -1.0, 1.0)))

    xv = np.sqrt(np.maximum(a * a - v * v, 0.0))
    lo = np.clip(u, -xv, xv)
    middle = v * (lo + xv) + prim(lo) - prim(-xv)           # Y from -s to v where s > |v|
    outer = 2.0 * (prim(np.clip(u, -a, -xv)) - prim(-a)) + 2.0 * (prim(np.clip(u, xv, a)) - prim(xv))
    return middle + np.where(v >= 0.0, outer, 0.0)


# --------------------------------------------------------------------------- profiles

def _running_mean(values, width):
    """Centred running mean over ``width`` samples, averaging over what exists at the ends."""
    width = max(1, int(width))
    if width == 1:
        return values.copy()
    kern = np.ones(width)
    num = np.convolve(values, kern, mode="same")
    den = np.convolve(np.ones_like(values), kern, mode="same")
    return num / den


def axial_profile(p: Bed, slice_width_m: float | None = None, window_m: float | None = None) -> dict:
    """Solid fraction in slices along z (raw) and its running mean over ``window_m`` (default 2 d)."""
    d = float(np.mean(p.diameters_m))
    dz = d / 10.0 if slice_width_m is None else slice_width_m
    m = max(1, int(round(p.length_m / dz)))
    edges = np.linspace(p.z_lo_m, p.z_hi_m, m + 1)
    dz = float(edges[1] - edges[0])
    _, s, vol = slab_overlaps(p.z, p.radii_m, edges)
    raw = np.bincount(s, vol, minlength=m) / (p.section.area_m2 * dz)
    window = 2.0 * d if window_m is None else window_m
    width = max(1, int(round(window / dz)))
    smooth = _running_mean(raw, width)
    return {"z_m": 0.5 * (edges[:-1] + edges[1:]), "slice_width_m": dz, "raw": raw, "smoothed": smooth,
            "window_m": width * dz, "mean": float(raw.mean()), "std_raw": float(raw.std()),
            "std_smoothed": float(smooth.std())}


def _cap_volume(t, r):
    """Volume of the part of a sphere of radius r beyond a plane at signed distance t from its centre."""
    h = np.clip(r - t, 0.0, 2.0 * r)
    return np.pi * h * h * (3.0 * r - h) / 3.0


def _smooth_pieces(brk, nodes):
    """Nodes and weights over the pieces between sorted breakpoints brk (n, k): Gauss-Legendre in s
    with zeta = lo + (hi - lo)(3 s^2 - 2 s^3), which tames the (zeta_k - zeta)^(3/2) behaviour of
    a cut disc's area where the cut starts."""
    t, w = np.polynomial.legendre.leggauss(nodes)
    s = 0.5 * (t + 1.0)
    g = 3.0 * s**2 - 2.0 * s**3
    gw = 0.5 * w * 6.0 * s * (1.0 - s)
    lo, hi = brk[:, :-1, None], brk[:, 1:, None]
    return lo + (hi - lo) * g, (hi - lo) * gw


def _lens_volume(c, r, rc, nodes):
    """Volume of spheres (centre at distance c from the axis, radius r) inside the cylinder of radius rc."""
    kink = np.stack([rc - c, c - rc, c + rc], axis=-1)
    zk = np.where(np.abs(kink) < r[:, None], np.sqrt(np.clip(r[:, None] ** 2 - kink**2, 0.0, None)), 0.0)
    brk = np.sort(np.concatenate([np.zeros((r.size, 1)), zk, r[:, None]], axis=1), axis=1)
    zeta, wt = _smooth_pieces(brk, nodes)
    a = np.sqrt(np.maximum(r[:, None, None] ** 2 - zeta**2, 0.0))
    area = _lens_area(c[:, None, None], a, rc[:, None, None])
    return 2.0 * np.sum(area * wt, axis=(1, 2))


def _wedge_volume(t1, t2, r, nodes):
    """Volume of spheres of radius r (centre at the origin) with X > t1 and Y > t2."""
    kink = np.stack([t1, t2, np.hypot(t1, t2)], axis=-1)
    zk = np.where(np.abs(kink) < r[:, None], np.sqrt(np.clip(r[:, None] ** 2 - kink**2, 0.0, None)), 0.0)
    brk = np.sort(np.concatenate([np.zeros((r.size, 1)), zk, r[:, None]], axis=1), axis=1)
    zeta, wt = _smooth_pieces(brk, nodes)
    a = np.sqrt(np.maximum(r[:, None, None] ** 2 - zeta**2, 0.0))
    area = _quadrant_area(-t1[:, None, None], -t2[:, None, None], a)   # by symmetry of the disc
    return 2.0 * np.sum(area * wt, axis=(1, 2))


def _inside_rectangle_volume(xc, yc, r, ax, ay, nodes):
    """Volume of spheres inside the prism |X| <= ax, |Y| <= ay: exact caps, corner wedges by quadrature."""
    t = [ax - xc, ax + xc, ay - yc, ay + yc]          # distances from the centre to the four planes
    v = sphere_volume(r) - sum(_cap_volume(ti, r) for ti in t)
    for tx in t[:2]:
        for ty in t[2:]:
            near = np.hypot(np.maximum(tx, 0.0), np.maximum(ty, 0.0)) < r
            if near.any():
                v[near] += _wedge_volume(tx[near], ty[near], r[near], nodes)
    return v


def radial_profile(p: Bed, bin_m: float | None = None, nodes: int = 6, chunk: int = 20_000) -> dict:
    """Solid fraction against the distance from the wall, in bins of ``bin_m`` (default d/10).

    A circle is cut into annuli, a rectangle into bands of equal distance to the nearest wall.
    Spheres wholly inside or outside the region {distance from wall >= w} count exactly. For the
    others: in a rectangle, the sphere minus its caps beyond the four planes plus the corner
    wedges that two caps both removed (caps exact, wedges by quadrature); in a circle, the integral over the
    sphere's height of the exact area of its disc inside the circle. Quadratures are split where
    the area changes form and use ``nodes`` Gauss-Legendre points per piece after a smoothing
    change of variable (relative errors near 1e-4 of a sphere's volume in the thinnest bins).
    """
    sec = p.section
    d = float(np.mean(p.diameters_m))
    h = sec.inradius_m
    dw = d / 10.0 if bin_m is None else bin_m
    m = max(1, int(math.ceil(h / dw - 1e-9)))
    w_edges = np.minimum(np.arange(m + 1) * dw, h)
    x, y, r = p.x, p.y, p.radii_m
    circle = isinstance(sec, CircularSection)
    if circle:
        w_c = sec.radius_m - np.hypot(x, y)
    else:
        hx, hy = sec.half_widths_m
        w_c = np.minimum(hx - np.abs(x), hy - np.abs(y))
    vol = sphere_volume(r)
    # inside[k] = solid volume in the region of wall distance >= w_edges[k]
    full_w = w_c - r                       # w <= full_w: the sphere is wholly inside
    inside = np.zeros(m + 1)
    order = np.argsort(full_w)
    cum = np.concatenate([[0.0], np.cumsum(vol[order][::-1])])[::-1]   # volume with full_w >= w
    k_full = np.searchsorted(full_w[order], w_edges, side="left")
    inside += cum[k_full]
    # partial spheres: w_edges strictly between full_w and w_c + r
    first = np.searchsorted(w_edges, full_w, side="right")
    last = np.searchsorted(w_edges, w_c + r, side="left") - 1
    span = np.maximum(last - first + 1, 0)
    for k in range(int(span.max(initial=0))):
        idx = np.flatnonzero(span > k)
        e = first[idx] + k
        for lo in range(0, idx.size, chunk):
            ii = idx[lo:lo + chunk]
            w = w_edges[e[lo:lo + chunk]]
            if circle:
                part = _lens_volume(np.hypot(x[ii], y[ii]), r[ii], sec.radius_m - w, nodes)
            else:
                part = _inside_rectangle_volume(x[ii], y[ii], r[ii], hx - w, hy - w, nodes)
            inside += np.bincount(e[lo:lo + chunk], part, minlength=m + 1)
    if circle:
        region = math.pi * (sec.radius_m - w_edges) ** 2
    else:
        region = np.maximum(2 * (hx - w_edges), 0) * np.maximum(2 * (hy - w_edges), 0)
    shell_solid = inside[:-1] - inside[1:]
    shell_vol = (region[:-1] - region[1:]) * p.length_m
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = np.where(shell_vol > 0, shell_solid / shell_vol, np.nan)
    return {"distance_from_wall_m": 0.5 * (w_edges[:-1] + w_edges[1:]), "bin_m": dw,
            "solid_fraction": phi, "solid_volume_m3": float(inside[0]),
            "measure": "annuli" if circle else "distance to the nearest wall"}


# --------------------------------------------------------------------------- contacts

def coordination(p: Bed, tolerance: float = 1e-3, pairs=None) -> dict:
    """Grain-grain contacts (gap <= tolerance (r_i + r_j)), per grain and on average.

    ``mean_bulk`` averages over grains whose centre is at least 1.5 largest diameters from the
    walls, the end plate and the lid; wall and end contacts use a gap <= tolerance 2 r.
    """
    r = p.radii_m
    i, j = near_pairs(p.positions_m, r, tolerance * 2.0 * float(r.max())) if pairs is None else pairs
    dist = np.linalg.norm(p.positions_m[i] - p.positions_m[j], axis=1)
    touch = dist - (r[i] + r[j]) <= tolerance * (r[i] + r[j])
    z = np.bincount(i[touch], minlength=p.n) + np.bincount(j[touch], minlength=p.n)
    wall_gap = p.section.wall_gap(p.x, p.y, r)
    wall = wall_gap <= tolerance * 2.0 * r
    ends = (p.z - r - p.z_lo_m <= tolerance * 2.0 * r) | (p.z_hi_m - p.z - r <= tolerance * 2.0 * r)
    dmax = 2.0 * float(r.max())
    bulk = ((wall_gap + r >= 1.5 * dmax) & (p.z - p.z_lo_m >= 1.5 * dmax) & (p.z_hi_m - p.z >= 1.5 * dmax))
    hist = np.bincount(z, minlength=13)
    return {"tolerance": tolerance, "mean": float(z.mean()) if p.n else 0.0,
            "mean_bulk": float(z[bulk].mean()) if bulk.any() else float("nan"), "n_bulk": int(bulk.sum()),
            "n_contacts": int(touch.sum()), "histogram": hist, "wall_contacts": int(wall.sum()),
            "end_contacts": int(ends.sum()), "per_grain": z}


def overlaps(p: Bed, pairs=None) -> dict:
    """Grain-grain overlaps r_i + r_j - |x_i - x_j| (over the smaller radius; pairs counted above
    1e-9 of it) and overlaps with the walls and the end plates (over the grain's radius)."""
    r = p.radii_m
    i, j = near_pairs(p.positions_m, r) if pairs is None else pairs
    dist = np.linalg.norm(p.positions_m[i] - p.positions_m[j], axis=1)
    ov = r[i] + r[j] - dist
    pos = ov > 1e-9 * np.minimum(r[i], r[j])     # round-off "overlaps" of touching grains do not count
    rel = ov[pos] / np.minimum(r[i][pos], r[j][pos])
    wall = np.maximum(-p.section.wall_gap(p.x, p.y, r), 0.0) / r
    ends = np.maximum(np.maximum(p.z_lo_m - (p.z - r), (p.z + r) - p.z_hi_m), 0.0) / r
    return {"n_overlapping_pairs": int(pos.sum()),
            "max_over_radius": float(rel.max(initial=0.0)),
            "mean_over_radius": float(rel.mean()) if rel.size else 0.0,
            "max_m": float(ov[pos].max(initial=0.0)),
            "max_over_min_radius": float(ov[pos].max(initial=0.0)) / float(r.min()),
            "max_wall_over_radius": float(wall.max(initial=0.0)),
            "max_end_over_radius": float(ends.max(initial=0.0)),
            "centres_outside_section": int(np.sum(~p.section.contains(p.x, p.y, 0.0, tol=1e-12 * r.max())))}


def size_histogram(p: Bed, distribution=None, bins: int = 30) -> dict:
    """Number fractions of diameters in ``bins`` bins, with the requested distribution's (if given).

    A generator that scales the drawn sizes (deposition: ``info['size_scale']``) is compared with
    the distribution scaled the same way. Moments are compared in units of their sampling error.
    """
    d = p.diameters_m
    dist = None if distribution is None else distribution.scaled(float(p.info.get("size_scale", 1.0)))
    lo, hi = float(d.min()), float(d.max())
    if dist is not None:
        lo, hi = min(lo, dist.min_diameter_m), max(hi, dist.max_diameter_m)
    if hi - lo <= 1e-9 * hi:
        lo, hi = lo * (1 - 1e-3), hi * (1 + 1e-3)
    edges = np.linspace(lo, hi, bins + 1)
    counts = np.histogram(d, edges)[0]
    out = {"edges_m": edges, "counts": counts, "fraction": counts / max(1, d.size),
           "mean_m": float(d.mean()), "std_m": float(d.std()), "min_m": float(d.min()),
           "max_m": float(d.max()), "volume_mean_m": float(np.mean(d**3) ** (1 / 3))}
    if dist is not None:
        out["expected_fraction"] = dist.expected_fractions(edges)
        out["distribution"] = dist.summary()
        n = max(1, d.size)
        se_mean = dist.std_m / math.sqrt(n)
        out["mean_error_in_sigmas"] = (float(d.mean()) - dist.mean_m) / se_mean if se_mean > 0 else 0.0
        var3 = dist.moment(6) - dist.moment(3) ** 2
        se3 = math.sqrt(max(var3, 0.0) / n)
        out["third_moment_error_in_sigmas"] = (float(np.mean(d**3)) - dist.moment(3)) / se3 if se3 > 0 else 0.0
    return out


# --------------------------------------------------------------------------- everything

def packing_stats(p: Bed, distribution=None, *, slice_width_m: float | None = None,
                  window_m: float | None = None, radial_bin_m: float | None = None,
                  contact_tolerance: float = 1e-3) -> dict:
    """All the statistics of ``p`` in one dict (numpy arrays inside; :func:`write_packing_json` writes it)."""
    r = p.radii_m
    pairs = near_pairs(p.positions_m, r, contact_tolerance * 2.0 * float(r.max()))
    d_mean = float(np.mean(p.diameters_m))
    stats = {
        "generator": p.generator, "n_particles": p.n, "section": p.section.as_dict(),
        "z_lo_m": p.z_lo_m, "z_hi_m": p.z_hi_m, "length_m": p.length_m,
        "solid_fraction": p.solid_fraction,
        "mean_diameter_m": d_mean,
        "number_density_m3": p.number_density_m3,
        "mean_free_path_m": mean_free_path_m(p.number_density_m3, d_mean),
        "axial": axial_profile(p, slice_width_m, window_m),
        "radial": radial_profile(p, radial_bin_m),
        "coordination": coordination(p, contact_tolerance, pairs),
        "overlap": overlaps(p, pairs),
        "sizes": size_histogram(p, distribution),
        "generator_info": {k: v for k, v in p.info.items()},
    }
    stats["coordination"].pop("per_grain")
    return stats


def write_packing_json(stats: dict, path: str | os.PathLike) -> Path:
    """Write ``stats`` (from :func:`packing_stats`) as JSON (NaN as null), atomically."""
    return write_json_atomic(path, stats, indent=1)


def plot_packing(stats: dict, path_png: str | os.PathLike) -> Path:
    """Four panels: phi along the axis (raw, smoothed), phi against wall distance, sizes, coordination."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = stats["mean_diameter_m"]
    fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
    a = stats["axial"]
    z = np.asarray(a["z_m"]) / d
    ax[0, 0].plot(z, a["raw"], lw=0.6, color="0.6", label=f"slices of {a['slice_width_m'] / d:.2g} d")
    ax[0, 0].plot(z, a["smoothed"], lw=1.5, color="C0", label=f"running mean over {a['window_m'] / d:.2g} d")
    ax[0, 0].axhline(stats["solid_fraction"], color="k", lw=0.8, ls="--", label=f"global {stats['solid_fraction']:.4f}")
    ax[0, 0].set(xlabel="z / d", ylabel="solid fraction", title="along the axis")
    ax[0, 0].legend(fontsize=8)
    rad = stats["radial"]
    ax[0, 1].plot(np.asarray(rad["distance_from_wall_m"]) / d, rad["solid_fraction"], color="C1")
    ax[0, 1].axhline(stats["solid_fraction"], color="k", lw=0.8, ls="--")
    ax[0, 1].set(xlabel="distance from the wall / d", ylabel="solid fraction",
                 title=f"across the section ({rad['measure']})")
    s = stats["sizes"]
    e = np.asarray(s["edges_m"]) / d
    ax[1, 0].stairs(s["fraction"], e, fill=True, alpha=0.5, label="packing")
    if "expected_fraction" in s:
        ax[1, 0].stairs(s["expected_fraction"], e, color="C3", lw=1.5, label="requested")
    ax[1, 0].set(xlabel="diameter / mean diameter", ylabel="number fraction", title="sizes")
    ax[1, 0].legend(fontsize=8)
    c = stats["coordination"]
    h = np.asarray(c["histogram"])
    ax[1, 1].bar(np.arange(h.size), h / max(1, h.sum()), color="C2")
    ax[1, 1].set(xlabel="contacts per grain", ylabel="fraction of grains",
                 title=f"coordination: mean {c['mean']:.2f}, bulk {c['mean_bulk']:.2f} (gap <= {c['tolerance']:g} (r_i + r_j))")
    sec = stats["section"]
    shape = (f"circle D = {sec['diameter_m'] / d:.3g} d" if sec["kind"] == "circle"
             else f"rectangle {sec['width_x_m'] / d:.3g} d x {sec['width_y_m'] / d:.3g} d")
    fig.suptitle(f"{stats['generator']}: {stats['n_particles']} grains, {shape}, phi = {stats['solid_fraction']:.4f}, "
                 f"max overlap {stats['overlap']['max_over_radius']:.2g} r")
    fig.tight_layout()
    path_png = Path(path_png)
    fig.savefig(path_png, dpi=110)
    plt.close(fig)
    return path_png
