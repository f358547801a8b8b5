"""The points of an accuracy-cost sweep: each (knob, value) with one validated scene per packing
seed. A point's scenes are the base scene's TOML dictionary with the knob's value (and the seed)
written in, put through :func:`tubedem.scene.from_dict` and the pour's own sizing checks, so a value
the schema or the pour refuses is refused here, naming the option, before anything runs;
:func:`tubedem.scenetext.toml_text` writes such a dictionary back as a scene file.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field

from tubedem.engines.stages import pour_values
from tubedem.errors import SceneError
from tubedem.scene import from_dict
from tubedem.scenetext import SEED_STEP, set_key, toml_text
from tubedem.study.accuracy.knobs import KNOBS, StudyInputError


@dataclass
class Point:
    """One knob value of the sweep, the packing seeds it is run for and their scenes."""

    knob: str
    value: float
    seeds: list[int]
    scenes: dict = field(default_factory=dict)      # seed -> Scene


def build_points(base_raw: dict, base, knob_values: dict[str, list[float]], n_seeds: int) -> list[Point]:
    """Every (knob, value) point with its validated scenes, one per seed; raises StudyInputError."""
    seeds = [base.scene.seed + SEED_STEP * k for k in range(n_seeds)]
    points = []
    for name, values in knob_values.items():
        knob = KNOBS[name]
        for v in values:
            knob.check(base, v)
            p = Point(name, v, [int(v)] if name == "seed" else list(seeds))
            for seed in p.seeds:
                d = copy.deepcopy(base_raw)
                knob.apply(d, base, v)
                if name != "seed":
                    set_key(d, "scene.seed", seed)
                try:
                    sc = from_dict(d, source=base.source, text=toml_text(d))
                    pour_values(sc)          # the pour's own checks (a tube too narrow to pour into)
                except SceneError as exc:
                    raise StudyInputError(f"--values {v:g} for --knob {name} is refused by the scene: {exc}") from None
                p.scenes[seed] = sc
            points.append(p)
    return points
