"""Running the scenes of an accuracy-cost study and what one run costs and measures. The
:class:`Runner` runs each distinct scene once per repeat into ``out/runs/<key>-r<repeat>`` (the key
from :mod:`tubedem.study.accuracy.identity`), reuses the runs an interrupted study finished, records the CPU
time its LIGGGHTS processes used, and turns a failed run into a result of the study rather than its
end; :func:`run_metrics` reads the cost (wall time, particle-steps per second, CPU-seconds per
thousand particles per millimetre of piston travel, the instruments' share of the piston stage), the
accuracy numbers and the instruments' readings of one run from its summary.json.
"""
from __future__ import annotations

import json
import math
import resource
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

from tubedem.io.atomic import as_number, write_json_atomic
from tubedem.run.pipeline import Run
from tubedem.study.accuracy.formats import signed_pct
from tubedem.study.accuracy.identity import identity_key, scene_key


def run_metrics(summary: dict, liggghts_cpu_s: float | None = None) -> dict:
    """The cost and accuracy numbers of one finished run, from its summary.json.

    ``liggghts_cpu_s`` is the CPU time the LIGGGHTS processes of the run used (all stages); over
    their wall time x processes it gives the CPU share, below 1 when other work shared the cores.
    """
    wall = summary.get("stage_wall_time_s", {})
    steps = summary.get("steps", {})
    n = summary.get("n_particles")
    w_piston = wall.get("piston")
    s_piston = steps.get("piston")
    dt, u = summary.get("timestep_s"), summary.get("piston_speed_m_s")
    procs = summary.get("processes") or 1
    travel = s_piston * dt * u if None not in (s_piston, dt, u) else None
    stab = summary.get("stability") or {}
    nan = float("nan")
    ok_p = bool(w_piston and s_piston and n and travel)
    engine_wall = sum(v for k, v in wall.items() if k != "analysis" and v is not None)
    # CPU-seconds of the piston stage: its wall time x processes, times the share of the cores the
    # run's LIGGGHTS processes actually got (1 on an idle machine; unknown: taken as 1)
    share = liggghts_cpu_s / (engine_wall * procs) if liggghts_cpu_s and engine_wall else 1.0
    return {
        "n_particles": n,
        "processes": procs,
        "steps_piston": s_piston,
        "timestep_s": dt,
        "piston_travel_m": travel,
        "wall_total_s": sum(v for v in wall.values() if v is not None),
        "wall_piston_s": w_piston if w_piston is not None else nan,
        "particle_steps_per_s": n * s_piston / w_piston if ok_p else nan,
        "cpu_s_per_kparticle_mm": w_piston * procs * min(share, 1.0) / (n / 1e3) / (travel * 1e3) if ok_p else nan,
        "liggghts_cpu_s": liggghts_cpu_s if liggghts_cpu_s is not None else nan,
        "cpu_share": share if liggghts_cpu_s else nan,
        "friction_length_fit_m": as_number(summary.get("friction_length_fit_m")),
        "friction_length_theory_m": as_number(summary.get("friction_length_theory_m")),
        "friction_length_rel_error": as_number(summary.get("friction_length_rel_error")),
        "delta_m": as_number(summary.get("delta_m")),
        "piston_stress_final_pa": as_number(summary.get("piston_stress_final_pa")),
        "wave_speed_m_s": as_number(summary.get("wave_speed_m_s")),
        "wave_sigma_zz_behind_pa": as_number(summary.get("wave_sigma_zz_behind_pa")),
        "energy_residual_max": stab.get("energy_residual_max") if stab.get("energy_residual_max") is not None else nan,
        "contact_step_max": as_number(stab.get("contact_step_max")),
        "replay_error": as_number((stab.get("step_halving_replay") or {}).get("error")),
        # the instruments' own time over the piston stage's: the frame instruments (the contact step is
        # part of them) and the replay's engine runs
        "instrument_cost_fraction": sum(v for k, v in stab["cost_over_piston_stage"].items() if k != "contact_step")
        if stab.get("cost_over_piston_stage") else nan,
        "stable": summary.get("stable"),
    }


@dataclass
class RunRecord:
    """One run of a scene: where it ran, whether it finished, its :func:`run_metrics`."""

    key: str
    seed: int
    repeat: int
    run_dir: str
    ok: bool
    error: str = ""
    metrics: dict = field(default_factory=dict)
    sim_key: str = ""


class Runner:
    """Runs scenes into ``out/runs/<key>-r<repeat>``, once per distinct scene, and resumes finished ones."""

    def __init__(self, out: Path, keep_runs: bool = False, echo=None):
        self.out = out
        self.keep_runs = keep_runs
        self.echo = echo or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self.records: dict[tuple[str, int], RunRecord] = {}
        self.finished: dict[tuple[str, int], Path] = {}      # runs of an earlier, interrupted study
        for stamp in sorted((out / "runs").glob("*-r*/study_scene.json")):
            d = stamp.parent
            if (d / "summary.json").is_file():
                key = identity_key(json.loads(stamp.read_text()))
                self.finished[(key, int(d.name.rsplit("-r", 1)[1]))] = d

    def run(self, scene, seed: int, repeat: int, label: str) -> RunRecord:
        key = scene_key(scene)
        if (key, repeat) in self.records:
            return self.records[(key, repeat)]
        d = self.finished.get((key, repeat), self.out / "runs" / f"{key}-r{repeat}")
        stamp, cpu_file = d / "study_scene.json", d / "study_cpu.json"
        if (key, repeat) in self.finished:
            cpu = json.loads(cpu_file.read_text())["liggghts_cpu_s"] if cpu_file.is_file() else None
            rec = RunRecord(key, seed, repeat, str(d), True,
                            metrics=run_metrics(json.loads((d / "summary.json").read_text()), cpu))
            self.echo(f"[study] {label} seed {seed} repeat {repeat + 1}: reused {d}")
        else:
            d.mkdir(parents=True, exist_ok=True)
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            try:
                summary = Run(scene, d, progress=False, echo=lambda *a, **k: None).execute()
            except KeyboardInterrupt:
                raise
            except Exception as exc:    # a failed point is a result of the study, not its end
                msg = " ".join(f"{exc.__class__.__name__}: {exc}".split())
                rec = RunRecord(key, seed, repeat, str(d), False, error=msg)
                self.echo(f"[study] {label} seed {seed} repeat {repeat + 1}: FAILED ({msg[:200]})")
            else:
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
                write_json_atomic(cpu_file, {"liggghts_cpu_s": cpu}, indent=None)
                write_json_atomic(stamp, scene.values, indent=None, sort_keys=True, default=repr)
                rec = RunRecord(key, seed, repeat, str(d), True, metrics=run_metrics(summary, cpu))
                m = rec.metrics
                physics = (f"Us {m['wave_speed_m_s']:.1f} m/s" if math.isfinite(m["wave_speed_m_s"])
                           else f"friction length error {signed_pct(m['friction_length_rel_error'])}")
                self.echo(f"[study] {label} seed {seed} repeat {repeat + 1}: {m['wall_total_s']:.1f} s "
                          f"(piston {m['wall_piston_s']:.1f} s), {m['n_particles']} grains, {physics}")
            if not self.keep_runs:
                for sub in ("dumps", "packing", "vtk"):
                    shutil.rmtree(d / sub, ignore_errors=True)
        rec.sim_key = scene_key(scene, simulation_only=True)
        self.records[(key, repeat)] = rec
        return rec
