"""Planted defects: the slips a physics code makes, planted one at a time, and the tests that catch each.

`.venv/bin/python bench/mutants_bench.py [--only ID ...] [--all-tests]` copies python/ into a
scratch folder per defect, plants it (one exact text replacement, refused if the text is not found
exactly once), and runs the tests named for it with that copy first on the path (the command-line
runs the tests start inherit it). A defect is caught when those tests fail. With --all-tests it runs
the whole non-engine suite instead of the named tests, and the engine tests too for the defects
marked as only reachable there. Writes bench/mutants.json and bench/MUTANTS.md. Run it in the bench,
not in CI: a defect costs one test run.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from tubedem.io.atomic import write_json_atomic  # noqa: E402


@dataclass(frozen=True)
class Mutant:
    id: str
    file: str                 # under python/tubedem/
    old: str
    new: str
    what: str
    tests: tuple[str, ...]    # pytest node ids or files under tests/


MUTANTS = (
    Mutant("janssen_length", "analysis/friction.py", "l_th = delta_m / (mu_w * K)", "l_th = delta_m / (2.0 * mu_w * K)",
           "Janssen's length delta/(mu_w K) off by a factor 2", ("tests/analysis/test_friction_fit.py",)),
    Mutant("k_ratio", "analysis/friction.py", "K = _through_origin_slope(s, sn)", "K = _through_origin_slope(sn, s)",
           "K as axial over wall stress (inverted)", ("tests/analysis/test_friction_fit.py",)),
    Mutant("mobilised_friction", "analysis/friction.py", "mu_mob = _through_origin_slope(sn, tw)",
           "mu_mob = 0.5 * _through_origin_slope(sn, tw)", "mobilised friction halved", ("tests/analysis/test_friction_fit.py",)),
    Mutant("kappa", "theory/compaction.py", "return 3.0 / (1.0 + 2.0 * K)", "return 3.0 / (1.0 + K)",
           "kappa = 3/(1 + 2K) with the factor 2 lost", ("tests/theory/test_compaction.py", "tests/theory/test_analytics.py")),
    Mutant("jump_mass", "analysis/waves.py", "us = u_p_m_s * phi_behind / (phi_behind - phi_ahead)",
           "us = u_p_m_s * phi_ahead / (phi_behind - phi_ahead)", "mass jump with phi0 for phi1",
           ("tests/analysis/test_waves.py",)),
    Mutant("jump_momentum", "analysis/waves.py",
           "return phi_ahead * us_m_s / (us_m_s - u_p_m_s), density_kg_m3 * phi_ahead * us_m_s * u_p_m_s",
           "return phi_ahead * us_m_s / (us_m_s - u_p_m_s), density_kg_m3 * us_m_s * u_p_m_s",
           "momentum jump without phi0 (the grain density for the bed's)", ("tests/analysis/test_waves.py",)),
    Mutant("rayleigh_time", "timestep.py", "(0.1631 * poisson_ratio + 0.8766)", "(0.1631 * poisson_ratio + 1.8766)",
           "the Rayleigh time's denominator off", ("tests/engines/test_timestep.py",)),
    Mutant("effective_modulus", "analysis/stability.py", "return youngs_modulus_pa / (2.0 * (1.0 - poisson_ratio**2))",
           "return youngs_modulus_pa / (1.0 - poisson_ratio**2)", "E* of two grains of one material off by 2",
           ("tests/analysis/test_stability.py",)),
    Mutant("slab_volume", "slabs.py", "return np.pi * h * np.maximum(r * r - (u * u + u * v + v * v) / 3.0, 0.0)",
           "return np.pi * h * np.maximum(r * r - (u * u + u * v + v * v) / 2.0, 0.0)",
           "the spherical-cap volume of a grain in a slab", ("tests/analysis/test_slices.py",)),
    Mutant("wall_heating", "theory/analytics.py", "return 2.0 * q_w_m2 * np.sqrt(np.asarray(t_s, float) / math.pi) / b_w",
           "return q_w_m2 * np.sqrt(np.asarray(t_s, float) / math.pi) / b_w",
           "the constant-flux wall temperature without its factor 2", ("tests/theory/test_analytics.py",)),
    Mutant("m_crit", "theory/analytics.py", "return (phi1 - phi0) / phi1", "return (phi1 - phi0) / phi0",
           "M_crit = (phi1 - phi0)/phi1 over phi0 instead", ("tests/theory/test_analytics.py", "tests/study/test_regime.py")),
    Mutant("hertz_energy", "analysis/stability.py", "HERTZ_ENERGY = 8.0 / 15.0", "HERTZ_ENERGY = 4.0 / 15.0",
           "the Hertz elastic energy's prefactor", ("tests/analysis/test_stability.py",)),
    Mutant("law_interpolation", "theory/compaction.py", "self._phi = f\n        self._f = PchipInterpolator(self._p, f, extrapolate=False)",
           "self._phi = f\n        self._f = PchipInterpolator(self._p, np.sqrt(f * f[0]), extrapolate=False)",
           "the tabulated law interpolated through the wrong ordinates", ("tests/theory/test_compaction.py",)),
    Mutant("control_comment", "slabs.py", "Exact spherical-cap geometry", "Exact spherical cap geometry",
           "(control: a docstring word that no test can see)", ("tests/analysis/test_slices.py",)),
    Mutant("tracker_level", "analysis/waves.py", "front = self._front(x, f, self.level * plateau)",
           "front = self._front(x, f, 0.9 * self.level * plateau)", "the wave tracker's threshold moved",
           ("tests/analysis/test_waves.py",)),
    Mutant("gauge_crossing", "analysis/gauges.py",
           "return float(t[k - 1] + (t[k] - t[k - 1]) * (level - u0) / (u1 - u0)) if u1 != u0 else float(t[k])",
           "return float(t[k]) if u1 != u0 else float(t[k])", "gauge arrival without the interpolation",
           ("tests/analysis/test_gauges.py",)),
    Mutant("state_zone", "analysis/waves.py",
           "state = (behind_all & (x <= front - thick)) if math.isfinite(thick) else behind_all", "state = behind_all",
           "the state behind read up to the front's half point (its rise counted)", ("tests/analysis/test_waves.py",)),
    Mutant("momentum_rate_wall", "analysis/waves.py",
           "gained += -dp + perimeter_m * np.sum(shear[k, below] * dz[below]) * dt", "gained += -dp",
           "the momentum balance without the walls' hold", ("tests/analysis/test_waves.py",)),
    Mutant("momentum_rate_flux", "analysis/waves.py",
           'flux = sigma + np.asarray(slices["mean_flow_flux_pa"], dtype=float)', "flux = sigma",
           "the momentum balance without the mean flow's own flux across the plane", ("tests/analysis/test_waves.py",)),
    Mutant("end_plate_frames", "analysis/waves.py",
           "if np.nanmax(np.nan_to_num(sigma[k - 1:k + 2, :plate])) > END_PLATE_SHARE * at_plane:", "if False:",
           "the momentum balance keeps the frames that load the end plate", ("tests/analysis/test_waves.py",)),
    Mutant("kinetic_about_mean", "analysis/grain_stress.py", "dv = v - u0[b]", "dv = v",
           "the kinetic stress with the full velocity (the mean flow counted)", ("tests/analysis/test_grain_stress.py",)),
    Mutant("continuum_shock", "study/hugoniot.py", "us = up_m_s * f1 / (f1 - phi_a)", "us = up_m_s * phi_a / (f1 - phi_a)",
           "the continuum shock's Us from the wrong mass jump", ("tests/study/test_hugoniot.py",)),
    Mutant("error_parts", "study/hugoniot.py", "parts.append({\"from\": na, \"to\": nb, \"log_part\": math.log(b / a),",
           "parts.append({\"from\": na, \"to\": nb, \"log_part\": math.log(a / b),", "the budget's parts with their sign flipped",
           ("tests/study/test_hugoniot.py",)),
    Mutant("rate_interpolation", "study/rate_law.py",
           "w = (math.log(rate_per_s) - math.log(rates[k - 1])) / (math.log(rates[k]) - math.log(rates[k - 1]))",
           "w = (rate_per_s - rates[k - 1]) / (rates[k] - rates[k - 1])", "the law interpolated linearly in rate, not log rate",
           ("tests/study/test_cell.py",)),
    Mutant("periodic_image", "packing/relaxation.py", "    dv[:, 2] -= length_m * np.round(dv[:, 2] / length_m)\n",
           "    dv[:, 2] -= 0.0 * length_m * np.round(dv[:, 2] / length_m)\n",
           "the periodic cell's minimum image dropped", ("tests/study/test_cell.py",)),
    Mutant("friction_error_parts", "analysis/friction_error.py", "parts = {\"mobilisation\": math.log(mu_w / fit.mu_mobilised),",
           "parts = {\"mobilisation\": math.log(fit.mu_mobilised / mu_w),", "the mobilisation part of the friction error inverted",
           ("tests/analysis/test_friction_error.py",)),
    Mutant("hill_kapila_law", "study/law.py", "return 1.0 - eps**2 / (eps + slope * p)", "return 1.0 - eps / (eps + slope * p)",
           "Hill & Kapila's law 1 - phi = (1 - phi0)^2/((1 - phi0) + f'(0) p) without its square", ("tests/study/test_law.py",)),
    Mutant("exponent_n", "study/law.py", "n_of = lambda x: (x - 1.0) / (x + 1.0)", "n_of = lambda x: (x - 1.0) / (x + 2.0)",
           "the Hugoniot exponent n = (alpha - 1)/(alpha + 1)", ("tests/study/test_law.py", "tests/study/test_hugoniot.py")),
    Mutant("sound_speed", "study/law.py", "c = np.sqrt(np.gradient(sig_mean, phi_mean) / rho)",
           "c = np.sqrt(np.gradient(sig_mean, phi_mean) / (2.0 * rho))", "the law's sound speed sqrt(dsigma/dphi / rho_s)",
           ("tests/study/test_law.py",)),
    Mutant("quasi_static_compaction", "study/quasi_static.py",
           "c = np.maximum(dphi, 0.0) / (self.phi_pre + np.maximum(dphi, 0.0))",
           "c = np.maximum(dphi, 0.0) / self.phi_pre", "the quasi-static compaction 1 - phi_pre/phi as (phi - phi_pre)/phi_pre",
           ("tests/study/test_quasi_static.py",)),
    Mutant("quasi_static_added_form", "study/quasi_static.py",
           "g = _cumtrapz(self.compaction(s), np.log(a)) + float(self.compaction(s[0]))",
           "g = _cumtrapz(self.compaction(s), a) + float(self.compaction(s[0]))",
           "the added form's G = int c/s ds integrated as int c ds", ("tests/study/test_quasi_static.py",)),
    Mutant("preload_friction", "theory/continuum.py", "res = res + 2.0 * acf * self.pre * th",
           "res = res + acf * self.pre * th", "the wall's hold on the preload halved in the continuum",
           ("tests/theory/test_continuum.py::test_preload_friction_reaches_the_quasi_static_total_form",)),
    Mutant("pulse_flight", "study/sound.py", "above = np.nonzero(d_end >= 0.5 * plateau)[0]",
           "above = np.nonzero(d_end >= 0.9 * plateau)[0]", "the pulse's arrival read at 90% of the end plate's rise",
           ("tests/study/test_sound.py",)),
    Mutant("lammps_binary_names", "io/dumps.py", "own = text(\"the column names\").split()",
           "own = text(\"the column names\").split()[::-1]", "today's LAMMPS binary frame's column names read in reverse",
           ("tests/io/test_binary_dumps.py",)),
)
CONTROLS = {"control_comment"}      # planted on purpose where no test can see it: must NOT be caught


def plant(m: Mutant, dest: Path) -> None:
    shutil.copytree(ROOT / "python", dest / "python", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    f = dest / "python" / "tubedem" / m.file
    text = f.read_text()
    if text.count(m.old) != 1:
        raise SystemExit(f"mutant {m.id}: its text occurs {text.count(m.old)} times in {m.file}; fix the bench")
    f.write_text(text.replace(m.old, m.new))


def run_tests(dest: Path, tests: list[str], timeout: int) -> tuple[int, float, str]:
    env = {**os.environ, "PYTHONPATH": str(dest / "python")}
    t0 = time.perf_counter()
    try:
        p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests], cwd=ROOT,
                           env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return -1, time.perf_counter() - t0, "timeout"
    failed = [line.split(" ")[1] for line in p.stdout.splitlines() if line.startswith(("FAILED ", "ERROR "))]
    return p.returncode, time.perf_counter() - t0, failed[0] if failed else ""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="mutant ids")
    ap.add_argument("--all-tests", action="store_true", help="the whole non-engine suite per mutant, not the named tests")
    ap.add_argument("--timeout", type=int, default=900)
    args = ap.parse_args()
    chosen = [m for m in MUTANTS if not args.only or m.id in args.only]
    rows = []
    for m in chosen:
        with tempfile.TemporaryDirectory(prefix=f"tubedem-mutant-{m.id}-") as tmp:
            plant(m, Path(tmp))
            tests = ["-m", "not liggghts", "tests"] if args.all_tests else list(m.tests)
            rc, wall, first = run_tests(Path(tmp), tests, args.timeout)
        caught = rc not in (0, 5)          # 5: no test collected
        rows.append({"id": m.id, "what": m.what, "file": m.file, "tests": list(m.tests), "caught": caught,
                     "control": m.id in CONTROLS, "first_failing_test": first, "wall_s": wall, "pytest_status": rc})
        print(f"{m.id}: {'caught by ' + first if caught else 'NOT caught'} ({wall:.0f} s)", file=sys.stderr)
    real = [r for r in rows if not r["control"]]
    result = {"mutants": rows, "planted": len(real), "caught": sum(r["caught"] for r in real),
              "controls_caught": sum(r["caught"] for r in rows if r["control"]), "all_tests": args.all_tests}
    if not args.only:
        write_json_atomic(ROOT / "bench" / "mutants.json", result, indent=1)
        lines = ["# Planted defects and the tests that catch them", "",
                 "`.venv/bin/python bench/mutants_bench.py`: each defect planted alone in a copy of python/, the tests "
                 "named for it run against that copy (bench/mutants_bench.py lists the text replaced). "
                 f"{result['caught']} of {result['planted']} defects caught; the control (a change no test can see) "
                 f"{'caught: the bench is broken' if result['controls_caught'] else 'not caught, as it must be'}.", "",
                 "| defect | file | caught by | s |", "|---|---|---|---|"]
        for r in rows:
            who = r["first_failing_test"] if r["caught"] else ("not caught" + (" (control)" if r["control"] else ""))
            lines.append(f"| {r['what']} | {r['file']} | {who} | {r['wall_s']:.0f} |")
        (ROOT / "bench" / "MUTANTS.md").write_text("\n".join(lines) + "\n")
    return 0 if result["caught"] == result["planted"] and not result["controls_caught"] else 1


if __name__ == "__main__":
    sys.exit(main())
