"""Figures of a finished run, made from the run directory's files alone (profiles.csv, summary.json).

Because it reads only the run-directory contract, the same code serves ``tubedem run`` and
``postproc/report.py`` on any finished run: the axial stress against distance from the piston at
several times with the Janssen curve of the quasi-static friction wave (Hill & Kapila, section 4.2),
and a position-time map of the axial stress. A directory read from disk (``tubedem report DIR``)
that is not a finished run (no or invalid summary.json, missing keys, missing or malformed
profiles.csv) is a :class:`~tubedem.errors.UserInputError` naming the file, never a traceback.
"""
from __future__ import annotations

import csv
import warnings
from pathlib import Path

import numpy as np

from tubedem.analysis.grain_stress import DEFINITIONS
from tubedem.errors import UserInputError
from tubedem.geometry import PistonMotion
from tubedem.io.atomic import as_number
from tubedem.io.summary import read_summary as _read_summary

# the summary entries the report reads
REPORT_KEYS = ("scene", "n_particles", "particle_diameter_m", "tube_diameter_m", "tube_over_particle_diameter",
               "bed_length_m", "phi0", "mu_w", "mu_p", "piston_speed_m_s", "stage_wall_time_s")


def read_profiles(path: str | Path) -> dict[str, np.ndarray]:
    """profiles.csv as arrays keyed by column name; UserInputError naming the file when it is not one."""
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        header, data = rows[0], np.array(rows[1:], dtype=float)
        if data.ndim != 2 or data.shape[1] != len(header) or not {"step", "time_s", "z_m"} <= set(header):
            raise ValueError("not one number per column of step, time_s, z_m, ...")
    except FileNotFoundError:
        raise UserInputError(f"{path}: not found (not a finished run)") from None
    except (OSError, UnicodeDecodeError, ValueError, IndexError) as exc:
        raise UserInputError(f"{path}: not the profiles of a run ({exc.__class__.__name__})") from None
    return {name: data[:, k] for k, name in enumerate(header)}


def read_summary(run_dir: Path) -> dict:
    """summary.json of a finished run, with the entries the report reads (:func:`tubedem.io.summary.read_summary`)."""
    return _read_summary(run_dir, required=REPORT_KEYS)


def make_plots(run_dir: str | Path, summary: dict | None = None) -> list[Path]:
    """Profiles against distance from the piston at several times (axial stress with the Janssen
    curves when the run has them, else solid fraction) and their position-time map."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    if summary is None:
        summary = read_summary(run_dir)
    p = read_profiles(run_dir / "profiles.csv")
    stress = "sigma_zz_pa" in p
    col, label, name = (("sigma_zz_pa", "axial stress (Pa)", "axial_stress") if stress
                        else ("solid_fraction", "solid fraction", "solid_fraction"))
    steps = np.unique(p["step"])
    z = np.unique(p["z_m"])
    nf, ns = len(steps), len(z)
    val = p[col].reshape(nf, ns)
    t = p["time_s"].reshape(nf, ns)[:, 0]
    zp = PistonMotion.of_run(summary).face_z_m(steps)
    l_th = summary.get("friction_length_theory_m")
    out = []

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    plot = ax.semilogy if stress else ax.plot
    for k in sorted(set(np.linspace(nf // 2, nf - 1, 4).astype(int))):
        x = zp[k] - z
        keep = (x > 0) & (val[k] > 0)
        line, = plot(1e3 * x[keep], val[k][keep], "o", ms=3, label=f"DEM t = {1e3 * t[k]:.2f} ms")
        if stress and l_th and np.isfinite(l_th) and keep.any():
            xx = np.linspace(0, x[keep].max(), 50)
            x0 = summary["fit_x_range_m"][0]
            s0 = np.interp(x0, x[keep][::-1], val[k][keep][::-1])
            ax.semilogy(1e3 * xx, s0 * np.exp(-(xx - x0) / l_th), "-", color=line.get_color(), lw=1)
    ax.set_xlabel("distance from piston x (mm)")
    ax.set_ylabel(label)
    title = summary["scene"]
    if stress and l_th:
        title += (f": lines exp(-x/l), l = delta/(mu_w K) = {1e3 * l_th:.1f} mm; "
                  f"fit {1e3 * as_number(summary.get('friction_length_fit_m')):.1f} mm")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.append(run_dir / f"{name}_profiles.png")
    fig.savefig(out[-1], dpi=120)
    plt.close(fig)

    if "K" in p and "fit_frames" in summary:
        out.append(_plot_ratios(run_dir, summary, p["K"].reshape(nf, ns), p["mu_mobilised"].reshape(nf, ns), zp, z))

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    edges_t = np.concatenate([t, [t[-1] + (t[-1] - t[-2] if nf > 1 else 1.0)]])
    dz = z[1] - z[0] if ns > 1 else 1.0
    edges_z = np.concatenate([z - dz / 2, [z[-1] + dz / 2]])
    shown = np.log10(np.where(val > 0, val, np.nan)) if stress else np.where(val > 0, val, np.nan)
    mesh = ax.pcolormesh(1e3 * edges_t, 1e3 * edges_z, shown.T, shading="flat", cmap="viridis")
    ax.plot(1e3 * t, 1e3 * zp, "w--", lw=1, label="piston")
    fig.colorbar(mesh, ax=ax, label=("log10 " if stress else "") + label)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("z (mm)")
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    out.append(run_dir / f"{name}_map.png")
    fig.savefig(out[-1], dpi=120)
    plt.close(fig)
    return out


def _plot_ratios(run_dir: Path, s: dict, k_map, mu_map, zp, z) -> Path:
    """K(x) and mu_mob(x) over the fit frames (frame means), with the fit's values, mu_w and the slope
    of K against x: the uniformity and the sliding the theory assumes (Hill & Kapila section 4.2)."""
    import matplotlib.pyplot as plt

    n = int(s["fit_frames"])
    x = np.mean(zp[-n:, None] - z[None, :], axis=0)
    lo, hi = s["fit_x_range_m"]
    keep = (x >= lo - 1e-12) & (x <= hi + 1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)        # slices outside every frame's window
        k_x, mu_x = np.nanmean(k_map[-n:], axis=0), np.nanmean(mu_map[-n:], axis=0)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    a1.plot(1e3 * x[keep], k_x[keep], "o", ms=3, label="per slice")
    k, (k_lo, k_hi) = as_number(s["K"]), map(as_number, s["K_ci95"])       # null: not measured
    a1.axhline(k, color="k", lw=1, label=f"K = {k:.3f}, 95% [{k_lo:.3f}, {k_hi:.3f}]")
    slope, (s_lo, s_hi) = as_number(s["K_slope_per_m"]), map(as_number, s["K_slope_ci95_per_m"])
    xx = x[keep]
    if xx.size and np.isfinite(slope):
        mid = xx.mean()
        a1.plot(1e3 * xx, np.nanmean(k_x[keep]) + slope * (xx - mid), "--", lw=1,
                label=f"dK/dx = {1e-3 * slope:+.4f} /mm, 95% [{1e-3 * s_lo:+.4f}, {1e-3 * s_hi:+.4f}]")
    a1.set_ylabel("K = sigma_n / sigma_zz")
    a1.legend(fontsize=7)
    a2.plot(1e3 * x[keep], mu_x[keep], "o", ms=3, label="per slice")
    mu = as_number(s["mu_mobilised"])
    a2.axhline(mu, color="k", lw=1, label=f"mu_mob = {mu:.3f}")
    a2.axhline(s["mu_w"], color="r", lw=1, ls=":", label=f"mu_w = {s['mu_w']}")
    a2.set_ylabel("mu_mob = tau_w / sigma_n")
    a2.set_xlabel("distance from piston x (mm)")
    a2.legend(fontsize=7)
    a1.set_title(f"{s['scene']}: wall stress ratios over the last {n} frame(s)", fontsize=9)
    fig.tight_layout()
    path = run_dir / "friction_ratios.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


PART_NAMES = {"mobilisation": "mobilisation", "K_non_uniformity": "K non-uniformity", "slab_balance": "slab balance"}
PART_WORDS = {"mobilisation": "the wall not sliding (mu_mob below mu_w)",
              "K_non_uniformity": "K varying along the bed", "slab_balance": "the slab balance not closing"}


def _error_sentence(s: dict) -> str | None:
    """One sentence on which part of the error against delta/(mu_w K) dominates."""
    parts, dom = s.get("friction_error_parts"), s.get("friction_error_dominant")
    if not parts or dom not in parts:
        return None
    parts = {k: as_number(v) for k, v in parts.items()}
    others = ", ".join(f"{PART_NAMES[k]} {parts[k]:+.3f}" for k in PART_WORDS if k != dom)
    return (f"The error against delta/(mu_w K), ln(l_fit/l_theory) = {parts['total']:+.3f}, is mostly "
            f"{PART_WORDS[dom]} ({parts[dom]:+.3f}; {others}).")


def report_markdown(s: dict, plots: list[Path]) -> str:
    def row(label, key, fmt="{:.4g}", scale=1.0, unit="", ci=None):
        v = s.get(key)
        if not isinstance(v, (int, float)):
            return None
        text = f"{fmt.format(scale * v)}{unit}"
        interval = s.get(ci) if ci else None
        if interval and all(isinstance(b, (int, float)) and np.isfinite(b) for b in interval):
            text += f", 95% [{fmt.format(scale * interval[0])}, {fmt.format(scale * interval[1])}]"
        return f"| {label} | {text} |"

    sec = s.get("tube_section", {"kind": "circle"})
    shape = ("a circular tube of D" if sec["kind"] == "circle"
             else f"a {1e3 * sec['width_x_m']:.2f} x {1e3 * sec['width_y_m']:.2f} mm rectangular tube of 4A/P")
    head = (f"{s['n_particles']} grains of d = {1e3 * s['particle_diameter_m']:.3f} mm in {shape} "
            f"= {1e3 * s['tube_diameter_m']:.2f} mm ({s['tube_over_particle_diameter']:.1f} d), bed "
            f"{1e3 * s['bed_length_m']:.1f} mm at phi0 = {s['phi0']:.4f}; mu_w = {s['mu_w']}, mu_p = {s['mu_p']}; "
            f"piston {s['piston_speed_m_s']} m/s.")
    rows = [
        row("lateral stress ratio K (wall normal / axial)", "K", "{:.3f}", ci="K_ci95"),
        row("mobilised wall friction tau_w / sigma_n", "mu_mobilised", "{:.3f}", ci="mu_mobilised_ci95"),
        row("friction length, fit (mm)", "friction_length_fit_m", "{:.2f}", 1e3, ci="friction_length_fit_ci95_m"),
        row("friction length, delta/(mu_w K) (mm)", "friction_length_theory_m", "{:.2f}", 1e3,
            ci="friction_length_theory_ci95_m"),
        row("relative error against delta/(mu_w K)", "friction_length_rel_error", "{:+.1%}"),
        row("relative error against delta/(mu_mob K)", "friction_length_mobilised_rel_error", "{:+.1%}"),
        row("bed wave speed at the final load (m/s)", "bed_wave_speed_m_s", "{:.0f}"),
        row("piston Mach number against it", "piston_mach", "{:.2g}"),
        row("axial force balance residual", "force_balance_rel_error", "{:.2e}"),
        row("wave speed Us, front at half the plateau pressure (m/s)", "wave_speed_m_s", "{:.1f}"),
        row("Us from mass balance with the measured phi ahead/behind (m/s)", "wave_speed_mass_balance_m_s", "{:.1f}"),
        row("axial stress behind the front (MPa)", "wave_sigma_zz_behind_pa", "{:.3g}", 1e-6),
        row("rho_s phi_ahead Us u_p, momentum balance (MPa)", "wave_sigma_momentum_balance_pa", "{:.3g}", 1e-6),
        row("solid fraction ahead of the front", "wave_solid_fraction_ahead", "{:.3f}"),
        row("solid fraction behind the front", "wave_solid_fraction_behind", "{:.3f}"),
        row("wave thickness 10-90% (mm)", "wave_thickness_m", "{:.2f}", 1e3),
        row("growth of that thickness (m/s; 0 for a steady front)", "wave_thickness_growth_m_s", "{:.2f}"),
        row("momentum balance across a plane ahead of the piston (1: the stress carries the momentum)",
            "wave_stress_over_momentum_rate", "{:.4f}"),
        row("wall temperature rise, largest (K)", "wall_temperature_rise_max_k", "{:.3g}"),
        row("time step (s)", "timestep_s", "{:.3g}"),
        row("time step / Rayleigh time", "timestep_over_rayleigh", "{:.3f}"),
    ]
    ws = s.get("wave_structure") or {}
    if ws:
        t = ws.get("transverse_velocity", {})
        rows += [f"| (sigma_zz - p)/p behind the front | {ws['szz_minus_p_over_p_behind']:.3f} |"
                 if ws.get("szz_minus_p_over_p_behind") is not None else None,
                 f"| transverse velocity at the front: sd (m/s), KS D against a normal | "
                 f"{as_number(t.get('component_sd_m_s')):.3g}, {as_number(t['ks_normal_statistic']):.3f} |"
                 if "ks_normal_statistic" in t else None,
                 f"| axial momentum turned sideways at the front | {ws['sideways_momentum_share_front']:.3f} |"
                 if ws.get("sideways_momentum_share_front") is not None else None]
    walls = ", ".join(f"{k} {v:.1f} s" for k, v in s["stage_wall_time_s"].items() if v is not None)
    lines = [f"# tubedem run: {s['scene']}", "", head, "", "| quantity | value |", "|---|---|",
             *[r for r in rows if r], f"| wall time per stage | {walls} |", "",
             *([f"Stresses: {DEFINITIONS[s['stress_definition']]}.", ""] if s.get("stress_definition") in DEFINITIONS else []),
             *([_error_sentence(s), ""] if _error_sentence(s) else []),
             "Effects on in the piston stage: " + ", ".join(f"{k} ({v})" for k, v in s.get("effects", {}).items()), ""]
    lines += [f"![{p.stem}]({p.name})\n" for p in plots]
    return "\n".join(lines)


def make_report(run_dir: str | Path, summary: dict | None = None) -> list[Path]:
    """The plots and ``report.md`` of a finished run; without ``summary``, of the run directory on disk,
    whose files, when they are not what a run writes, give a UserInputError naming them."""
    run_dir = Path(run_dir)
    if summary is not None:
        return _report(run_dir, summary)
    summary = read_summary(run_dir)
    try:
        return _report(run_dir, summary)
    except UserInputError:
        raise
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise UserInputError(f"run directory {run_dir}: summary.json and profiles.csv are not those of one run "
                             f"({exc.__class__.__name__}: {' '.join(str(exc).split())[:200]})") from None


def _bed_picture(run_dir: Path, summary: dict) -> list[Path]:
    """bed_cut.png: the last frame cut through the axis (analysis/bedplot.py), when the frames are there."""
    from tubedem.analysis.bedplot import plot_bed_cut
    from tubedem.io.dumps import DumpError, frame_files, read_dump

    files = frame_files(run_dir / "dumps") if (run_dir / "dumps").is_dir() else []
    if not files:
        return []
    try:
        frame = read_dump(files[-1])[-1]
    except (DumpError, OSError):
        return []
    face = PistonMotion.of_run(summary).face_z_m(frame.timestep)
    return [plot_bed_cut(frame, run_dir / "bed_cut.png", piston_z_m=float(face), density_kg_m3=summary.get("density_kg_m3"),
                         title=f"{summary['scene']}: the bed cut through its axis, last frame (step {frame.timestep})")]


def _report(run_dir: Path, summary: dict) -> list[Path]:
    out = make_plots(run_dir, summary) + _bed_picture(run_dir, summary)
    for name in ("wave_front.png", "wave_structure.png"):      # written by the wave tracking of the run
        if (run_dir / name).is_file():
            out.append(run_dir / name)
    (run_dir / "report.md").write_text(report_markdown(summary, out))
    return out + [run_dir / "report.md"]
