"""The instruments on the 337-grain fault scene with the step-halving replay: a step of half a Rayleigh
time (let through by the override) is a quietly wrong run, stroke and wave speed off by a fifth with
every older instrument inside its limits, and must be flagged by name; a step of 0.15 must pass every
instrument with room to spare.

The run is driven as the pipeline will run it once the replay is hooked in before the measurements:
packing stages, piston stage, replay, measurements. The limits are the scene defaults, set in
bench/INSTRUMENTS.md from 5 packing seeds of each bench scene.
"""
from __future__ import annotations

import json

import pytest

from helpers import run_cli
from stability.test_hard_cases import merged, toml
from tubedem.run.measure import Measurements
from tubedem.run.pipeline import Run
from tubedem.run.piston import piston
from tubedem.run.probe import step_halving_replay
from tubedem.scene import from_dict

pytestmark = pytest.mark.liggghts


def fault_scene(dt_fraction: float, replay: bool = True) -> dict:
    return merged({"numerics": {"dt_fraction_rayleigh": dt_fraction, "allow_unsafe_timestep": True},
                         "perturb": {"speed_m_s": 0.0}, "output": {"step_halving_replay": replay}})


def run_with_replay(data: dict, out) -> dict:
    """Every stage, the replay between the piston stage and the measurements; summary.json's dict."""
    scene = from_dict(data, text=toml(data))
    run = Run(scene, out, progress=False, echo=lambda *a: None)
    run.dir.prepare(scene)
    bed = run.packing()
    result = piston(run.ctx, bed)
    replay = step_halving_replay(scene, out, bed, result)
    return Measurements(scene, out, bed, result, run.ctx.wall, run.ctx.steps, replay).analyse()


def test_half_a_rayleigh_time_is_flagged_by_the_contact_step_and_the_replay(tmp_path):
    summary = run_with_replay(fault_scene(0.5), tmp_path / "run")
    st = summary["stability"]
    assert st["stable"] is False and summary["stable"] is False
    assert {"contact_step", "step_halving_replay"} <= set(st["violations"])
    # the older instruments saw nothing: the run is quietly wrong, not blown up
    assert not {"energy", "momentum", "overlap", "containment", "finite"} & set(st["violations"])
    assert st["contact_step_max"] > st["limits"]["contact_step"]
    assert st["step_halving_replay"]["error"] > st["limits"]["replay_error"]
    # the command line names the instrument and exits 3
    path = tmp_path / "half.toml"
    path.write_text(toml(fault_scene(0.5, replay=False)))
    proc = run_cli("run", path, "--out", tmp_path / "cli")
    assert proc.returncode == 3, proc.stderr[-1500:]
    assert "contact_step from frame" in proc.stderr


def test_a_step_of_0_15_passes_every_instrument(tmp_path):
    summary = run_with_replay(fault_scene(0.15), tmp_path / "run")
    st, lim = summary["stability"], summary["stability"]["limits"]
    print(json.dumps({k: st[k] for k in ("energy_residual_max", "momentum_residual_max", "max_overlap_over_radius",
                                         "contact_step_max")} | {"replay": st["step_halving_replay"]["error"]}))
    assert st["stable"] is True and summary["stable"] is True and st["violations"] == {}
    assert st["energy_residual_max"] < lim["energy_residual"]
    assert st["momentum_residual_max"] < lim["momentum_residual"]
    assert st["max_overlap_over_radius"] < lim["max_overlap_over_radius"]
    assert st["contact_step_max"] < lim["contact_step"]
    assert st["step_halving_replay"]["error"] < lim["replay_error"]
    assert st["particles_lost"] == 0 and st["particles_outside_max"] == 0 and st["nonfinite_values_max"] == 0
    assert set(st["cost_over_piston_stage"]) == {"frame_instruments", "contact_step", "step_halving_replay"}
    assert "piston_replay" in summary["stage_wall_time_s"]
    assert not list((tmp_path / "run" / "restart").glob("*.restart"))     # the replay's restart file removed
