"""A picture of the bed itself: the grains cut by the plane y = 0 through the tube axis, coloured by
each grain's axial stress (or its axial velocity when the frames carry no stress).

The per-grain axial stress is the contact part -W_zz / V_i of LIGGGHTS' stress/atom (compression
positive, Pa; a single grain has no mean flow to take its kinetic part about), the per-grain share of
the slice averages of Borg & Vogler section 3.2 (docs/theory.md 2.2). Each grain
the plane cuts is drawn as its circle of section, radius sqrt(r^2 - y^2), at (z, x). Made headless
with matplotlib; the run directory's VTK output (``output.vtk``) opens in OVITO and ParaView for
anything more. Lengths in m (drawn in mm).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from tubedem.analysis.grain_stress import grain_contact_stress, stress_prefix
from tubedem.io.dumps import Frame

__all__ = ["bed_cut", "plot_bed_cut"]


def bed_cut(frame: Frame, density_kg_m3: float | None = None) -> dict[str, np.ndarray]:
    """The grains the plane y = 0 cuts: their z, x, radius of section, and the value drawn (``density_kg_m3``
    only for an older run's frames, whose stress holds each grain's m v v)."""
    x, y, z, r = (np.asarray(frame[k], float) for k in ("x", "y", "z", "radius"))
    cut = np.abs(y) < r
    rc = np.sqrt(np.maximum(r[cut] ** 2 - y[cut] ** 2, 0.0))
    if stress_prefix(frame) is not None:
        value = grain_contact_stress(frame, 3, density_kg_m3)[cut] / (4.0 / 3.0 * math.pi * r[cut] ** 3)
        label = "grain axial contact stress -W_zz/V (Pa)"
    elif "vz" in frame:
        value, label = np.asarray(frame["vz"], float)[cut], "grain axial velocity v_z (m/s)"
    else:
        value, label = np.zeros(int(cut.sum())), "grain"
    return {"z_m": z[cut], "x_m": x[cut], "r_m": rc, "value": value, "label": np.array(label)}


def plot_bed_cut(frame: Frame, path: str | Path, *, piston_z_m: float | None = None, title: str = "",
                 density_kg_m3: float | None = None) -> Path:
    """Draw :func:`bed_cut` of ``frame`` into ``path`` (PNG), the piston face as a line."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection

    c = bed_cut(frame, density_kg_m3)
    zmax = float(np.max(c["z_m"] + c["r_m"])) if c["z_m"].size else 1.0
    span = float(np.ptp(c["x_m"])) + 2 * float(np.max(c["r_m"], initial=0.0)) if c["x_m"].size else 1.0
    width = min(16.0, max(6.0, 2.0 + 6.0 * zmax / max(span, 1e-12) / 3.0))
    fig, ax = plt.subplots(figsize=(width, 3.2))
    v = c["value"]
    finite = v[np.isfinite(v)]
    lo, hi = (np.percentile(finite, [2, 98]) if finite.size else (0.0, 1.0))
    coll = EllipseCollection(2e3 * c["r_m"], 2e3 * c["r_m"], np.zeros_like(c["r_m"]), units="xy",
                             offsets=np.column_stack([1e3 * c["z_m"], 1e3 * c["x_m"]]), offset_transform=ax.transData,
                             cmap="viridis", array=v, clim=(lo, hi if hi > lo else lo + 1.0), linewidths=0.2,
                             edgecolors="k")
    ax.add_collection(coll)
    if piston_z_m is not None:
        ax.axvline(1e3 * piston_z_m, color="r", lw=1.0, label="piston")
        ax.legend(fontsize=7, loc="upper right")
    ax.set_xlim(0.0, 1e3 * max(zmax, piston_z_m or 0.0) * 1.01)
    ax.set_ylim(1e3 * (c["x_m"].min() - c["r_m"].max()) if c["x_m"].size else -1, 1e3 * (c["x_m"].max() + c["r_m"].max()) if c["x_m"].size else 1)
    ax.set_aspect("equal")
    ax.set_xlabel("z (mm), end plate at 0")
    ax.set_ylabel("x (mm)")
    fig.colorbar(coll, ax=ax, label=str(c["label"]), fraction=0.03, pad=0.01)
    ax.set_title(title or f"cut y = 0 at step {frame.timestep}", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
