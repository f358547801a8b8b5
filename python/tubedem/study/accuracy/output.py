"""The files an accuracy-cost study writes besides its plot: study.csv (one row per point),
study_runs.csv (one row per run), study.md (the table with how each column is measured, and the
recommendation) and recommendation.json. Errors not measured by the scene (no wave tracking, no
friction-length fit) are left out of the markdown table, and so is the energy residual where it is 0
in every run; the instruments' readings and their cost are columns beside the errors.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

from tubedem.io.atomic import write_json_atomic
from tubedem.study.accuracy.aggregate import AGAINST_FINEST, ERRORS, NOT_FITTED, NOT_TRACKED, READINGS, measured_errors
from tubedem.study.accuracy.formats import number, pct, value_text
from tubedem.study.accuracy.knobs import KNOBS
from tubedem.study.accuracy.recommend import recommendation_text
from tubedem.study.accuracy.runner import RunRecord, run_metrics

CSV_COLUMNS = ["knob", "value", "setting", "base_value", "most_refined", "seeds", "runs", "runs_failed", "stable",
               "n_particles", "processes", "steps_piston", "piston_travel_mm", "piston_stress_final_mpa", "wall_total_median_s",
               "wall_piston_median_s", "particle_steps_per_s", "cpu_s_per_kparticle_mm", "cpu_share",
               "friction_length_fit_mm", "friction_length_theory_mm", "wave_speed_m_s", "wave_sigma_zz_behind_mpa",
               *[f"{s}{suf}" for s in ERRORS for suf in ("", "_max", "_spread", "_below_spread")],
               *READINGS, *[f"pareto_{s}" for s in ERRORS], "failure"]
SHORT = {"err_theory": "l vs theory", "err_finest": "l vs finest", "err_us": "Us vs finest",
         "err_sigma": "stress vs finest", "err_energy": "energy residual"}


def write_csv(rows: list[dict], path: Path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def write_runs_csv(runs: list[tuple[str, float, RunRecord]], path: Path) -> None:
    keys = list(run_metrics({}))
    cols = ["knob", "value", "seed", "repeat", "ok", "error", "run_dir", *keys]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for knob, value, r in runs:
            m = r.metrics or {}
            w.writerow([knob, value, r.seed, r.repeat, r.ok, r.error, r.run_dir,
                        *[(f"{m[k]:.6g}" if isinstance(m.get(k), float) else m.get(k, "")) for k in keys]])


def write_recommendation(rec: dict, meta: dict, path: Path) -> None:
    """recommendation.json: the scene, the command and :func:`tubedem.study.accuracy.recommend.recommend`."""
    write_json_atomic(path, {"scene": meta["scene"], "scene_file": meta["scene_file"], "command": meta["command"], **rec},
                      indent=2, default=lambda x: None)


def _cell(r, stem) -> str:
    e, s = r[stem], r[stem + "_spread"]
    if not math.isfinite(e):
        return "-"
    text = f"{100 * e:.2f}% ± {pct(s)}" if math.isfinite(s) else f"{100 * e:.2f}%"
    if stem in AGAINST_FINEST and r["most_refined"]:
        return "0 (reference)"
    return text + (" (< spread)" if r[stem + "_below_spread"] else "")


def _readings(rows: list[dict]) -> list[str]:
    """The instruments' readings some point of the study has (the replay only where a scene asked for it)."""
    return [k for k in READINGS if any(math.isfinite(r.get(k, float("nan"))) for r in rows)]


READING_HEADS = {"contact_step_max": "contact step", "replay_error": "replay difference",
                 "instrument_cost_fraction": "instruments' cost"}


def _reading(r, key) -> str:
    v = r.get(key, float("nan"))
    if not math.isfinite(v):
        return "-"
    return f"{100 * v:.1f}%" if key == "instrument_cost_fraction" else (f"{v:.2f}" if key == "contact_step_max" else f"{v:.1e}")


def table_errors(rows: list[dict]) -> list[str]:
    """The measured errors the table shows: the energy residual only where some run's is not 0 (in a
    dissipative scene it is the drop of a closing term, 0 in every run: no information)."""
    return [s for s in measured_errors(rows) if s != "err_energy" or any(r[s] for r in rows if math.isfinite(r[s]))]


def markdown_table(rows: list[dict]) -> str:
    stems = table_errors(rows)
    readings = _readings(rows)
    head = ("| knob | value | grains | final piston stress (MPa) | wall time median (s) | piston (s) | particle-steps/s | "
            "CPU-s/(1000 p mm) | CPU share | " + " | ".join([*(SHORT[s] for s in stems), *(READING_HEADS[k] for k in readings)])
            + " | stable |")
    out = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        mark = lambda stem: " **P**" if r.get("pareto_" + stem) else ""
        out.append(f"| {r['knob']} | {value_text(r['value'])}{'*' if r['base_value'] else ''} | {number(r['n_particles'], '.0f')} | "
                   f"{number(r.get('piston_stress_final_mpa', float('nan')), '.3g')} | "
                   f"{number(r['wall_total_median_s'], '.1f')} | {number(r['wall_piston_median_s'], '.1f')} | "
                   f"{number(r['particle_steps_per_s'], '.3g')} | {number(r['cpu_s_per_kparticle_mm'], '.3g')} | "
                   f"{number(r.get('cpu_share', float('nan')), '.2f')} | "
                   + " | ".join([*(f"{_cell(r, s)}{mark(s)}" for s in stems), *(_reading(r, k) for k in readings)]) + " | "
                   f"{'yes' if r['stable'] else ('FAILED' if r['runs_failed'] == r['runs'] else 'no')} |")
    return "\n".join(out)


def write_markdown(rows, rec, meta: dict, path: Path) -> None:
    failures = [f"- {r['knob']} = {value_text(r['value'])}: {r['failure']}" for r in rows if r["failure"]]
    text = f"""# Accuracy-cost study of `{meta['scene']}`

Command: `{meta['command']}`

Base scene `{meta['scene']}`; every knob swept on its own, the others at the base scene's values;
{meta['seeds']} seed(s) per point (scene.seed {', '.join(map(str, meta['seed_list']))}), {meta['repeats']} repeat(s)
per seed; {meta['n_runs']} distinct runs, {meta['study_wall_s']:.0f} s in all.

{markdown_table(rows)}

Knobs: {'; '.join(f"`{k}`: {KNOBS[k].doc} ({KNOBS[k].setting})" for k in dict.fromkeys(r['knob'] for r in rows))}.

- Errors are relative. Each cell is the median over seeds of |error| ± the seed-to-seed spread
  (sample standard deviation of the signed error over seeds); "(< spread)" marks an error below
  that spread, i.e. not resolved from the packing noise. For the `seed` knob (one seed per row) the
  spread is that of the whole seed sweep and the "vs finest" errors are against the median over seeds.
- l vs theory: fitted friction length against delta/(mu_w K) with K measured in the same run.
  l vs finest: fitted l/delta (delta = A/P; l itself grows with the tube) against that of the most
  refined value of the same knob (smallest time step, stiffest, widest tube, longest bed, most
  frames, narrowest slices), seed by seed. Us vs finest and stress vs finest: the wave speed from
  the front tracked at half the plateau pressure (waves.py) and the median axial stress behind the
  front, against the most refined run, seed by seed (scenes with output.wave_tracking). Energy residual:
  `stability.energy_residual_max`, a column only where some run's is not 0 (in a dissipative scene it
  is the drop of a closing term, 0 in every run).
- The instruments (median over seeds): contact step = `stability.contact_step_max`, the time step
  against the fastest loaded grain (limit `numerics.max_contact_step`); replay difference = the
  step-halving replay's difference of the piston force or stress profile (scenes with
  output.step_halving_replay); instruments' cost = their time (Python on the frames, the replay's
  LIGGGHTS run) over the piston stage's wall time.
- Wall time: median over seeds and repeats of the sum of the stage wall times (pour, perturb,
  piston, analysis); "piston" is that stage alone. Points whose LIGGGHTS runs are identical (they
  differ only in analysis keys, e.g. `slices`) pool their timings. particle-steps/s = grains x
  piston steps / piston wall time. CPU share = CPU time of the run's LIGGGHTS processes / (their
  wall time x processes): 1 on an idle machine, below 1 when other work shared the cores, which
  inflates every wall time by about its inverse. CPU-s/(1000 p mm) = piston wall time x MPI
  processes x CPU share / thousand grains / mm of piston travel (travel = piston steps x time
  step x piston speed).
- Final piston stress: median over seeds. A scene with a target stress stops its piston after
  the first thermo block (a fifth of a frame) whose mean piston force exceeds the target, so
  knobs that change the stress rise per block (stiffness, frames) also change, a little, the
  stress the profiles are measured at.
- `*`: the base scene's value. **P**: on the Pareto front of that error against wall time over all
  knobs but the seed (frontier.png; a seed is not a setting, its dashed line there is the spread).
- Errors not measured by this scene are left out of the table: {'; '.join(
    f"{SHORT[s]} ({NOT_TRACKED if s in ('err_us', 'err_sigma') else NOT_FITTED})"
    for s in ERRORS if s not in measured_errors(rows)) or 'none'}.

{recommendation_text(rec).replace(chr(10) + '  ', chr(10) + '- ')}
"""
    if failures:
        text += "\nFailed runs:\n" + "\n".join(failures) + "\n"
    path.write_text(text)
