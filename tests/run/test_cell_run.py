"""The uniaxial-strain cell on LIGGGHTS: exact kinematics, and the law and its rate effect within the bench's seeds.

Two cells of the Hugoniot bed's grains (bench/scenes/hugoniot_long.toml) at its phi ahead, seed 7,
at 50 and 500 1/s. The bounds come from bench/cell_law.json, made by bench/cell_law_bench.py from
five other seeds (101-105): the 99% prediction interval of one more seed, mean +- t(0.995, n-1) sd
sqrt(1 + 1/n) (4.6 sd sqrt(1.2) for five seeds; three sd of five seeds would fail a good seed one
time in fifty), for the solid fraction at 5 MPa, the wall's lateral ratio at 10 MPa and the
compaction kept after unloading, and for the paired difference of phi at 5 MPa between the two
rates, which every seed has positive (a slower strain packs the bed denser at the same stress), so
its bound is also one-sided at zero.
"""
import json
import math

import numpy as np
import pytest

from helpers import ROOT, run_cli
from tubedem.run.cell import read_cell
from tubedem.study.law import on_grid

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]
SEED = 7
BENCH = json.loads((ROOT / "bench" / "cell_law.json").read_text())
PHI0 = BENCH["solid_fraction_initial"]


def per_seed(rate: float, key: str) -> np.ndarray:
    row = next(r for r in BENCH["table"] if r["strain_rate_per_s"] == rate)
    vals = [v[key] for s, v in row["per_seed"].items() if int(s) != SEED and v[key] is not None]
    assert len(vals) >= 5
    return np.asarray(vals, float)


def bound(v: np.ndarray) -> tuple[float, float]:
    from scipy import stats

    half = float(stats.t.ppf(0.995, v.size - 1) * v.std(ddof=1) * math.sqrt(1.0 + 1.0 / v.size))
    return float(v.mean()) - half, float(v.mean()) + half


@pytest.fixture(scope="module")
def cells(tmp_path_factory):
    out = {}
    for rate in (50.0, 500.0):
        d = tmp_path_factory.mktemp("cell") / f"rate_{rate:g}"
        proc = run_cli("cell", ROOT / "bench" / "scenes" / "hugoniot_long.toml", "--rate", rate, "--seed", SEED,
                       "--solid-fraction", PHI0, "--out", d)
        assert proc.returncode == 0, proc.stderr[-3000:]
        out[rate] = read_cell(d)
    return out


def at_stress(cell, col, s_pa):
    """``col`` of the loading branch at axial stress ``s_pa`` (NaN outside it: the cell must reach it)."""
    return float(on_grid(cell["load"]["sigma_zz_pa"], cell["load"][col], np.array([s_pa]))[0])


def phi_at(cell, s_pa):
    return at_stress(cell, "solid_fraction", s_pa)


def test_the_cell_strains_the_bed_uniaxially_as_its_box(cells):
    for c in cells.values():
        for branch in ("load", "unload"):
            b = c[branch]
            assert np.allclose(b["solid_fraction"], PHI0 / (1.0 - b["strain"]), rtol=1e-9)
        # the rate: the strain grows by the engineering rate times the time, from the first step
        lo = c["load"]
        slope = np.polyfit(lo["time_s"], lo["strain"], 1)[0]
        assert slope == pytest.approx(c["strain_rate_per_s"], rel=1e-6)
        assert c["top_sigma_zz_pa"] >= 1.5e7 and c["points_loading"] >= 50 and c["points_unloading"] >= 10


def test_the_law_lies_within_the_bench_seeds(cells):
    for rate, c in cells.items():
        lo, hi = bound(per_seed(rate, "phi_at_5e6"))
        assert lo <= phi_at(c, 5e6) <= hi, rate
        lateral = at_stress(c, "lateral_ratio", 1e7)
        lo, hi = bound(per_seed(rate, "lateral_ratio_at_1e7"))
        assert lo <= lateral <= hi, rate
        phi_top = float(c["load"]["solid_fraction"].max())
        kept = (float(c["unload"]["solid_fraction"][-1]) - PHI0) / (phi_top - PHI0)
        lo, hi = bound(per_seed(rate, "compaction_kept"))
        assert lo <= kept <= hi, rate


def test_a_slower_strain_packs_the_bed_denser_at_the_same_stress(cells):
    slow, fast = per_seed(50.0, "phi_at_5e6"), per_seed(500.0, "phi_at_5e6")
    diff = slow - fast                                # paired by seed
    assert np.all(diff > 0)
    lo, hi = bound(diff)
    got = phi_at(cells[50.0], 5e6) - phi_at(cells[500.0], 5e6)
    assert max(lo, 0.0) < got <= hi
    assert math.isfinite(got)
