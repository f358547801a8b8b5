"""The step-halving replay's comparison on hand-made logs and frames: the mean piston force over the
window from the block averages, the axial stress profiles at its end, and the larger difference."""
from __future__ import annotations

import numpy as np
import pytest

from tubedem.analysis.replay import compare_replay, mean_piston_force_n, stress_difference
from tubedem.geometry import CircularSection
from tubedem.io.dumps import Frame
from tubedem.io.logs import read_log

SECTION = CircularSection(0.004)


def log(steps, forces):
    rows = "\n".join(f"{s} 10 {f!r}" for s, f in zip(steps, forces))
    return read_log(f"LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0)\nStep Atoms Fp_blk\n{rows}\n"
                    f"Loop time of 1.0 on 1 procs for {steps[-1]} steps with 10 atoms\n")


def frame(step, szz):
    """Four grains on the axis, one per millimetre, with per-atom stress*volume szz (Pa m^3)."""
    n = len(szz)
    cols = {"id": np.arange(1.0, n + 1), "type": np.ones(n), "x": np.zeros(n), "y": np.zeros(n),
            "z": 0.5e-3 + 1e-3 * np.arange(n), "radius": np.full(n, 4e-4),
            **{f"c_virial[{k}]": np.zeros(n) for k in (1, 2, 4, 5, 6)}, "c_virial[3]": np.asarray(szz, float)}
    return Frame(step, None, np.array([[-1, 1], [-1, 1], [-1, 1]], float), cols)


def test_mean_piston_force_is_the_mean_of_the_blocks_inside_the_window():
    lg = log([100, 110, 120, 130, 140], [1.0, 2.0, 3.0, 4.0, 5.0])
    assert mean_piston_force_n(lg, 110, 130) == pytest.approx(3.5)       # blocks ending at 120 and 130
    assert np.isnan(mean_piston_force_n(lg, 140, 200))


def test_a_replay_that_agrees_reads_zero_and_one_that_does_not_reads_its_difference():
    run = log([100, 110, 120], [1.0, 2.0, 2.0])
    half = log([100, 105, 110, 115, 120, 125, 130, 135, 140], [1.0, 1.5, 2.5, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0])
    szz = [-4e-9, -3e-9, -2e-9, -1e-9]
    edges = np.linspace(0.0, 4e-3, 5)
    same = compare_replay(run, half, 100, 120, 140, frame(120, szz), frame(140, szz), SECTION, edges)
    assert same.piston_force_rel_diff == pytest.approx(0.0, abs=1e-12) and same.stress_rel_diff == 0.0
    assert same.error == pytest.approx(0.0, abs=1e-12)
    off = log([100, 105, 110, 115, 120, 125, 130, 135, 140], [1.0, 2.5, 2.5, 2.5, 2.5, 2.5, 2.5, 2.5, 2.5])
    worse = compare_replay(run, off, 100, 120, 140, frame(120, szz), frame(140, [2 * v for v in szz]), SECTION, edges)
    assert worse.piston_force_rel_diff == pytest.approx(0.5 / 2.5)
    assert worse.stress_rel_diff == pytest.approx(0.5)                   # every slice's stress halved
    assert worse.error == pytest.approx(0.5)


def test_no_per_atom_stress_compares_the_force_alone():
    bare = frame(120, [-1e-9] * 4)
    for k in range(1, 7):
        del bare.columns[f"c_virial[{k}]"]
    assert stress_difference(bare, bare, SECTION, np.linspace(0, 4e-3, 5)) is None
    run, half = log([100, 110], [1.0, 2.0]), log([100, 105, 110, 115, 120], [1.0, 2.0, 2.0, 2.2, 2.2])
    res = compare_replay(run, half, 100, 110, 120, bare, bare, SECTION, np.linspace(0, 4e-3, 5))
    assert res.stress_rel_diff is None and res.error == pytest.approx(res.piston_force_rel_diff) == pytest.approx(0.1 / 2.1)
