#!/usr/bin/env python3
"""What simulating only the called-for effects saves: time per step of the piston stage of the
default bed, for the minimal scene, the same bed with every effect on, and the default scene
writing every output at every step. All variants run on one packing, interleaved, repeated;
the ratios of median LIGGGHTS loop times are printed (and written to bench/effects.json).

Usage: .venv/bin/python bench/effects_bench.py [--steps 2000] [--repeats 3] [--processes 1]
"""
from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from tubedem.engines.liggghts import LaunchProfile, Liggghts, Stage  # noqa: E402
from tubedem.run.pipeline import Run  # noqa: E402
from tubedem.engines.render import render_stage  # noqa: E402
from tubedem.scene import from_dict  # noqa: E402
from tubedem.engines.stages import piston_values  # noqa: E402
from tubedem.io.atomic import json_text, write_json_atomic  # noqa: E402


def variant(base: dict, **edits) -> dict:
    d = json.loads(json.dumps(base))
    for path, value in edits.items():
        section, key = path.split("__")
        d.setdefault(section, {})[key] = value
    return d


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--processes", type=int, default=1)
    args = ap.parse_args()

    base = tomllib.loads((ROOT / "inputs/scenes/default.toml").read_text())
    variants = {
        "minimal": variant(base, friction__particle=0.0, friction__tube_wall=0.0, material__restitution=1.0,
                           output__stress_profiles=False, output__wall_stress_profiles=False,
                           output__velocity_profiles=False, output__friction_length_fit=False,
                           output__stability_checks=False),
        "default": base,
        "all_effects": variant(base, friction__piston=0.3, friction__end_plate=0.3,
                               physics__rolling_friction=0.05, physics__cohesion_energy_density_j_m3=1e3,
                               physics__gravity_in_piston_stage=True, output__wall_heating=True, output__vtk=True),
        "all_outputs_every_step": variant(base, output__wall_heating=True, output__vtk=True,
                                          output__frames=10**5),
    }
    work = Path(tempfile.mkdtemp(prefix="tubedem-bench-"))
    print(f"building the default packing in {work} ...", file=sys.stderr)
    run = Run(from_dict(base, text=""), work / "packing_run", progress=False, echo=lambda m: None)
    run.dir.prepare(run.scene)
    bed = run.packing()
    from tubedem.engines.stl import write_piston
    times: dict[str, list[float]] = {k: [] for k in variants}
    n_atoms = bed.n_particles
    for rep in range(args.repeats):
        for name, data in variants.items():
            scene = from_dict(data)
            d = work / f"{name}_{rep}"
            (d / "inputs").mkdir(parents=True)
            (d / "packing").mkdir()
            (d / "dumps").mkdir()
            (d / "vtk").mkdir()
            shutil.copy(work / "packing_run/packing/packing.data", d / "packing/packing.data")
            write_piston(d / "inputs/piston.stl", bed.lid_z_m, scene.section.half_extent_m)
            values, _, every = piston_values(scene, float(bed.radius_m.min()), float(bed.radius_m.max()))
            values.pop("target_force", None), values.pop("max_chunks", None)
            values["steps"] = args.steps
            if name == "all_outputs_every_step":
                values["dump_every"], values["thermo_every"] = 1, 1
            else:                       # 20 frames; thermo steps divide the frame interval
                values["dump_every"] = max(5, args.steps // 20)
                values["thermo_every"] = values["dump_every"] // 5
            stage = Stage("piston", "in.piston", {}, script_text=render_stage(scene, "piston", values))
            log = Liggghts(d, LaunchProfile(args.processes), progress=False).run(stage)
            times[name].append(log.loop_times_s[-1])
            print(f"  {name:<24} rep {rep}: {log.loop_times_s[-1]:.3f} s", file=sys.stderr)
    med = {k: statistics.median(v) for k, v in times.items()}
    ref = med["minimal"]
    result = {"n_atoms": n_atoms, "steps": args.steps, "processes": args.processes, "repeats": args.repeats,
              "median_loop_time_s": med,
              "time_per_step_us": {k: 1e6 * v / args.steps for k, v in med.items()},
              "ratio_to_minimal": {k: v / ref for k, v in med.items()}}
    write_json_atomic(ROOT / "bench" / "effects.json", result, indent=2)
    print(json_text(result, indent=2))
    shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
