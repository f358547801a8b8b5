#!/usr/bin/env python3
"""Which stress: the engine's full stress/atom against the contact virial plus the kinetic part about the slice's mean flow.

Runs inputs/scenes/zero_friction_shock.toml (a 20 m/s shock into a frictionless glass bed), then its
piston stage again by hand from a copy of the run directory with one line more, ``compute full all
stress/atom`` (LIGGGHTS' default keywords: virial + m v v with each grain's full velocity), dumped
beside the virial columns tubedem uses. On the same frames it measures:

- that the engine's kinetic term is m v v with the full velocity: |S_full - S_virial + m v v| over |S_full|;
- that an older run's full stress with the mean flow taken out (tubedem.analysis.grain_stress) gives
  the slice stresses of the virial path to round-off;
- the share of the full axial stress behind the front that is the mean flow's flux rho u^2, frame by
  frame, against up/Us (with mass conservation rho1 (Us - up) = rho0 Us, the flux rho1 up^2 is
  up/(Us - up) of rho0 Us up, so its share of the full stress is up/Us);
- the momentum jump condition before and after: (sigma - rho_s phi0 Us up)/sigma with either stress.

Writes bench/STRESS.md and bench/stress.json.

Usage: .venv/bin/python bench/stress_bench.py [--out DIR] [--reuse]
"""
from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

import tubedem  # noqa: E402
from tubedem.analysis.slices import SliceAverager  # noqa: E402
from tubedem.analysis.waves import WaveTracker  # noqa: E402
from tubedem.geometry import PistonMotion  # noqa: E402
from tubedem.io.dumps import Frame, frame_files, iter_dumps  # noqa: E402
from tubedem.io.atomic import write_json_atomic  # noqa: E402

SCENE = ROOT / "inputs" / "scenes" / "zero_friction_shock.toml"
AXES = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def both_stresses(run: Path, copy: Path) -> None:
    """The run's piston stage again in ``copy``, dumping the engine's full stress beside the virial."""
    shutil.rmtree(copy, ignore_errors=True)
    copy.mkdir(parents=True)
    for name in ("inputs", "packing"):
        shutil.copytree(run / name, copy / name)
    (copy / "dumps").mkdir()
    (copy / "logs").mkdir()
    script = (copy / "inputs" / "in.piston").read_text()
    extra = " " + " ".join(f"c_full[{k}]" for k in range(1, 7))
    lines = []
    for line in script.splitlines():
        if line.startswith("dump ") and "c_virial[6]" in line:
            line += extra
        elif line.startswith("dump_modify ") and "format" in line:
            line = line[:-1] + " %.17g" * 6 + '"'
        lines.append(line)
        if line.startswith("include inputs/inc.stress"):
            lines.append("compute full all stress/atom")
    (copy / "inputs" / "in.piston").write_text("\n".join(lines) + "\n")
    subprocess.run(["sh", str(copy / "inputs" / "run_piston.sh")], check=True, stdout=subprocess.DEVNULL)


def legacy(frame: Frame) -> Frame:
    """The frame as an older run holds it: the full stress under the name c_stress, no virial."""
    cols = {k: v for k, v in frame.columns.items() if not k.startswith(("c_virial", "c_full"))}
    cols.update({f"c_stress[{k}]": frame[f"c_full[{k}]"] for k in range(1, 7)})
    return Frame(timestep=frame.timestep, time_s=frame.time_s, box=frame.box, columns=cols)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "results" / "stress"))
    ap.add_argument("--reuse", action="store_true", help="keep a finished run in --out")
    args = ap.parse_args()
    out = Path(args.out)
    run = out / "zero_friction_shock"
    if not (args.reuse and (run / "summary.json").is_file()):
        subprocess.run([str(ROOT / ".venv" / "bin" / "tubedem"), "run", str(SCENE), "--out", str(run), "--overwrite"],
                       check=True, stdout=subprocess.DEVNULL)
    copy = out / "both_stresses"
    both_stresses(run, copy)
    r = tubedem.open_run(run)
    s = r.summary
    edges = r.slice_edges_m
    ke_err, slice_err = 0.0, 0.0
    new_frames, old_frames = [], []
    for f in iter_dumps(frame_files(copy / "dumps")):
        m = f["mass"]
        v = [f[c] for c in ("vx", "vy", "vz")]
        scale = max(float(np.max(np.abs(f[f"c_full[{k}]"]))) for k in range(1, 7)) or 1.0
        for k, (a, b) in enumerate(AXES, start=1):
            ke_err = max(ke_err, float(np.max(np.abs(f[f"c_full[{k}]"] - f[f"c_virial[{k}]"] + m * v[a] * v[b]))) / scale)
        new_frames.append(f)
        old_frames.append(legacy(f))
    new = SliceAverager(r.section, edges, time_per_step_s=r.dt_s).run(new_frames).results
    old = SliceAverager(r.section, edges, time_per_step_s=r.dt_s).run(old_frames).results
    for key in ("sigma_zz_pa", "sigma_rr_pa", "pressure_pa"):
        sc = float(np.nanmax(np.abs(new[key]))) or 1.0
        slice_err = max(slice_err, float(np.nanmax(np.abs(new[key] - old[key]))) / sc)
    # the full stress the engine's default keywords give, slice by slice: the new one plus the mean flow's flux
    full_zz = new.sigma_zz_pa + new.mean_flow_flux_pa
    z_p = PistonMotion.of_run(s).face_z_m(new.timesteps)
    lid = float(edges[-1])
    d = s["particle_diameter_m"]
    exclude = 2.0 * max(float(np.diff(edges)[0]), d)
    tracker = WaveTracker(new, z_p, lid, exclude_m=exclude).run(new.profiles())
    w = tracker.results
    shares = []
    for k in np.nonzero(w.used)[0]:
        x = z_p[k] - new.z_centres_m
        front = w.front_m[k] - (lid - z_p[k])
        behind = (x >= exclude) & (x <= front - exclude) & (new.edges_m[1:] <= z_p[k])
        if behind.any():
            shares.append(float(np.median(new.mean_flow_flux_pa[k][behind]) / np.median(full_zz[k][behind])))
    us, up = s["wave_speed_m_s"], s["wave_particle_velocity_m_s"]
    rho0_us_up = s["density_kg_m3"] * s["phi0"] * us * up
    sig_new = s["wave_sigma_zz_behind_pa"]
    sig_old = sig_new + s["wave_mean_flow_flux_behind_pa"]
    result = {
        "scene": s["scene"], "n_particles": s["n_particles"], "frames": len(new_frames),
        "engine_kinetic_term_rel_error_max": ke_err,
        "legacy_path_slice_stress_rel_diff_max": slice_err,
        "mean_flow_share_of_full_stress_behind": {"min": min(shares), "max": max(shares), "median": float(np.median(shares)),
                                                  "frames": len(shares)},
        "up_over_us": up / us,
        "wave_speed_m_s": us, "wave_particle_velocity_m_s": up,
        "sigma_zz_behind_pa": {"contact_and_kinetic_about_mean": sig_new, "full_stress_atom": sig_old},
        "momentum_residual": {"contact_and_kinetic_about_mean": (sig_new - rho0_us_up) / sig_new,
                              "full_stress_atom": (sig_old - rho0_us_up) / sig_old},
        "piston_stage_wall_s": s["stage_wall_time_s"].get("piston"),
    }
    write_json_atomic(ROOT / "bench" / "stress.json", result, indent=1)
    sh = result["mean_flow_share_of_full_stress_behind"]
    lines = [
        "# Which stress: contact virial plus the kinetic part about the mean flow", "",
        f"Measured by `bench/stress_bench.py` on `inputs/scenes/zero_friction_shock.toml` ({s['n_particles']} glass "
        f"grains, a 20 m/s piston, frictionless walls; {len(new_frames)} frames): its piston stage run a second time "
        "with LIGGGHTS' `compute stress/atom` at its default keywords dumped beside the `stress/atom virial` columns "
        "tubedem uses (docs/theory.md 2.2).", "",
        "| quantity | value |", "|---|---|",
        f"| engine's kinetic term against m v v with the full velocity, largest difference over the largest stress | {ke_err:.1e} |",
        f"| older runs' full stress with the mean flow removed, against the virial path (slice stresses, largest difference over the largest) | {slice_err:.1e} |",
        f"| mean flow's share rho u^2 of the full axial stress behind the front, frame by frame ({sh['frames']} frames) | "
        f"{sh['min']:.3f} - {sh['max']:.3f} (median {sh['median']:.3f}) |",
        f"| up/Us of the run | {up / us:.3f} |",
        f"| sigma_zz behind the front, contact + kinetic about the mean (MPa) | {1e-6 * sig_new:.3f} |",
        f"| the same with the engine's full stress (MPa; the old value) | {1e-6 * sig_old:.3f} |",
        f"| rho_s phi0 Us up (MPa) | {1e-6 * rho0_us_up:.3f} |",
        f"| momentum residual (sigma - rho_s phi0 Us up)/sigma, after / before | "
        f"{result['momentum_residual']['contact_and_kinetic_about_mean']:+.3f} / {result['momentum_residual']['full_stress_atom']:+.3f} |",
        "",
        "The engine's default stress carries m v v with each grain's full velocity, so behind a front moving the bed at "
        "up it counts the mean flow's momentum flux rho u^2, which no contact holds and which the momentum jump "
        "condition already counts on its other side. tubedem dumps the virial alone and forms the kinetic part about "
        "each slice's mass-weighted mean velocity (the cells' about each cell's), from the dumped masses and "
        "velocities: the same numbers as the engine's full stress less the mean flow (second row), and the mean "
        "flow's flux kept as a column of its own (profiles.csv `mean_flow_flux_pa`). LIGGGHTS' undocumented "
        "`fix ave/euler` also removes the mean velocity, but on its own cubic cells, not the tube's slices with their "
        "exact spherical-cap weights.",
    ]
    (ROOT / "bench" / "STRESS.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
