#!/usr/bin/env python3
"""What `make demo` shows: the default scene run once, its digest and its axial-stress figure.

Runs inputs/scenes/default.toml (3,300 beads, D = 10 d, mu_w = 0.3, a piston at 0.1 m/s to 1 MPa) through
``tubedem.run_scene`` into results/demo, and writes bench/demo.json (the digest `tubedem run` prints:
K, mu_mob, the friction lengths with their 95% intervals and the error's parts, the stability
verdict, the stages' wall times on this machine), bench/DEMO.md, and the run's
axial_stress_profiles.png as bench/figures/demo_axial_stress_profiles.png (the README's picture).
A finished run in --out is reused unless --fresh.

Usage: .venv/bin/python bench/demo_bench.py [--out results/demo] [--fresh]
"""
from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from harness import ROOT, provenance, provenance_line

sys.path.insert(0, str(ROOT / "python"))

import tubedem  # noqa: E402
from tubedem.cli.main import run_digest  # noqa: E402
from tubedem.io.atomic import write_json_atomic  # noqa: E402

SCENE = ROOT / "inputs" / "scenes" / "default.toml"


def digest_of(summary: dict) -> dict:
    """`tubedem run`'s digest, and what the README's paragraph on the demo also quotes."""
    d = run_digest(summary)
    for k in ("piston_stress_final_pa", "bed_wave_speed_m_s", "dynamic_stress_ratio"):
        d[k] = summary.get(k)
    d["stage_wall_time_s"] = summary.get("stage_wall_time_s")
    return d


def report(d: dict, prov: dict) -> str:
    ci = lambda k: f"{1e3 * d[k][0]:.1f}-{1e3 * d[k][1]:.1f} mm"      # noqa: E731
    parts = d["friction_error_parts"]
    walls = d["stage_wall_time_s"]
    return "\n".join([
        "# The demo: the default scene, one run", "",
        f"Measured by `bench/demo_bench.py` ({provenance_line(prov)}): "
        "`inputs/scenes/default.toml`, 3,300 glass-like beads (d = 1 mm, E = 6.3 GPa) in a 10 mm tube, a 40 mm bed "
        "at phi0 = 0.55, mu_w = 0.3, mu_p = 0.5, a frictionless piston at 0.1 m/s until its stress passes 1 MPa. "
        "One seed (the scene's); the seed spread of the same numbers is in SEEDS.md (`demo`).", "",
        "| quantity | value | 95% interval |", "|---|---|---|",
        f"| K (wall normal / axial stress) | {d['K']:.3f} | {d['K_ci95'][0]:.3f}-{d['K_ci95'][1]:.3f} |",
        f"| mu_mob (wall shear / wall normal) | {d['mu_mobilised']:.3f} | {d['mu_mobilised_ci95'][0]:.3f}-{d['mu_mobilised_ci95'][1]:.3f} |",
        f"| friction length, fit | {1e3 * d['friction_length_fit_m']:.1f} mm | {ci('friction_length_fit_ci95_m')} |",
        f"| delta/(mu_w K) | {1e3 * d['friction_length_theory_m']:.1f} mm | {ci('friction_length_theory_ci95_m')} |",
        f"| fit / theory - 1 | {d['friction_length_rel_error']:+.1%} | - |",
        "", f"The error's parts (ln of fit over theory): mobilisation {parts['mobilisation']:+.3f}, K non-uniformity "
        f"{parts['K_non_uniformity']:+.3f}, slab balance {parts['slab_balance']:+.3f}; dominant: {d['friction_error_dominant']}. "
        f"Final piston stress {1e-6 * d['piston_stress_final_pa']:.2f} MPa; the bed's wave speed from the last quarter "
        f"of the stroke {d['bed_wave_speed_m_s']:.0f} m/s, so a piston Mach number of {d['piston_mach']:.1e} and a dynamic "
        f"stress rho c u_p of {d['dynamic_stress_ratio']:.1%} of the piston stress; "
        f"stable: {d.get('stable')}, largest overlap {d.get('max_overlap_over_radius', float('nan')):.3f} of a radius.", "",
        "Stage wall times of this run: " + ", ".join(f"{k} {v:.1f} s" for k, v in walls.items() if v is not None)
        + ". They are a timing only on a machine that ran nothing else meanwhile; bench/overhead_bench.py times the "
        "demo's stages side by side (overhead.json).", "",
        "![axial stress against the distance from the piston](figures/demo_axial_stress_profiles.png)", ""])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "results" / "demo"))
    ap.add_argument("--fresh", action="store_true", help="run again even if --out holds a finished run")
    args = ap.parse_args()
    out = Path(args.out)
    if args.fresh or not (out / "summary.json").is_file():
        run = tubedem.run_scene(SCENE, out, overwrite=True, echo=lambda m, **k: print(m, file=sys.stderr))
    else:
        run = tubedem.open_run(out)
    d = digest_of(run.summary)
    prov = provenance(__file__, sys.argv[1:])
    write_json_atomic(ROOT / "bench" / "demo.json", {"provenance": prov, "scene": "inputs/scenes/default.toml",
                                                     "seed": run.scene.scene.seed, "digest": d}, indent=1)
    shutil.copy(out / "axial_stress_profiles.png", ROOT / "bench" / "figures" / "demo_axial_stress_profiles.png")
    (ROOT / "bench" / "DEMO.md").write_text(report(d, prov))
    print((ROOT / "bench" / "DEMO.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
