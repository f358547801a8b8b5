"""Bounds of the engine tests from bench/seeds.json (bench/seeds_bench.py): seeds other than the test's own.

``bounds(scene, quantity)`` is the 99% prediction interval of one more seed from the calibration
seeds of ``scene``, mean -+ t(0.995, n - 1) sd sqrt(1 + 1/n) (4.35 sd for six seeds), read from the
bench file at test time (not copied into the test). It refuses a scene whose seeds hold the tests'
own seed or number fewer than five: such a bound would pass its own seed by construction. (Mean -+
3 sd of six other seeds, tried first, failed the test's seed on three quantities of the 25: the
sd of six seeds underestimates the spread a new seed is drawn from.)
"""
from __future__ import annotations

import json
import math

from helpers import ROOT

TEST_SEED = 15485863        # the seed of the tests' scenes
SEEDS = json.loads((ROOT / "bench" / "seeds.json").read_text())


def stats(scene: str, quantity: str) -> dict:
    entry = SEEDS[scene]
    assert TEST_SEED not in entry["seeds"], f"bench/seeds.json {scene}: its seeds hold the tests' own"
    q = entry[quantity]
    assert q["n"] >= 5, f"bench/seeds.json {scene}.{quantity}: {q['n']} seeds, fewer than 5"
    return q


def bounds(scene: str, quantity: str, level: float = 0.99) -> tuple[float, float]:
    from scipy import stats as st

    q = stats(scene, quantity)
    n = q["n"]
    half = float(st.t.ppf(0.5 + level / 2, n - 1)) * q["sd"] * math.sqrt(1.0 + 1.0 / n)
    return q["mean"] - half, q["mean"] + half


def all_positive(scene: str, quantity: str) -> bool:
    return stats(scene, quantity)["min"] > 0
