#!/usr/bin/env python3
"""Run every benchmark of bench/ in turn (``make bench``); each prints its own ratios."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
BENCHES = [(name, []) for name in (
    "demo_bench.py", "effects_bench.py", "packing_bench.py", "accuracy_bench.py", "instruments_bench.py", "mobilisation_bench.py",
    "friction_bench.py", "seeds_bench.py", "hugoniot_bench.py", "law_rate_bench.py", "cell_law_bench.py",
    "shock_cell_bench.py", "scale_bench.py",
    "overhead_bench.py", "pour_bench.py", "regime_bench.py", "stress_bench.py", "profile_bench.py", "tuning_bench.py", "bitwise_bench.py", "mcrit_bench.py")] + [("engines_bench.py", ["--physics", "--throughput"])]

if __name__ == "__main__":
    rc = 0
    for name, args in BENCHES:
        if (HERE / name).exists():
            print(f"== {name}", flush=True)
            rc |= subprocess.call([sys.executable, str(HERE / name), *args, *sys.argv[1:]])
    sys.exit(rc)
