#!/usr/bin/env python3
"""Is the same scene and seed the same bed on any machine? Each packing method packed with 1 and 2
MPI processes, and twice with 1, the files compared byte for byte.

For each ``packing.method`` (pour, deposition, relaxation, lattice) a small bed (6 mm tube, 1 mm
grains, about 300 grains) is packed by ``tubedem pack --np N``; the bed at phi0 before the LIGGGHTS
perturbation (packing/shrunk.data) and the bed the piston stage reads (packing/packing.data) are
compared between the runs, and, where they differ, by how much (the largest centre displacement over
the grain radius). Writes bench/bitwise.json and bench/BITWISE.md.

Usage: .venv/bin/python bench/bitwise_bench.py [--out results/bitwise]
"""
from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from harness import ROOT, provenance, provenance_line, write_bench

sys.path.insert(0, str(ROOT / "python"))
from tubedem.io.datafile import read_data  # noqa: E402

SCENE = """[scene]
name = "bitwise_{method}"
seed = 15485863

[material]
youngs_modulus_pa = 6.3e9

[friction]
particle = 0.5
tube_wall = 0.3

[tube]
diameter_m = 0.006

[bed]
particle_diameter_m = 0.001
length_m = 0.020
solid_fraction = {phi}

[packing]
method = "{method}"

[piston]
speed_m_s = 0.1
stroke_m = 0.002
"""
# the lattice and the deposition do not reach the pour's density in a 6 d tube
METHODS = {"pour": 0.55, "deposition": 0.45, "relaxation": 0.55, "lattice": 0.35}


def pack(scene: Path, out: Path, np_: int) -> Path:
    if out.exists():
        shutil.rmtree(out)
    proc = subprocess.run([str(ROOT / ".venv" / "bin" / "tubedem"), "pack", str(scene), "--out", str(out), "--np", str(np_)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"bitwise_bench: tubedem pack {scene.name} --np {np_} failed: {proc.stderr.strip()[-300:]}")
    return out / "packing"


def compare(a: Path, b: Path, name: str) -> dict:
    same = (a / name).read_bytes() == (b / name).read_bytes()
    out = {"identical": same}
    if not same:
        da, db = read_data(a / name), read_data(b / name)
        if len(da["id"]) == len(db["id"]):
            ia, ib = np.argsort(da["id"]), np.argsort(db["id"])
            d = np.sqrt(sum((np.asarray(da[k])[ia] - np.asarray(db[k])[ib]) ** 2 for k in ("x", "y", "z")))
            out["max_shift_over_radius"] = float(np.max(d / np.asarray(da["radius"])[ia]))
        else:
            out["grains"] = [len(da["id"]), len(db["id"])]
    return out


def report(res: dict) -> str:
    lines = ["# The same bed on any machine? Packings byte for byte across process counts", "",
             f"Measured by `bench/bitwise_bench.py` ({provenance_line(res['provenance'])}): a bed of about 300 grains "
             "(6 mm tube, 1 mm grains) packed by `tubedem pack --np N` with each method; the bed at phi0 before the "
             "LIGGGHTS perturbation (shrunk.data) and the bed the piston stage reads (packing.data).", "",
             "| method | phi0 | shrunk.data, 1 vs 2 processes | packing.data, 1 vs 2 processes | packing.data, 1 vs 1 again |",
             "|---|---|---|---|---|"]

    def cell(c):
        if c["identical"]:
            return "identical"
        if "max_shift_over_radius" in c:
            return f"differs (largest shift {c['max_shift_over_radius']:.2g} r)"
        return f"differs ({c['grains'][0]} against {c['grains'][1]} grains)"
    for m, r in res["methods"].items():
        lines.append(f"| {m} | {r['phi0']} | {cell(r['shrunk_np1_np2'])} | {cell(r['packing_np1_np2'])} | "
                     f"{cell(r['packing_np1_np1'])} |")
    lines += ["", "Relaxation and lattice beds are built in Python and used as built (no perturbation), the same bytes "
              "for any process count. The deposited bed is built in Python and perturbed by LIGGGHTS; in this loose "
              "bed the perturbation gave the same bytes on 1 and 2 processes. The pour does not: its poured "
              "geometry already differs (shrunk.data), as LIGGGHTS integrates the pour's collisions with a domain "
              "decomposition of its own, and a granular bed is chaotic. One process count on one machine repeats "
              "every bed. `numerics.processes = 0` fixes the count by the bed's size (2 from 1,500 grains, else 1), "
              "never by the machine, so a poured scene and seed give one bed wherever it runs with that count and "
              "the same LIGGGHTS build; another build or CPU may round differently (not measured here).", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "results" / "bitwise"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    methods = {}
    for m, phi in METHODS.items():
        scene = out / f"{m}.toml"
        scene.write_text(SCENE.format(method=m, phi=phi))
        a, b, c = (pack(scene, out / f"{m}_{tag}", n) for tag, n in (("np1", 1), ("np2", 2), ("np1_again", 1)))
        methods[m] = {"phi0": phi, "shrunk_np1_np2": compare(a, b, "shrunk.data"),
                      "packing_np1_np2": compare(a, b, "packing.data"), "packing_np1_np1": compare(a, c, "packing.data")}
        print(f"{m}: {methods[m]}", file=sys.stderr, flush=True)
    res = {"provenance": provenance(__file__, sys.argv[1:] if argv is None else argv), "methods": methods}
    write_bench("bitwise", res, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
