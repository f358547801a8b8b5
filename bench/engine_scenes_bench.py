#!/usr/bin/env python3
"""Which scene runs on which engine: every scene of inputs/scenes and bench/scenes, stage by stage.

For each scene file: whether its piston stage renders on LAMMPS (tubedem.engines.lammps.check_scene,
the one line that refuses it otherwise), and which of its packing stages need LIGGGHTS: the pour
(packing.method 'pour'), the perturbation (every method but Menikoff & Kober's relaxation and
lattice, which are used as built, unless it has no speed or no length) and the preload. A scene runs end to end without LIGGGHTS (pip
alone) when its piston stage renders on LAMMPS and none of its packing stages needs LIGGGHTS. No
engine runs: this reads the scenes. Writes bench/ENGINE_SCENES.md and bench/engine_scenes.json.

Usage: .venv/bin/python bench/engine_scenes_bench.py
"""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from harness import portable, provenance, provenance_line, write_bench  # noqa: E402
from tubedem.engines.lammps import check_scene  # noqa: E402
from tubedem.errors import SceneError  # noqa: E402
from tubedem.run.packing_stages import UNPERTURBED_METHODS  # noqa: E402
from tubedem.scene import load  # noqa: E402


def scene_row(path: Path) -> dict:
    scene = load(path)
    try:
        check_scene(scene)
        refused = None
    except SceneError as exc:
        refused = str(exc)
    method = scene.packing.method
    perturbed = method not in UNPERTURBED_METHODS and scene.perturb.mean_free_paths > 0 and scene.perturb.speed_m_s > 0
    liggghts = [name for name, needed in (("pour", method == "pour"), ("perturbation", perturbed),
                                          ("preload", scene.preload.stress_pa > 0)) if needed]
    return {"scene": portable(path), "packing_method": method, "piston_on_lammps": refused is None,
            "lammps_refuses": refused, "stages_needing_liggghts": liggghts,
            "end_to_end_without_liggghts": refused is None and not liggghts}


def main() -> int:
    paths = sorted((ROOT / "inputs" / "scenes").glob("*.toml")) + sorted((ROOT / "bench" / "scenes").glob("*.toml"))
    rows = [scene_row(p) for p in paths]
    write_bench("engine_scenes", {"provenance": provenance(__file__, sys.argv[1:]), "scenes": rows}, report)
    return 0


def report(res) -> str:
    rows = res["scenes"]
    lines = ["# Which scene runs on which engine", "", provenance_line(res["provenance"]), "",
             "Every scene of inputs/scenes and bench/scenes. 'piston stage on LAMMPS': the LAMMPS stage renders it "
             "(otherwise the one line it refuses it with). 'Packing stages that need LIGGGHTS': the pour, the "
             "perturbation (every method but relaxation and lattice, used as built, unless perturb.speed_m_s or "
             "perturb.mean_free_paths is 0) and the preload. A scene with "
             "neither runs end to end with `pip install` alone. No engine runs: `bench/engine_scenes_bench.py` reads the "
             "scenes.", "",
             f"- {sum(r['piston_on_lammps'] for r in rows)} of {len(rows)} scenes' piston stages render on LAMMPS;",
             f"- {sum(r['end_to_end_without_liggghts'] for r in rows)} of {len(rows)} run end to end without LIGGGHTS.", "",
             "| scene | packing | piston stage on LAMMPS | packing stages that need LIGGGHTS | without LIGGGHTS |",
             "|---|---|---|---|---|"]
    for r in rows:
        piston = "yes" if r["piston_on_lammps"] else "refused: " + r["lammps_refuses"].replace("|", "/")
        lines.append(f"| {r['scene']} | {r['packing_method']} | {piston} | {', '.join(r['stages_needing_liggghts']) or '-'} | "
                     f"{'yes' if r['end_to_end_without_liggghts'] else 'no'} |")
    return "\n".join(lines + [""])


if __name__ == "__main__":
    raise SystemExit(main())
