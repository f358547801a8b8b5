"""Benchmark of issue 4: geometric deposition + shrink against the LIGGGHTS pour of the same bed.

Builds n monodisperse spheres (default 100,000, d = 1 mm) in a circular tube of D = 20 d at
phi0 = 0.55 twice in one run, side by side: (1) tubedem.packing.deposition.deposit_and_shrink, pure
Python on one core; (2) the LIGGGHTS pour, ``liggghts -in inputs/in.pour`` run from the
repository root with -var overrides sized as the pipeline sizes its pour (insertion at 22% volume
fraction in a tall cylinder, soft grains, frictionless, restitution 0.3, time step 0.15 Rayleigh
times, until the rms speed is below 2 mm/s), followed by the same shrink to phi0 in Python. It
prints both times and their ratio, then (unless --skip-relax) times the overlap relaxation of
20,000 log-normal (sigma = 0.3) spheres and reports the largest overlap left. --json writes
the numbers. Usage (from the repository root):

    .venv/bin/python bench/packing_bench.py --n 20000 --phi0 0.50 --np 2 --json /tmp/bench.json
    .venv/bin/python bench/packing_bench.py --n 5000 --phi0 0.45 --skip-relax     # a quick check

At 100,000 grains the pour does not come to rest within hours (see bench/RESULTS.md); bound it
with --pour-max-time (simulated seconds), and the result says whether it was at rest.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from tubedem.packing.deposition import deposit_and_shrink  # noqa: E402
from tubedem.packing.distributions import LogNormal, Monodisperse  # noqa: E402
from tubedem.io.dumps import read_dump  # noqa: E402
from tubedem.geometry import CircularSection  # noqa: E402
from tubedem.packing.shrink import max_overlap_over_radius, pour_radius_m, shrink_to_solid_fraction, sphere_volume
from tubedem.engines.stages import next_prime
from tubedem.packing.relaxation import relax  # noqa: E402
from tubedem.timestep import rayleigh_time_s  # noqa: E402
from tubedem.io.atomic import write_json_atomic  # noqa: E402

# The pipeline's pour sizing (python/tubedem/stages.py); repeated here so that the bench does not
# depend on a scene file.
FILL_VOLUME_FRACTION = 0.22
POUR_DT_FRACTION = 0.15
POUR = {"youngs_modulus": 5e6, "poisson": 0.22, "restitution": 0.3, "density": 2500.0, "gravity": 9.81,
        "v_insert": 0.5, "v_rest": 0.002, "max_time_s": 4.0}


def declared_variables(script: Path) -> set[str]:
    return set(re.findall(r"^\s*variable\s+(\w+)\s+index\b", script.read_text(), flags=re.M))


def pour_values(section: CircularSection, n: int, d: float, phi0: float, out_dir: Path, seed: int,
                max_time_s: float = POUR["max_time_s"]) -> dict:
    r_pour = pour_radius_m(0.5 * d, phi0)
    r_fill = section.radius_m - 1.02 * r_pour
    fill_h = n * float(sphere_volume(r_pour)) / (math.pi * r_fill**2 * FILL_VOLUME_FRACTION)
    fill_lo = 1.5 * r_pour
    dt = POUR_DT_FRACTION * rayleigh_time_s(r_pour, POUR["density"], POUR["youngs_modulus"], POUR["poisson"])
    chunk = max(100, int(round(0.005 / dt)))
    a = next_prime(seed)
    b = next_prime(a + 1)
    return {"out_dir": str(out_dir), "tube_radius": section.radius_m, "box_half": 1.05 * section.radius_m,
            "box_height": fill_lo + fill_h + 3.0 * r_pour,
            "fill_z_lo": fill_lo, "fill_z_hi": fill_lo + fill_h, "n_particles": n, "radius": r_pour,
            "density": POUR["density"], "youngs_modulus": POUR["youngs_modulus"], "poisson": POUR["poisson"],
            "restitution": POUR["restitution"], "friction": 0.0, "mu_particle": 0.0, "mu_wall": 0.0,
            "mu_plate": 0.0, "mu_piston": 0.0, "dt": dt, "gravity": POUR["gravity"], "v_insert": POUR["v_insert"],
            "chunk_steps": chunk, "max_chunks": int(math.ceil(max_time_s / (chunk * dt))),
            "v_rest": POUR["v_rest"], "seed": a, "seed_template": b, "seed_distribution": next_prime(b + 1),
            "thermo_every": max(1, chunk // 4), "skin": 0.4 * r_pour}


def run_liggghts(section, n, d, phi0, np_procs, seed, keep: Path | None, max_time_s: float) -> dict:
    exe = shutil.which(os.environ.get("TUBEDEM_LIGGGHTS", "liggghts"))
    if exe is None:
        raise SystemExit("liggghts is not on PATH (make setup installs it); use --skip-liggghts")
    work = Path(tempfile.mkdtemp(prefix="tubedem_bench_pour_")) if keep is None else keep
    work.mkdir(parents=True, exist_ok=True)
    script = ROOT / "inputs" / "in.pour"
    values = pour_values(section, n, d, phi0, work, seed, max_time_s)
    declared = declared_variables(script)
    passed = {k: v for k, v in values.items() if k in declared}
    cmd = ([shutil.which("mpirun") or "mpirun", "--allow-run-as-root", "-np", str(np_procs)] if np_procs > 1 else [])
    cmd += [exe, "-in", "inputs/in.pour", "-screen", str(work / "screen.pour"), "-log", str(work / "log.pour")]
    for k, v in passed.items():
        cmd += ["-var", k, repr(v) if isinstance(v, float) else str(v)]
    (work / "command.txt").write_text(" ".join(cmd) + "\n")
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    t_pour = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu_pour = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    screen = (work / "screen.pour").read_text(errors="replace") if (work / "screen.pour").exists() else ""
    if proc.returncode != 0 or not (work / "poured.dump").exists():
        errors = [line for line in screen.splitlines() if line.startswith("ERROR")]
        raise SystemExit(f"LIGGGHTS pour failed ({errors[-1] if errors else proc.stderr[-500:]}); see {work}")
    m = re.search(r"pour ends at step (\d+) with rms speed (\S+)", screen)
    f = read_dump(work / "poured.dump")[-1]
    t1 = time.perf_counter()
    c1 = time.process_time()
    sh = shrink_to_solid_fraction(f["z"], f["radius"], section.area_m2, phi0)
    t_shrink = time.perf_counter() - t1
    c_shrink = time.process_time() - c1
    return {"pour_time_s": t_pour, "shrink_time_s": t_shrink, "total_time_s": t_pour + t_shrink,
            "pour_cpu_s": cpu_pour, "total_cpu_s": cpu_pour + c_shrink,
            "processes": np_procs, "steps": int(m.group(1)) if m else None,
            "rest_speed_m_s": float(m.group(2)) if m else None, "dt_s": values["dt"],
            "at_rest": bool(m) and float(m.group(2)) < POUR["v_rest"], "max_time_s": max_time_s,
            "simulated_time_s": int(m.group(1)) * values["dt"] if m else None,
            "poured_solid_fraction": sh.poured_solid_fraction, "shrink_factor": sh.factor,
            "diameter_after_shrink_m": float(2.0 * np.mean(sh.radius)),
            "max_overlap_over_radius": max_overlap_over_radius(f["x"], f["y"], f["z"], sh.radius),
            "n_particles": int(f.n_atoms), "work_dir": str(work), "command": " ".join(cmd)}


def run_deposition(section, n, d, phi0, seed) -> dict:
    t0 = time.perf_counter()
    c0 = time.process_time()
    p = deposit_and_shrink(section, Monodisperse(d), n, phi0, seed)
    t = time.perf_counter() - t0
    return {"total_time_s": t, "total_cpu_s": time.process_time() - c0,
            "deposited_solid_fraction": p.info["deposited_solid_fraction"],
            "solid_fraction": p.solid_fraction, "shrink_factor": p.info["shrink_factor"],
            "size_scale": p.info["size_scale"], "depositions": len(p.info["attempts"]),
            "steps": p.info["steps"], "unsettled": p.info["unsettled"],
            "diameter_after_shrink_m": float(np.mean(p.diameters_m)),
            "max_overlap_over_radius": max_overlap_over_radius(p.x, p.y, p.z, p.radii_m),
            "max_wall_overlap_over_radius": float(max(0.0, np.max(-section.wall_gap(p.x, p.y, p.radii_m) / p.radii_m)))}


def run_relaxation(n, d, ratio, phi0, seed) -> dict:
    section = CircularSection(ratio * d)
    t0 = time.perf_counter()
    p = relax(section, LogNormal(d, 0.3), n, phi0, seed)
    t = time.perf_counter() - t0
    rmin = float(p.radii_m.min())
    from tubedem.packing.stats import overlaps
    ov = overlaps(p)
    return {"n": n, "sigma": 0.3, "solid_fraction": p.solid_fraction, "time_s": t,
            "iterations": p.info["iterations"], "placement_time_s": p.info["placement_time_s"],
            "max_overlap_over_min_radius": ov["max_m"] / rmin,
            "max_overlap_over_pair_radius": ov["max_over_radius"],
            "max_wall_overlap_over_radius": ov["max_wall_over_radius"],
            "min_diameter_over_mean": 2.0 * rmin / float(np.mean(p.diameters_m))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=100_000, help="grains of the pour/deposition comparison")
    ap.add_argument("--diameter-m", type=float, default=1e-3)
    ap.add_argument("--tube-diameters", type=float, default=20.0, help="tube diameter in grain diameters")
    ap.add_argument("--phi0", type=float, default=0.55)
    ap.add_argument("--seed", type=int, default=32452867)
    ap.add_argument("--np", type=int, default=2, dest="np_procs", help="MPI processes of the LIGGGHTS pour")
    ap.add_argument("--pour-max-time", type=float, default=POUR["max_time_s"],
                    help="simulated time after which the LIGGGHTS pour stops even if not at rest (s)")
    ap.add_argument("--skip-liggghts", action="store_true")
    ap.add_argument("--skip-relax", action="store_true")
    ap.add_argument("--relax-n", type=int, default=20_000)
    ap.add_argument("--relax-phi0", type=float, default=0.60)
    ap.add_argument("--keep", type=Path, default=None, help="directory for the LIGGGHTS files (default: a temp dir)")
    ap.add_argument("--json", type=Path, default=None, help="write the numbers here")
    a = ap.parse_args(argv)
    d = a.diameter_m
    section = CircularSection(a.tube_diameters * d)
    out = {"n": a.n, "tube_diameter_over_d": a.tube_diameters, "phi0": a.phi0, "cpu_count": os.cpu_count(),
           "load_average_at_start": os.getloadavg()}
    print(f"bed: {a.n} spheres of d = {d:g} m in a tube of D = {a.tube_diameters:g} d, phi0 = {a.phi0}", flush=True)
    dep = run_deposition(section, a.n, d, a.phi0, a.seed)
    out["deposition"] = dep
    print(f"deposition + shrink (Python, 1 core): {dep['total_time_s']:.1f} s ({dep['total_cpu_s']:.1f} s CPU); deposited phi "
          f"{dep['deposited_solid_fraction']:.4f}, size scale {dep['size_scale']:.4f}, "
          f"max overlap {dep['max_overlap_over_radius']:.1e} r", flush=True)
    if not a.skip_liggghts:
        lg = run_liggghts(section, a.n, d, a.phi0, a.np_procs, a.seed, a.keep, a.pour_max_time)
        out["liggghts"] = lg
        out["ratio_liggghts_over_deposition"] = lg["total_time_s"] / dep["total_time_s"]
        out["cpu_ratio_liggghts_over_deposition"] = lg["total_cpu_s"] / dep["total_cpu_s"]
        print(f"LIGGGHTS pour ({a.np_procs} processes) + shrink: {lg['total_time_s']:.1f} s ({lg['total_cpu_s']:.1f} s CPU) "
              f"({lg['steps']} steps, {lg['simulated_time_s']:.3f} s simulated); poured phi "
              f"{lg['poured_solid_fraction']:.4f}; " + ("at rest" if lg["at_rest"] else
              f"NOT at rest after {lg['max_time_s']:g} s (rms speed {lg['rest_speed_m_s']:.3g} m/s)"), flush=True)
        print(f"ratio LIGGGHTS / deposition: {out['ratio_liggghts_over_deposition']:.1f} in wall time, "
              f"{out['cpu_ratio_liggghts_over_deposition']:.1f} in CPU time", flush=True)
    if not a.skip_relax:
        rel = run_relaxation(a.relax_n, d, a.tube_diameters, a.relax_phi0, a.seed)
        out["relaxation"] = rel
        print(f"relaxation of {rel['n']} log-normal (sigma 0.3) spheres at phi0 = {a.relax_phi0}: {rel['time_s']:.1f} s, "
              f"{rel['iterations']} iterations, max overlap {rel['max_overlap_over_min_radius']:.2e} of the "
              f"smallest radius", flush=True)
    out["load_average_at_end"] = os.getloadavg()
    if a.json:
        write_json_atomic(a.json, out, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
