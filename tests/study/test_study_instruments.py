"""The instruments in the accuracy-cost study: a run's readings and their cost become study metrics
and row columns, and the energy residual, 0 in every run of a dissipative scene, leaves the table."""
from __future__ import annotations

import math
import tomllib

import pytest

from helpers import SMALL_SCENE
from tubedem.scene import from_dict
from tubedem.study.accuracy import Point, RunRecord, aggregate, markdown_table
from tubedem.study.accuracy.runner import run_metrics


def summary(contact_step=0.3, replay=None, energy=0.0):
    stab = {"stable": True, "energy_residual_max": energy, "contact_step_max": contact_step,
            "cost_s": {"frame_instruments": 0.2, "contact_step": 0.01},
            "cost_over_piston_stage": {"frame_instruments": 0.02, "contact_step": 0.001}}
    if replay is not None:
        stab["step_halving_replay"] = {"error": replay}
        stab["cost_over_piston_stage"]["step_halving_replay"] = 0.3
    return {"n_particles": 1000, "processes": 1, "steps": {"piston": 1000}, "timestep_s": 1e-6,
            "piston_speed_m_s": 1.0, "stage_wall_time_s": {"piston": 10.0}, "friction_length_fit_m": 0.01,
            "friction_length_theory_m": 0.01, "friction_length_rel_error": 0.01, "delta_m": 0.0015,
            "stability": stab, "stable": True}


def test_run_metrics_carry_the_readings_and_the_instruments_cost():
    m = run_metrics(summary(contact_step=0.42, replay=0.003))
    assert m["contact_step_max"] == 0.42 and m["replay_error"] == 0.003
    assert m["instrument_cost_fraction"] == pytest.approx(0.32)       # the contact step is part of the frame instruments
    bare = run_metrics(summary())
    assert math.isnan(bare["replay_error"]) and bare["instrument_cost_fraction"] == pytest.approx(0.02)
    assert math.isnan(run_metrics({})["contact_step_max"])


def test_table_drops_an_energy_residual_that_is_zero_everywhere_and_shows_the_readings():
    base = from_dict(tomllib.loads(SMALL_SCENE), text=SMALL_SCENE)
    points = [Point("dt_fraction", v, [1]) for v in (0.1, 0.2)]

    def results(energy):
        return {("dt_fraction", v): {1: [RunRecord(f"{v}", 1, 0, "", True, sim_key=f"{v}",
                                                   metrics=run_metrics(summary(contact_step=2 * v, energy=energy)))]}
                for v in (0.1, 0.2)}
    rows = aggregate(points, results(0.0), base)
    assert [r["contact_step_max"] for r in rows] == pytest.approx([0.2, 0.4])
    head = markdown_table(rows).splitlines()[0]
    assert "energy residual" not in head and "contact step" in head and "instruments' cost" in head
    assert "replay difference" not in head                              # no run replayed
    assert "| 0.40 | 2.0% |" in markdown_table(rows)
    assert "energy residual" in markdown_table(aggregate(points, results(1e-3), base)).splitlines()[0]
