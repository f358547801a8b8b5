"""The accuracy-cost study: what each numerical knob buys and costs. Each knob (time step, stiffness
softening, section resolution, bed length, frames, slice width, packing seed) is swept on its own
around a base scene, the others held at the base scene's values; :func:`plan_study` builds and
validates every scene of the sweep before anything runs, and :func:`run_accuracy_study` runs each
point for several packing seeds (the seed-to-seed spread) and repeats (the median wall time),
scores it and writes study.csv, study_runs.csv, study.md, frontier.png (error against wall time,
Pareto points marked) and recommendation.json (the cheapest setting for 1, 5 and 10%
friction-length accuracy, its cost in CPU-seconds per thousand particles per millimetre of piston
travel). The wave-speed errors need a scene that tracks waves and are left out otherwise.
"""
from __future__ import annotations

import time
import tomllib
from pathlib import Path

from tubedem.scene import Scene, load
from tubedem.study.accuracy.aggregate import aggregate
from tubedem.study.accuracy.formats import value_text
from tubedem.study.accuracy.knobs import KNOBS, unknown_knob
from tubedem.study.accuracy.output import write_csv, write_markdown, write_recommendation, write_runs_csv
from tubedem.study.accuracy.plots import plot_frontier
from tubedem.study.accuracy.points import build_points
from tubedem.study.accuracy.recommend import mark_pareto, recommend
from tubedem.study.accuracy.runner import Runner


def plan_study(scene_path, knob_values: dict[str, list[float]] | None, seeds: int):
    """(base scene, points) of a sweep around ``scene_path`` (a scene file, or a loaded Scene), every scene
    validated; raises before anything runs."""
    base = scene_path if isinstance(scene_path, Scene) else load(scene_path)
    if knob_values is None:
        knob_values = {k: v.defaults(base) for k, v in KNOBS.items()}
    for name in knob_values:
        if name not in KNOBS:
            raise unknown_knob(name)
    return base, build_points(tomllib.loads(base.text), base, knob_values, seeds)


def run_accuracy_study(scene_path, knob_values: dict[str, list[float]] | None = None, *,
                       seeds: int = 2, repeats: int = 1, out: str | Path = "results/study",
                       keep_runs: bool = False, command: str = "", echo=None) -> dict:
    """Run the sweep and write the outputs; returns {"rows", "recommendation", "out", "meta"}.

    ``knob_values`` maps knob names to values (None: every knob at its default values). Raises
    :class:`StudyInputError` or :class:`tubedem.errors.SceneError` before running anything.
    """
    base, points = plan_study(scene_path, knob_values, seeds)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runner = Runner(out, keep_runs=keep_runs, echo=echo)
    t0 = time.perf_counter()
    results: dict = {}
    flat = []
    for p in points:
        results[(p.knob, p.value)] = {}
        for seed in p.seeds:
            recs = [runner.run(p.scenes[seed], seed, k, f"{p.knob} = {value_text(p.value)}") for k in range(repeats)]
            results[(p.knob, p.value)][seed] = recs
            flat += [(p.knob, p.value, r) for r in recs]
    rows = aggregate(points, results, base)
    mark_pareto(rows)
    rec = recommend(rows)
    seed_list = sorted({s for p in points for s in p.seeds})
    meta = {"scene": base.scene.name, "scene_file": str(base.source), "command": command or "(library call)",
            "seeds": seeds, "seed_list": seed_list, "repeats": repeats,
            "n_runs": len(runner.records), "study_wall_s": time.perf_counter() - t0}
    write_csv(rows, out / "study.csv")
    write_runs_csv(flat, out / "study_runs.csv")
    write_markdown(rows, rec, meta, out / "study.md")
    plot_frontier(rows, out / "frontier.png")
    write_recommendation(rec, meta, out / "recommendation.json")
    return {"rows": rows, "recommendation": rec, "out": out, "meta": meta}
