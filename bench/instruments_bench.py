#!/usr/bin/env python3
"""The stability instruments against the time step (issue 14): which runs each instrument flags.

Four small scenes, each bed built once and reused (the same ``packing/packing.data`` in every run of
a scene): the default bed (glass at E/10, D = 8 d, 25 d, 1 MPa, the friction length fitted), a fast
piston (20 m/s into glass at 63 GPa, Us tracked), a stiff bed (glass at 63 GPa, 0.5 m/s, 1 MPa) and
the 337-grain fault scene of tests/stability. Each piston stage runs at 0.05 to 1.5 Rayleigh times
(``numerics.allow_unsafe_timestep``) and at 0.0505 (a chaos reference: another trajectory of the
accuracy of 0.05), with the default instruments and the step-halving replay; the candidates not
chosen are measured beside them (the elastic probe: one frame past the stroke with damping and
friction off; the quasi-static force balance; kinetic over elastic energy; the output a per-contact
dissipation would need). Five packing seeds per scene at 0.05, 0.35 and 0.5 (and 1.5 for the fault
scene) give the spread the limits are set against; costs are measured at 0.15, where a run without
the replay checks that the replay leaves the run unchanged.

Writes bench/INSTRUMENTS.md; every number in it comes from this script. About 12 minutes on 2 cores.
Usage: .venv/bin/python bench/instruments_bench.py [--out DIR] [--seeds 5] [--fresh]
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import shutil
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from tubedem.analysis.contact_step import frame_contacts  # noqa: E402
from tubedem.analysis.stability import MAX_CONTACT_STEP, GrainMaterial, InstrumentAnalysis, StabilitySetup  # noqa: E402
from tubedem.engines.stages import piston_dt  # noqa: E402
from tubedem.errors import TubedemError  # noqa: E402
from tubedem.io.dumps import read_dump  # noqa: E402
from tubedem.run.context import RunContext  # noqa: E402
from tubedem.run.measure import Measurements  # noqa: E402
from tubedem.run.pipeline import Run  # noqa: E402
from tubedem.run.piston import piston  # noqa: E402
from tubedem.run.probe import replay_window, step_halving_replay  # noqa: E402
from tubedem.run.rundir import RunDir  # noqa: E402
from tubedem.scene import from_dict  # noqa: E402
from tubedem.scenetext import toml_text  # noqa: E402
from tubedem.io.atomic import write_json_atomic  # noqa: E402

GLASS_SOFT = {"density_kg_m3": 2500.0, "youngs_modulus_pa": 6.3e9, "poisson_ratio": 0.22, "restitution": 0.5}
FAULT = {"scene": {"name": "fault", "seed": 15485863}, "material": GLASS_SOFT,
         "friction": {"particle": 0.5, "tube_wall": 0.3}, "tube": {"diameter_m": 0.006},
         "bed": {"particle_diameter_m": 0.001, "length_m": 0.012, "solid_fraction": 0.52},
         "piston": {"speed_m_s": 0.1, "stroke_m": 0.0015, "target_stress_pa": 1.0e6}, "perturb": {"speed_m_s": 0.0},
         "output": {"frames": 30, "friction_length_fit": False}}
SCENES = {
    "default bed": {"scene": {"name": "default_bed", "seed": 32452867}, "material": GLASS_SOFT,
                    "friction": {"particle": 0.5, "tube_wall": 0.3}, "tube": {"diameter_m": 0.008},
                    "bed": {"particle_diameter_m": 0.001, "length_m": 0.025, "solid_fraction": 0.55},
                    "piston": {"speed_m_s": 0.1, "stroke_m": 0.003, "target_stress_pa": 1.0e6},
                    "output": {"frames": 40, "fit_frames": 2}},
    # the front reaches the end plate after 1.6-1.85 mm (5 seeds): stopped before the reflection
    "fast piston": {"scene": {"name": "fast_piston", "seed": 32452867},
                    "material": {**GLASS_SOFT, "youngs_modulus_pa": 63e9},
                    "friction": {"particle": 0.5, "tube_wall": 0.0}, "tube": {"diameter_m": 0.006},
                    "bed": {"particle_diameter_m": 0.001, "length_m": 0.030, "solid_fraction": 0.55},
                    "piston": {"speed_m_s": 20.0, "stroke_m": 0.0015},
                    "output": {"frames": 40, "friction_length_fit": False, "wave_tracking": True}},
    "stiff bed": {**FAULT, "scene": {"name": "stiff_bed", "seed": 15485863},
                  "material": {**GLASS_SOFT, "youngs_modulus_pa": 63e9}, "perturb": {"speed_m_s": 0.1},
                  "piston": {"speed_m_s": 0.5, "stroke_m": 0.0015, "target_stress_pa": 1.0e6}},
    "fault scene": FAULT,
}
# the quantity each scene reports, compared with its dt = 0.05 run
METRICS = {"default bed": ("friction_length_fit_m", "bed_wave_speed_m_s", "stroke_m"),
           "fast piston": ("wave_speed_m_s",),
           "stiff bed": ("bed_wave_speed_m_s", "stroke_m"),
           "fault scene": ("bed_wave_speed_m_s", "stroke_m")}
SHORT = {"friction_length_fit_m": "l", "bed_wave_speed_m_s": "c", "wave_speed_m_s": "Us", "stroke_m": "stroke"}
STEPS = (0.05, 0.1, 0.15, 0.25, 0.35, 0.5, 0.6, 0.7, 1.0, 1.5)
CHAOS = 0.0505                # the reference step made 1% longer
SEED_STEPS = (0.05, 0.35, 0.5)
NL = "\n"
OFF = 0.05                    # a run is off when a quantity moves by more than this from the dt = 0.05 run
CHOSEN = ("contact_step", "step_halving_replay")
LIMITS = {"contact_step": MAX_CONTACT_STEP, "replay_error": from_dict(FAULT).numerics.max_replay_error}
ELASTIC = {"material.restitution": 1.0, "friction.particle": 0.0, "friction.tube_wall": 0.0,
           "friction.piston": 0.0, "friction.end_plate": 0.0}
CONTACT_LINE_BYTES = len(" ".join(["%.17g" % (math.pi * 1e-3)] * 13)) + 1   # pos, vel, force_normal, delta of a contact


def merged(base: dict, extra: dict) -> dict:
    d = json.loads(json.dumps(base))
    for section, body in extra.items():
        d.setdefault(section, {}).update(body)
    return d


def scene_of(data: dict):
    return from_dict(data, text=toml_text(data))


def build_bed(data: dict, out: Path) -> float:
    """The scene's packing stages once, into ``out`` (packing/ and state.json); the seconds they took
    (when an earlier call built it, the seconds that call took)."""
    stamp = out / "bench_wall.json"
    if (out / "packing" / "state.json").is_file() and stamp.is_file():
        return json.loads(stamp.read_text())["wall_s"]
    t0 = time.perf_counter()
    sc = scene_of(data)
    run = Run(sc, out, progress=False, echo=lambda *a: None)
    run.dir.prepare(sc)
    bed = run.packing()
    run.dir.save_state(bed, run.ctx.wall, run.ctx.steps)
    wall = time.perf_counter() - t0
    write_json_atomic(stamp, {"wall_s": wall}, indent=None)
    return wall


def elastic_probe(sc, out: Path, bed, res) -> dict:
    """The candidate not chosen: one frame past the stroke's end with damping and friction off, from
    the restart file the replay starts from; the drift of W - dKE - dU over the elastic energy stored
    at its start (the run's last frame)."""
    if res.engine_error or not (out / "restart" / f"piston.{int(res.log.column('Step').max())}.restart").is_file():
        return {"drift": None, "wall_s": 0.0}
    w = replay_window(sc, out, bed, res, name="piston_probe", overrides=ELASTIC)
    if not w.result.ok:
        w.remove()
        return {"drift": None, "wall_s": w.wall_time_s}
    m = sc.material
    setup = StabilitySetup(section=sc.section, lid_z_m=bed.lid_z_m, piston_speed_m_s=sc.piston.speed_m_s,
                           dt_s=w.dt_s, thermo_every=res.thermo_every,
                           material=GrainMaterial(m.youngs_modulus_pa, m.poisson_ratio, m.density_kg_m3),
                           dissipative=False)
    frames = [read_dump(out / "dumps" / f"dump.{w.start_step}.txt")[-1], read_dump(w.frame_file)[-1]]
    rows = InstrumentAnalysis(setup, w.result.log).run(frames).results.rows
    w.remove()
    if len(rows) < 2 or rows[0]["elastic_energy_j"] <= 0:
        return {"drift": None, "wall_s": w.wall_time_s}
    energy = [r["kinetic_energy_j"] + r["rotational_energy_j"] + r["elastic_energy_j"] - r["piston_work_j"] for r in rows]
    return {"drift": abs(energy[-1] - energy[0]) / rows[0]["elastic_energy_j"], "wall_s": w.wall_time_s}


def piston_run(data: dict, bed_dir: Path, out: Path, dt_fraction: float, replay: bool = True) -> dict:
    """The piston stage of the scene at ``dt_fraction`` on the built bed, measured as a run does it
    (the replay is the hook the run calls before its measurements); the record of the run."""
    cache = out / "bench_record.json"
    if cache.is_file():
        return json.loads(cache.read_text())
    t0 = time.perf_counter()
    extra = {"numerics": {"dt_fraction_rayleigh": dt_fraction, "allow_unsafe_timestep": True},
             "output": {"step_halving_replay": replay}}
    sc = scene_of(merged(data, extra))
    rd = RunDir(out)
    rd.prepare(sc)
    for f in (bed_dir / "packing").iterdir():
        shutil.copy2(f, out / "packing" / f.name)
    bed, _, _ = rd.load_state()
    bed = replace(bed, dt_s=piston_dt(sc, float(bed.radius_m.min())))
    ctx = RunContext(sc, rd, lambda *a: None, False)
    try:
        res = piston(ctx, bed)
    except TubedemError as exc:
        rec = {"dt": dt_fraction, "failed": f"{exc.__class__.__name__}: {exc}", "bench_wall_s": time.perf_counter() - t0}
        write_json_atomic(cache, rec, indent=None)
        return rec
    probe = elastic_probe(sc, out, bed, res) if replay else {"drift": None, "wall_s": 0.0}
    rp = step_halving_replay(sc, out, bed, res)          # the run's hook before its measurements
    s = Measurements(sc, out, bed, res, ctx.wall, ctx.steps, rp).analyse()
    rd.done()
    rec = record(s, out, sc, bed, probe)
    rec["dt"] = dt_fraction
    shutil.rmtree(out / "dumps", ignore_errors=True)
    rec["bench_wall_s"] = time.perf_counter() - t0
    write_json_atomic(cache, rec, indent=None)
    return rec


def record(s: dict, out: Path, sc, bed, probe: dict) -> dict:
    st = s["stability"]
    with open(out / "instruments.csv", newline="") as fh:
        last = list(csv.DictReader(fh))[-1]
    ke = float(last["kinetic_energy_j"]) + float(last["rotational_energy_j"])
    el = float(last["elastic_energy_j"])
    dumps = sorted((out / "dumps").glob("dump.*.txt"), key=lambda p: int(p.name.split(".")[1]))
    contacts = 0
    if dumps:
        f = read_dump(dumps[-1])[-1]
        contacts = len(frame_contacts(f, sc.section, bed.lid_z_m - sc.piston.speed_m_s * f.timestep * bed.dt_s).i)
    dumps_bytes = sum(p.stat().st_size for p in dumps)
    rp = st.get("step_halving_replay") or {}
    return {
        "stroke_m": s["steps"].get("piston", 0) * s["timestep_s"] * s["piston_speed_m_s"],
        **{k: s.get(k) for k in ("friction_length_fit_m", "bed_wave_speed_m_s", "wave_speed_m_s",
                                 "force_balance_rel_error", "n_particles", "timestep_over_hertz")},
        "violations": st["violations"], "contact_step_max": st["contact_step_max"], "replay_error": rp.get("error"),
        "replay_force": rp.get("piston_force_rel_diff"), "replay_stress": rp.get("stress_rel_diff"),
        "energy_residual_max": st["energy_residual_max"], "kinetic_over_elastic": ke / el if el > 0 else None,
        "elastic_probe_drift": probe["drift"], "wall_s": dict(s["stage_wall_time_s"]), "cost_s": dict(st["cost_s"]),
        "probe_wall_s": probe["wall_s"],
        "contacts_last_frame": contacts, "steps_piston": s["steps"].get("piston", 0), "dumps_bytes": dumps_bytes,
    }


def deviation(rec: dict, ref: dict, key: str) -> float | None:
    a, b = rec.get(key), ref.get(key)
    if not isinstance(a, (int, float)) or not isinstance(b, (int, float)) or not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return None
    return a / b - 1.0


def fired(rec: dict) -> list[str]:
    return [k for k in rec.get("violations", {}) if k != "engine"]


def first_warning(rec: dict) -> tuple[str | None, int | None]:
    """The first instrument to fire other than containment and finiteness, and its frame."""
    early = [(v["frame"], k) for k, v in rec.get("violations", {}).items()
             if k not in ("containment", "finite", "engine") and v.get("frame") is not None]
    return (min(early)[1], min(early)[0]) if early else (None, None)


def pct(x) -> str:
    return "-" if x is None else f"{100 * x:+.1f}%"


def num(x, fmt=".3g") -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=None, help="where the runs go (default: a temporary directory, removed)")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--fresh", action="store_true", help="delete the runs of an earlier call in --out first")
    ap.add_argument("--results", default=str(ROOT / "bench" / "INSTRUMENTS.md"))
    args = ap.parse_args()
    work = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="instruments_bench_"))
    if args.fresh:
        shutil.rmtree(work, ignore_errors=True)
    beds_s = 0.0
    sweep, seeds, costs = {}, {}, {}
    for name, data in SCENES.items():
        tag = data["scene"]["name"]
        bed_dir = work / tag / "bed"
        beds_s += build_bed(data, bed_dir)
        sweep[name] = {}
        for dt in (*STEPS, CHAOS):
            sweep[name][dt] = piston_run(data, bed_dir, work / tag / f"dt{dt}", dt)
            r = sweep[name][dt]
            print(f"[bench] {name} dt {dt}: {r.get('failed') or ', '.join(fired(r)) or 'stable'}", file=sys.stderr, flush=True)
        costs[name] = piston_run(data, bed_dir, work / tag / "no_replay", 0.15, replay=False)
        seeds[name] = {}
        base_seed = data["scene"]["seed"]
        steps = (*SEED_STEPS, 1.5) if name == "fault scene" else SEED_STEPS
        seeds[name][base_seed] = {dt: sweep[name][dt] for dt in steps}      # the sweep's own bed
        for k in range(1, args.seeds):
            seed = base_seed + 1000 * k
            sd = merged(data, {"scene": {"seed": seed}})
            sdir = work / tag / f"seed{seed}"
            beds_s += build_bed(sd, sdir / "bed")
            seeds[name][seed] = {dt: piston_run(sd, sdir / "bed", sdir / f"dt{dt}", dt) for dt in steps}
            print(f"[bench] {name} seed {seed} done", file=sys.stderr, flush=True)
    # the runs' own seconds, so that a call that reuses the runs of an earlier one reports them too
    every_run = [r for d in sweep.values() for r in d.values()] + list(costs.values()) + \
        [r for ss in seeds.values() for d in ss.values() for r in d.values()]
    wall = beds_s + sum(r.get("bench_wall_s", 0.0) for r in {id(r): r for r in every_run}.values())
    Path(args.results).write_text(report(sweep, seeds, costs, wall, args.seeds))
    print(f"[bench] {wall:.0f} s; wrote {args.results}", file=sys.stderr)
    if not args.out:
        shutil.rmtree(work, ignore_errors=True)
    return 0


def off_runs(runs: dict, ref: dict, metrics) -> dict:
    """dt -> (largest |deviation| over the metrics, the metric) of each run from the reference run."""
    out = {}
    for dt, r in runs.items():
        devs = [(abs(d), m) for m in metrics if (d := deviation(r, ref, m)) is not None]
        out[dt] = max(devs) if devs else (None, None)
    return out


def pooled(sweep, seeds) -> list[dict]:
    """Every run but the references, each once: scene, seed, step, record, its largest deviation."""
    out = []
    for name, ss in seeds.items():
        base = SCENES[name]["scene"]["seed"]
        for seed, runs in [(base, sweep[name])] + [(seed, d) for seed, d in ss.items() if seed != base]:
            for dt, (worst, metric) in off_runs(runs, runs[0.05], METRICS[name]).items():
                if dt not in (0.05, CHAOS):
                    out.append({"scene": name, "seed": seed, "dt": dt, "r": runs[dt], "worst": worst, "metric": metric})
    return out


def report(sweep, seeds, costs, wall_s, n_seeds) -> str:
    lines = [f"""# The stability instruments against the time step (issue 14)

Command: `.venv/bin/python bench/instruments_bench.py` ({wall_s / 60:.0f} minutes on the 2-core VM, shared;
every number below comes from it). Four scenes, each bed built once: the same `packing.data` in every run
of a scene. Each piston stage runs at steps from 0.05 to 1.5 Rayleigh times
(`numerics.allow_unsafe_timestep`) with the default instruments and the step-halving replay. A run is
*off* when its friction length l, bed wave speed c (from the stress-stroke curve), tracked wave speed
Us or stroke to the target stress moves by more than {100 * OFF:.0f}% from the same bed's dt = 0.05 run.
`chaos` is a second reference run at 0.0505 (a step 1% longer: another trajectory of the same
accuracy), so its deviations are the scatter any two runs of a chaotic bed show.

Columns: contact step = `stability.contact_step_max` (limit {LIMITS['contact_step']:g}); replay force and
replay stress = the step-halving replay's differences of the mean piston force and of the axial stress
profile (limit {LIMITS['replay_error']:g} on the larger); the candidates not chosen: energy residual =
`stability.energy_residual_max` (the closing term's drop), elastic probe = the energy drift over one
frame with damping and friction off (over the elastic energy), force balance = the quasi-static
`force_balance_rel_error` at the last frame, KE/U = kinetic over elastic energy at the last frame.
"""]
    for name, runs in sweep.items():
        ref = runs[0.05]
        metrics = METRICS[name]
        lines.append(f"\n## {name} ({ref.get('n_particles')} grains)\n")
        lines.append("| dt / T_R | " + " | ".join(f"{SHORT[m]} vs 0.05" for m in metrics)
                     + " | contact step | replay force | replay stress | energy residual | elastic probe | force balance | KE/U | flagged by |")
        lines.append("|" + "---|" * (len(metrics) + 9))
        for dt, r in runs.items():
            label = "chaos" if dt == CHAOS else dt
            if r.get("failed"):
                lines.append(f"| {label} | " + " | ".join("-" for _ in metrics)
                             + f" | - | - | - | - | - | - | - | not assessed: {r['failed'][:90]} |")
                continue
            devs = " | ".join(pct(deviation(r, ref, m)) for m in metrics)
            lines.append(f"| {label} | {devs} | {num(r['contact_step_max'], '.2f')} | {num(r['replay_force'], '.1e')} | "
                         f"{num(r['replay_stress'], '.1e')} | {num(r['energy_residual_max'], '.1e')} | "
                         f"{num(r['elastic_probe_drift'], '.1e')} | {num(r['force_balance_rel_error'], '.1e')} | "
                         f"{num(r['kinetic_over_elastic'], '.1e')} | {', '.join(fired(r)) or '-'} |")
    runs = pooled(sweep, seeds)
    lines.append(detection_text(sweep, runs, n_seeds))
    lines.append(seed_text(seeds, n_seeds))
    lines.append(limits_text(runs))
    lines.append(warning_text(sweep, seeds))
    lines.append(cost_text(sweep, costs))
    return "\n".join(lines) + "\n"


def detection_text(sweep, runs, n_seeds) -> str:
    chaos = {name: off_runs({CHAOS: rr[CHAOS]}, rr[0.05], METRICS[name])[CHAOS] for name, rr in sweep.items()}
    done = [x for x in runs if not x["r"].get("failed")]
    off = [x for x in done if x["worst"] is not None and x["worst"] > OFF]
    missed = [x for x in off if not fired(x["r"])]
    low = [x for x in done if x["dt"] <= 0.35]
    low_flagged = [x for x in low if fired(x["r"])]
    failed = [x for x in runs if x["r"].get("failed")]

    def where(x):
        return f"{x['scene']} seed {x['seed']} at {x['dt']}"
    miss_rows = "\n".join(
        f"| {x['scene']} | {x['seed']} | {x['dt']} | {SHORT[x['metric']]} {100 * x['worst']:.1f}% | "
        f"{SHORT[chaos[x['scene']][1]]} {100 * chaos[x['scene']][0]:.1f}% | {num(x['r']['replay_error'], '.1e')} | "
        f"{num(x['r']['contact_step_max'], '.2f')} |" for x in missed)
    kinds = sorted({SHORT[x["metric"]] for x in missed})
    where_missed = (f"every one at {max(x['dt'] for x in missed)} or below, off in {' or '.join(kinds)}"
                    if missed else "none")
    return f"""
## Detection, over every run of the sweeps and the seeds

- Runs at 0.35 Rayleigh times or below: {len(low)}; flagged: {len(low_flagged)}{(' (' + '; '.join(f'{where(x)}: {", ".join(fired(x["r"]))}' for x in low_flagged) + ')') if low_flagged else ''}.
- Runs off by more than {100 * OFF:.0f}%: {len(off)}; flagged: {len(off) - len(missed)}; not flagged: {len(missed)} ({where_missed}):

| scene | seed | dt / T_R | largest deviation | chaos reference's | replay | contact step |
|---|---|---|---|---|---|---|
{miss_rows}

  The chaos reference, the same bed at a step 1% longer than the reference's and as accurate, is off
  by {', '.join(f"{n}: {SHORT[c[1]]} {100 * c[0]:.1f}%" for n, c in chaos.items() if c[0] is not None)}: one
  sample of the scatter between two trajectories of one bed, which l and c, fitted on
  {min(r[0.05]['n_particles'] for r in sweep.values())}-{max(r[0.05]['n_particles'] for r in sweep.values())} grains, show most. In these runs the replay, which measures the step's own error, reads
  at most {max((x['r']['replay_error'] or 0.0) for x in missed) if missed else 0.0:.2g} (limit {LIMITS['replay_error']:g}).
- Not assessed: {', '.join(f"{where(x)} ({x['r']['failed'][:70]})" for x in failed) or 'none'}.
"""


def seed_text(seeds, n_seeds) -> str:
    rows = [f"\n## Over {n_seeds} packing seeds per scene\n",
            "| scene | dt / T_R | contact step (min-max) | replay error (min-max) | off by more than 5% | flagged |",
            "|---|---|---|---|---|---|"]
    for name, per_seed in seeds.items():
        for dt in sorted({dt for d in per_seed.values() for dt in d}):
            if dt == 0.05:
                continue
            cs, re_, n_off, n_flag, n = [], [], 0, 0, 0
            for d in per_seed.values():
                r, ref = d.get(dt), d.get(0.05)
                if not r or r.get("failed") or not ref:
                    continue
                n += 1
                devs = [abs(x) for m in METRICS[name] if (x := deviation(r, ref, m)) is not None]
                n_off += bool(devs) and max(devs) > OFF
                n_flag += bool(fired(r))
                cs += [r["contact_step_max"]] if r["contact_step_max"] is not None else []
                re_ += [r["replay_error"]] if r["replay_error"] is not None else []
            rng = lambda xs, f: f"{format(min(xs), f)}-{format(max(xs), f)}" if xs else "-"
            rows.append(f"| {name} | {dt} | {rng(cs, '.2f')} | {rng(re_, '.1e')} | {n_off} of {n} | {n_flag} of {n} |")
    return "\n".join(rows) + "\n"


def limits_text(runs) -> str:
    done = [x for x in runs if not x["r"].get("failed")]
    low = [x for x in done if x["dt"] <= 0.35]
    wrong = [x for x in done if x["dt"] > 0.35 and x["worst"] is not None and x["worst"] > OFF
             and "containment" not in x["r"]["violations"]]          # quietly wrong: off, no grain lost
    readings = {"contact step": ("contact_step", lambda r: r["contact_step_max"]),
                "step-halving replay": ("replay_error", lambda r: r["replay_error"])}
    rows, margin_low, margin_high = [], {}, {}
    for name, (key, get) in readings.items():
        top = max((x for x in low if get(x["r"]) is not None), key=lambda x: get(x["r"]))
        caught = [x for x in wrong if get(x["r"]) is not None and get(x["r"]) > LIMITS[key]]
        least = min(caught, key=lambda x: get(x["r"])) if caught else None
        least_text = f"{get(least['r']):.3g} ({least['scene']}, {least['dt']})" if least else "-"
        missed = sorted({x["scene"] for x in wrong if x not in caught})
        margin_low[key] = get(top["r"])
        margin_high[key] = get(least["r"]) if least else math.nan
        rows.append(f"| {name} | {get(top['r']):.3g} ({top['scene']}, {top['dt']}) | {LIMITS[key]:g} | {least_text} | "
                    f"{len(caught)} of {len(wrong)} | {', '.join(missed) or 'none'} |")
    both = [x for x in wrong if any(k in x["r"]["violations"] for k in CHOSEN)]
    soft = [x for x in wrong if x["r"]["contact_step_max"] <= LIMITS["contact_step"]]
    soft_text = (f"The contact step misses {len(soft)}: {', '.join(sorted({x['scene'] for x in soft}))} at "
                 f"{', '.join(str(d) for d in sorted({x['dt'] for x in soft}))}, reading "
                 f"{min(x['r']['contact_step_max'] for x in soft):.2f}-{max(x['r']['contact_step_max'] for x in soft):.2f}: "
                 "glass at 63 GPa under 1 MPa overlaps so little that its loaded contacts stay soft for the step, "
                 "yet its stress profile moves with the step, which the replay measures." if soft else "")
    return f"""
## The limits, from the readings

| instrument | largest reading at 0.35 or below | limit | smallest reading among the quietly wrong runs it catches | catches | misses |
|---|---|---|---|---|---|
{NL.join(rows)}

A quietly wrong run is one off by more than {100 * OFF:.0f}% above 0.35 Rayleigh times with no grain lost;
the two together flag {len(both)} of the {len(wrong)}. {soft_text} The replay is the direct measure but
costs an engine run (the cost table), so it runs by a scene key; the contact step costs next to
nothing, is on by default, and alone warns before a blow-up (the next table). Margins: the contact
step's limit is {LIMITS['contact_step'] / margin_low['contact_step'] - 1:.0%} above its largest reading at 0.35 or below and
{1 - LIMITS['contact_step'] / margin_high['contact_step']:.0%} below the smallest it catches; the replay's {LIMITS['replay_error'] / margin_low['replay_error'] - 1:.0%} and
{1 - LIMITS['replay_error'] / margin_high['replay_error']:.0%}. Both rest on four small scenes.
"""


def warning_text(sweep, seeds) -> str:
    rows = ["\n## Blow-ups: the first warning against the loss of grains\n",
            "| scene | seed | dt / T_R | first instrument (frame) | grains lost from frame | frames of warning |",
            "|---|---|---|---|---|---|"]
    cases = [(name, "-", dt, r) for name, runs in sweep.items() for dt, r in runs.items()]
    cases += [(name, seed, dt, r) for name, ss in seeds.items() for seed, d in ss.items() for dt, r in d.items()]
    for name, seed, dt, r in cases:
        v = r.get("violations", {})
        if "containment" not in v:
            continue
        inst, frame = first_warning(r)
        lost = v["containment"]["frame"]
        lead = lost - frame if frame is not None else None
        rows.append(f"| {name} | {seed} | {dt} | {inst or '-'} ({num(frame, 'd') if frame is not None else '-'}) | {lost} | {num(lead, 'd') if lead is not None else '-'} |")
    return "\n".join(rows) + "\n"


def cost_text(sweep, costs) -> str:
    rows = ["\n## Cost of each instrument, as a fraction of the piston stage (dt = 0.15)\n",
            "| scene | grains | piston stage (s) | frame instruments | contact step | step-halving replay | elastic probe | per-contact dissipation output |",
            "|---|---|---|---|---|---|---|---|"]
    unchanged = []
    per_collision = [1.0 / runs[0.15]["timestep_over_hertz"] for runs in sweep.values() if runs[0.15].get("timestep_over_hertz")]
    hertz_steps = f"{min(per_collision):.0f}-{max(per_collision):.0f}" if per_collision else "-"
    for name, runs in sweep.items():
        r, base = runs[0.15], costs[name]
        w0 = r["wall_s"].get("piston")
        if not w0 or r.get("failed"):
            continue
        replay = r["cost_s"].get("step_halving_replay", 0.0) / w0
        probe = r["probe_wall_s"] / w0
        # damping and friction power summed per contact needs every contact at every step
        volume = r["contacts_last_frame"] * r["steps_piston"] * CONTACT_LINE_BYTES
        same = all(r.get(m) == base.get(m) for m in (*METRICS[name], "steps_piston"))
        unchanged.append(f"{name}: {'the same' if same else 'different'} ({', '.join(f'{SHORT[m]} {num(r.get(m))} / {num(base.get(m))}' for m in METRICS[name])})")
        rows.append(f"| {name} | {r['n_particles']} | {w0:.2f} | {100 * r['cost_s']['frame_instruments'] / w0:.2f}% | "
                    f"{100 * r['cost_s']['contact_step'] / w0:.3f}% | {100 * replay:.0f}% | {100 * probe:.0f}% | "
                    f"{volume / 1e9:.1f} GB, {volume / max(r['dumps_bytes'], 1):.0f}x the dumps |")
    rows.append("""
The frame instruments (energy, momentum, containment, overlaps and the contact step) are Python on
the dump frames the run reads anyway; the contact step adds a sum per grain to the contacts the
overlaps already need. The replay costs two LIGGGHTS start-ups and three frames of steps (one at
the run's step, two at half of it); on the smallest beds the start-ups dominate. The elastic probe
is one start-up and one frame. A dissipation summed per contact needs every contact at every step
(a Hertz collision at the piston speed lasts """ + hertz_steps + """ steps at 0.15, so a sparser sample
does not converge): the column gives the output that would be, at the contacts of the run's last frame.

The replay starts from a restart file written when the stroke is over, so it leaves the run
itself as it is. The run at 0.15 with the replay against the same run without it, every number
to the last digit (with / without): """ + "; ".join(unchanged) + ".\n")
    return "\n".join(rows)


if __name__ == "__main__":
    sys.exit(main())
