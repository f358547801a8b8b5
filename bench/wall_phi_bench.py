#!/usr/bin/env python3
"""Does the wall friction a bed mobilises grow with its solid fraction, as Hill & Kapila's phi/phi0 has it?

Hill & Kapila (section 2) weight the wall friction by phi/phi0, tau = mu_w (phi/phi0) sigma_n: from a bed
at 0.45 compacted to 0.55 the friction per unit wall stress would rise by 22%. A DEM wall contact
follows Coulomb's law, tau = mu_w sigma_n at every contact that slides, whatever the packing. Around
bench/scenes/wall_phi.toml (a loose bed at phi0 = 0.45, mu_w = 0.3, pressed to 1 MPa while it slides
along the wall), --seeds packing seeds through the sweep machinery. From every frame's slices that
slide (|v_z| above a share of the piston speed: a tenth, and half for the slices that move with the
piston; the wall loaded; two grain diameters clear of the piston and the end plate) the slices are
binned by phi (0.01 wide); per bin the mobilised ratio is sum(wall shear) / sum(wall normal) / mu_w.
Per seed the exponent n of ratio ~ phi^n, a weighted line in log-log over the bins: n = 1 is Hill &
Kapila's weighting, n = 0 Coulomb's. Writes bench/WALL_PHI.md and bench/wall_phi.json.

Usage: .venv/bin/python bench/wall_phi_bench.py [--seeds 3] [--jobs 1] [--out results/wall_phi]
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

import tubedem  # noqa: E402
from harness import mean_sd, provenance, provenance_line, write_bench  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402

SCENE = ROOT / "bench" / "scenes" / "wall_phi.toml"
BIN = 0.01                 # width of a phi bin
SLIDINGS = (0.1, 0.5)      # |v_z| over the piston speed above which a slice slides along the wall
LOADED = 0.02              # wall normal stress over the frame's largest, above which a slice counts


def bins_of_run(run_dir: Path, sliding: float) -> dict:
    """phi bin centre -> (sum wall shear, sum wall normal, slices) over the run's loaded slices that slide
    faster than ``sliding`` times the piston speed."""
    run = tubedem.open_run(run_dir)
    p, s = run.profiles, run.summary
    d, u, mu_w = s["particle_diameter_m"], s["piston_speed_m_s"], s["mu_w"]
    out: dict = {}
    for f in range(p.n_frames):
        x = run.piston_z_m[f] - p.z_m
        wn, ws, vz, phi = p.wall_normal_pa[f], p.wall_shear_pa[f], p.vz_m_s[f], p.solid_fraction[f]
        if not np.isfinite(wn).any() or np.nanmax(wn) <= 0:
            continue
        ok = ((x >= 2 * d) & (p.z_m >= 2 * d) & np.isfinite(wn) & np.isfinite(ws) & np.isfinite(vz)
              & (wn > LOADED * np.nanmax(wn)) & (np.abs(vz) > sliding * u))
        for b, sh, nn in zip(np.round(phi[ok] / BIN) * BIN, ws[ok], wn[ok]):
            key = round(float(b), 4)
            a = out.setdefault(key, [0.0, 0.0, 0])
            a[0] += float(sh)
            a[1] += float(nn)
            a[2] += 1
    return {"mu_w": mu_w, "phi0": s["phi0"], "bins": {k: v for k, v in sorted(out.items())}}


def fit_seed(b: dict, min_slices: int) -> dict | None:
    """The exponent n of ratio ~ phi^n: a line in log-log over the bins with at least ``min_slices`` slices,
    weighted by the square root of their wall load."""
    rows = [(phi, sh / nn / b["mu_w"], nn) for phi, (sh, nn, n) in b["bins"].items() if n >= min_slices and nn > 0]
    rows = [r for r in rows if r[1] > 0]
    if len(rows) < 3:
        return None
    phi, ratio, w = (np.array(v) for v in zip(*rows))
    n, c = np.polyfit(np.log(phi), np.log(ratio), 1, w=np.sqrt(w / w.max()))
    return {"exponent": float(n), "phi_range": [float(phi.min()), float(phi.max())],
            "ratio_by_phi": {f"{p:.2f}": float(r) for p, r in zip(phi, ratio)}}


def summary_of(fits: list[float]) -> dict:
    m, sd = mean_sd(fits)
    n = len(fits)
    if m is None:
        raise SystemExit("wall_phi_bench: no seed gave three phi bins to fit; see the runs under --out")
    from scipy import stats

    half = float(stats.t.ppf(0.975, n - 1)) * sd / math.sqrt(n) if n >= 2 else math.nan
    return {"mean": m, "sd": sd, "ci95": [m - half, m + half] if n >= 2 else None, "n": n}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--min-slices", type=int, default=20, help="slices a phi bin needs to enter a seed's fit (default 20)")
    ap.add_argument("--out", default=str(ROOT / "results" / "wall_phi"))
    args = ap.parse_args()
    out = Path(args.out)
    done = Sweep(plan(SCENE, {"friction.tube_wall": [0.3]}, args.seeds), out).run(
        jobs=args.jobs, echo=lambda m: print(m, file=sys.stderr))
    finished = [p for p in done if p.status in ("done", "skipped") and (p.summary or {}).get("stable") is not False]
    by_sliding = {}
    for sliding in SLIDINGS:
        runs = [(p.seed, bins_of_run(out / "runs" / p.label, sliding)) for p in finished]
        fits = [(seed, fit_seed(b, args.min_slices)) for seed, b in runs]
        fits = [(seed, f) for seed, f in fits if f is not None]
        by_sliding[f"{sliding:g}"] = {"per_seed": [{"seed": seed, **f} for seed, f in fits],
                                      "exponent": summary_of([f["exponent"] for _, f in fits]),
                                      "bins": {str(seed): {f"{k:.2f}": v for k, v in b["bins"].items()} for seed, b in runs}}
    result = {"provenance": provenance(__file__, sys.argv[1:]), "scene": str(SCENE.relative_to(ROOT)),
              "seeds": [p.seed for p in finished], "left_out": [p.label for p in done if p not in finished],
              "bin": BIN, "loaded_share": LOADED, "min_slices": args.min_slices, "by_sliding": by_sliding,
              "hill_kapila_exponent": 1.0, "coulomb_exponent": 0.0}
    write_bench("wall_phi", result, report)
    return 0


def report(r: dict) -> str:
    lines = ["# Wall friction against the solid fraction: Hill & Kapila's phi/phi0 or Coulomb's", "",
             provenance_line(r["provenance"]), "",
             f"`bench/wall_phi_bench.py` around `{r['scene']}`: a loose bed (phi0 = 0.45, glass at 6.3 GPa, D = 8 d, "
             "mu_w = 0.3) pressed at 0.5 m/s to 1 MPa while it slides along the wall. Every frame's sliding slices "
             f"(|v_z| above the share of the piston speed each table names, wall normal above {r['loaded_share']:g} of the "
             f"frame's largest, two diameters clear of the piston and the end plate) are binned by phi ({r['bin']:g} wide); "
             "per bin the mobilised ratio is sum(wall shear) / sum(wall normal) / mu_w. Per seed the exponent n of "
             f"ratio ~ phi^n, a line in log-log weighted by the bins' wall load, over the bins with at least {r['min_slices']} "
             "slices: Hill & Kapila's tau = mu_w (phi/phi0) sigma_n has n = 1 (a 22% rise from 0.45 to 0.55), Coulomb's "
             "tau = mu_w sigma_n at every sliding contact n = 0."]
    for sliding, b in r["by_sliding"].items():
        e = b["exponent"]
        lines += ["", f"## Slices sliding faster than {sliding} of the piston speed", "",
                  "| seed | phi range of the bins | n | mu_mob / mu_w by phi bin |", "|---|---|---|---|"]
        for s in b["per_seed"]:
            lines.append(f"| {s['seed']} | {s['phi_range'][0]:.2f}-{s['phi_range'][1]:.2f} | {s['exponent']:.2f} | "
                         + ", ".join(f"{k}: {v:.3f}" for k, v in s["ratio_by_phi"].items()) + " |")
        ci = e["ci95"]
        lines += ["", f"n over {e['n']} seeds: {e['mean']:.2f} ± {e['sd']:.2f}"
                  + (f" [95% {ci[0]:.2f}, {ci[1]:.2f}]" if ci else "") + " (Hill & Kapila 1, Coulomb 0)."]
    if r["left_out"]:
        lines += ["", "Left out: " + ", ".join(r["left_out"])]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
