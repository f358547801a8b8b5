"""Figures of a finished run, made from the run directory's files alone (profiles.csv, summary.json).

Because it reads only the run-directory contract, the same code serves ``tubedem run`` and
``postproc/report.py`` on any finished run: the axial stress against distance from the piston at
several times with the Janssen curve of the quasi-static friction wave (Hill & Kapila, section 4.2),
and a position-time map of the axial stress.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np


def read_profiles(path: str | Path) -> dict[str, np.ndarray]:
    """profiles.csv as arrays keyed by column name."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    return {name: data[:, k] for k, name in enumerate(header)}


def make_plots(run_dir: str | Path, summary: dict | None = None) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    if summary is None:
        summary = json.loads((run_dir / "summary.json").read_text())
    p = read_profiles(run_dir / "profiles.csv")
    steps = np.unique(p["step"])
    z = np.unique(p["z_m"])
    nf, ns = len(steps), len(z)
    sig = p["sigma_zz_pa"].reshape(nf, ns)
    t = p["time_s"].reshape(nf, ns)[:, 0]
    lid = summary["bed_length_m"]
    zp = lid - summary["piston_speed_m_s"] * t
    l_th, l_fit = summary["friction_length_theory_m"], summary["friction_length_fit_m"]
    out = []

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    chosen = sorted(set(np.linspace(nf // 2, nf - 1, 4).astype(int)))
    for k in chosen:
        x = zp[k] - z
        keep = (x > 0) & (sig[k] > 0)
        line, = ax.semilogy(1e3 * x[keep], sig[k][keep], "o", ms=3, label=f"DEM t = {1e3 * t[k]:.2f} ms")
        if np.isfinite(l_th) and keep.any():
            xx = np.linspace(0, x[keep].max(), 50)
            x0 = summary["fit_x_range_m"][0]
            s0 = np.interp(x0, x[keep][::-1], sig[k][keep][::-1])
            ax.semilogy(1e3 * xx, s0 * np.exp(-(xx - x0) / l_th), "-", color=line.get_color(), lw=1)
    ax.set_xlabel("distance from piston x (mm)")
    ax.set_ylabel("axial stress (Pa)")
    ax.set_title(f"{summary['scene']}: lines exp(-x/l), l = delta/(mu_w K) = {1e3 * l_th:.1f} mm; fit {1e3 * l_fit:.1f} mm",
                 fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.append(run_dir / "axial_stress_profiles.png")
    fig.savefig(out[-1], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    edges_t = np.concatenate([t, [t[-1] + (t[-1] - t[-2] if nf > 1 else 1.0)]])
    dz = z[1] - z[0] if ns > 1 else 1.0
    edges_z = np.concatenate([z - dz / 2, [z[-1] + dz / 2]])
    pos = np.where(sig > 0, sig, np.nan)
    mesh = ax.pcolormesh(1e3 * edges_t, 1e3 * edges_z, np.log10(pos).T, shading="flat", cmap="viridis")
    ax.plot(1e3 * t, 1e3 * zp, "w--", lw=1, label="piston")
    fig.colorbar(mesh, ax=ax, label="log10 axial stress (Pa)")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("z (mm)")
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    out.append(run_dir / "axial_stress_map.png")
    fig.savefig(out[-1], dpi=120)
    plt.close(fig)
    return out


def report_markdown(s: dict) -> str:
    pct = lambda x: f"{100 * x:+.1f}%"
    return "\n".join([
        f"# tubedem run: {s['scene']}",
        "",
        f"{s['n_particles']} grains of d = {1e3 * s['particle_diameter_m']:.3f} mm in a tube of "
        f"D = {1e3 * s['tube_diameter_m']:.2f} mm ({s['tube_over_particle_diameter']:.1f} d), bed "
        f"{1e3 * s['bed_length_m']:.1f} mm at phi0 = {s['phi0']:.4f}; mu_w = {s['mu_w']}, mu_p = {s['mu_p']}; "
        f"piston {s['piston_speed_m_s']} m/s (Mach {s['piston_mach']:.2g} against the bed's "
        f"{s['bed_wave_speed_m_s']:.0f} m/s wave speed).",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| lateral stress ratio K (wall normal / axial) | {s['K']:.3f} |",
        f"| mobilised wall friction tau_w / sigma_n | {s['mu_mobilised']:.3f} (mu_w = {s['mu_w']}) |",
        f"| friction length, fit | {1e3 * s['friction_length_fit_m']:.2f} mm |",
        f"| friction length, delta/(mu_w K) | {1e3 * s['friction_length_theory_m']:.2f} mm ({pct(s['friction_length_rel_error'])}) |",
        f"| friction length, delta/(mu_mob K) | {1e3 * s['friction_length_mobilised_m']:.2f} mm ({pct(s['friction_length_mobilised_rel_error'])}) |",
        f"| axial force balance residual | {s['force_balance_rel_error']:.2e} |",
        f"| time step | {s['timestep_s']:.3g} s = {s['timestep_over_rayleigh']:.2f} Rayleigh times |",
        f"| wall time per stage | " + ", ".join(f"{k} {v:.1f} s" for k, v in s["stage_wall_time_s"].items()) + " |",
        "",
        "![axial stress profiles](axial_stress_profiles.png)",
        "",
        "![axial stress map](axial_stress_map.png)",
        "",
    ])


def make_report(run_dir: str | Path, summary: dict | None = None) -> list[Path]:
    """The plots and ``report.md`` of a finished run."""
    run_dir = Path(run_dir)
    if summary is None:
        summary = json.loads((run_dir / "summary.json").read_text())
    out = make_plots(run_dir, summary)
    (run_dir / "report.md").write_text(report_markdown(summary))
    return out + [run_dir / "report.md"]
