"""Two runs (or two sets of seeds) held against each other: the friction length, K, mu_mob and Us.

A result one code or one setting gives is a claim; the same result from two (two engines, two
packings, a moving and a held piston) is evidence, as far as the two agree within their own
scatter. ``compare(a, b)`` takes two sides, each a run directory or a sweep directory (its finished
runs, ``sweep.csv``, are the seeds of that side): per quantity the mean and, as the yardstick, the
seed standard deviation when a side has two runs or more, else the run's own uncertainty (the
half-width of its 95% interval over 1.96 for the friction fit, the standard error for Us). The
difference (b - a)/a is judged against 5% and against the combined yardstick sqrt(s_a^2 + s_b^2)/a.
``plot_compare`` draws the axial stress profiles of the last frame of each run and the relative
differences with their yardsticks. SI units.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from tubedem.errors import UserInputError
from tubedem.study.sweep import finished_run_dirs

__all__ = ["QUANTITIES", "Side", "compare", "plot_compare", "side"]

# summary key -> (its 95% interval's key, or its standard error's key)
QUANTITIES = {
    "friction_length_fit_m": ("ci", "friction_length_fit_ci95_m"),
    "friction_length_theory_m": ("ci", "friction_length_theory_ci95_m"),
    "K": ("ci", "K_ci95"),
    "mu_mobilised": ("ci", "mu_mobilised_ci95"),
    "wave_speed_m_s": ("se", "wave_speed_stderr_m_s"),
    "wave_sigma_zz_behind_pa": (None, None),
    "wave_particle_velocity_m_s": (None, None),
}
AGREE_REL = 0.05


class Side:
    """The runs of one side: ``label``, ``runs`` (:class:`~tubedem.api.RunResult` or anything with a
    ``summary`` dict and ``profiles``)."""

    def __init__(self, label: str, runs: list):
        self.label, self.runs = label, runs

    def value(self, key: str) -> dict | None:
        """mean, yardstick (``spread``), how it was measured (``from``) and ``n`` of ``key``, or None."""
        vals = [r.summary.get(key) for r in self.runs]
        vals = [float(v) for v in vals if isinstance(v, (int, float)) and math.isfinite(v)]
        if not vals:
            return None
        mean = float(np.mean(vals))
        if len(vals) >= 2:
            return {"mean": mean, "spread": float(np.std(vals, ddof=1)), "from": "seed sd", "n": len(vals)}
        kind, unc = QUANTITIES.get(key, (None, None))
        s = self.runs[0].summary
        spread = math.nan
        if kind == "ci" and isinstance(s.get(unc), list) and len(s[unc]) == 2 and all(isinstance(x, (int, float)) for x in s[unc]):
            spread = (s[unc][1] - s[unc][0]) / (2 * 1.96)
        elif kind == "se" and isinstance(s.get(unc), (int, float)):
            spread = float(s[unc])
        return {"mean": mean, "spread": spread, "from": {"ci": "95% interval / 3.92", "se": "standard error"}.get(kind, "none"),
                "n": 1}


def side(path: str | Path, open_run) -> Side:
    """A run directory, or a sweep directory whose finished runs are the seeds of one side;
    ``open_run`` opens one run directory (:func:`tubedem.api.open_run`)."""
    p = Path(path)
    if (p / "summary.json").is_file():
        return Side(str(p), [open_run(p)])
    if (p / "sweep.csv").is_file():
        runs = [open_run(d) for d in finished_run_dirs(p) if (d / "summary.json").is_file()]
        if not runs:
            raise UserInputError(f"sweep directory {p}: no finished run in sweep.csv")
        return Side(str(p), runs)
    raise UserInputError(f"{p}: neither a finished run directory (summary.json) nor a sweep directory (sweep.csv)")


def compare(a: Side, b: Side) -> dict:
    """compare.json: per quantity both sides and the difference with its verdicts."""
    out = {"a": {"label": a.label, "runs": len(a.runs)}, "b": {"label": b.label, "runs": len(b.runs)},
           "agree_rel": AGREE_REL, "quantities": {}}
    for key in QUANTITIES:
        va, vb = a.value(key), b.value(key)
        if va is None or vb is None:
            continue
        q = {"a": va, "b": vb}
        if va["mean"] != 0:
            rel = vb["mean"] / va["mean"] - 1.0
            yard = math.hypot(va["spread"], vb["spread"]) / abs(va["mean"])
            q.update({"rel_difference": rel, "combined_spread_rel": yard,
                      "within_5_percent": abs(rel) <= AGREE_REL,
                      "within_combined_spread": bool(abs(rel) <= yard) if math.isfinite(yard) else None})
        out["quantities"][key] = q
    return out


def plot_compare(a: Side, b: Side, result: dict, path: str | Path) -> Path:
    """The last frame's sigma_zz(z) of every run of both sides, and the relative differences."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    for s, colour in ((a, "C0"), (b, "C1")):
        for k, r in enumerate(s.runs):
            pr = r.profiles
            if "sigma_zz_pa" not in pr:
                continue
            left.plot(1e3 * pr["z_m"], 1e-6 * pr["sigma_zz_pa"][-1], color=colour, alpha=0.8, lw=1,
                      label=Path(s.label).name if k == 0 else None)
    left.set_xlabel("z (mm)")
    left.set_ylabel("sigma_zz, last frame (MPa)")
    left.legend(fontsize=8)
    names = list(result["quantities"])
    rel = [result["quantities"][k].get("rel_difference", math.nan) for k in names]
    yard = [result["quantities"][k].get("combined_spread_rel", math.nan) for k in names]
    y = np.arange(len(names))
    right.barh(y, 100 * np.asarray(rel), xerr=100 * np.nan_to_num(np.asarray(yard)), color="C2", alpha=0.7)
    right.axvline(-100 * AGREE_REL, color="grey", ls="--", lw=0.8)
    right.axvline(100 * AGREE_REL, color="grey", ls="--", lw=0.8)
    right.set_yticks(y, names, fontsize=8)
    right.set_xlabel("(b - a)/a (%), bar: combined spread")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def write_compare(result: dict, out_dir: str | Path) -> Path:
    from tubedem.io.atomic import write_json_atomic

    return write_json_atomic(Path(out_dir) / "compare.json", result, indent=1)
