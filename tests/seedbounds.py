"""Bounds of the engine tests from bench/seeds.json (bench/seeds_bench.py): seeds other than the test's own.

``bounds(scene, quantity)`` is the mean -+ 3 sd of ``quantity`` over the calibration seeds of
``scene``, read from the bench file at test time (not copied into the test). It refuses a scene
whose seeds hold the tests' own seed or number fewer than five: such a bound would pass its own
seed by construction.
"""
from __future__ import annotations

import json

from conftest import ROOT

TEST_SEED = 15485863        # the seed of the tests' scenes
SEEDS = json.loads((ROOT / "bench" / "seeds.json").read_text())


def stats(scene: str, quantity: str) -> dict:
    entry = SEEDS[scene]
    assert TEST_SEED not in entry["seeds"], f"bench/seeds.json {scene}: its seeds hold the tests' own"
    q = entry[quantity]
    assert q["n"] >= 5, f"bench/seeds.json {scene}.{quantity}: {q['n']} seeds, fewer than 5"
    return q


def bounds(scene: str, quantity: str, k: float = 3.0) -> tuple[float, float]:
    q = stats(scene, quantity)
    return q["mean"] - k * q["sd"], q["mean"] + k * q["sd"]


def all_positive(scene: str, quantity: str) -> bool:
    return stats(scene, quantity)["min"] > 0
