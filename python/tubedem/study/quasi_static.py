"""A slow DEM run held against Hill & Kapila's quasi-static friction wave, with the DEM's own law and decay length.

Hill & Kapila section 4.2: when the piston is slow (M_p well below M_crit) and the acoustic transient
has decayed (t~ of a few), inertia drops out. The axial stress then falls as Sigma_p e^(-h/l_f) in
the Lagrangian depth h below the piston face, every slice carries the law's solid fraction at its
stress, and the piston's travel X is the volume the field displaced per unit area. The grain at depth
h has moved w(h) = l_f G(Sigma_p e^(-h/l_f)), and X = w(0). Here G(Sigma) = int c(s)/s ds, with
c = 1 - phi_pre/phi(s) the compaction of the law (docs/theory.md 2.12). In the scaled variables of
``tubedem.theory.analytics`` this is F(P) = M_p t~ (:func:`~tubedem.theory.analytics.quasi_static_piston_pressure`).

On a preloaded bed (the [preload] stage) two forms differ. In the first ("total", what a Coulomb wall
does wherever the bed slides) the wall holds mu K times the whole axial stress, the preload
included. The field is then Sigma_p e^(-h/l_f) down to the depth where it meets the preload, and
the bed below that depth is at rest: G = int from Sigma_pre to Sigma of c/s. In the second ("added",
the continuum of :mod:`tubedem.study.predict`, which measures its pressures from the preload) only
the added stress decays: G = int from 0 to Sigma - Sigma_pre of c(Sigma_pre + s)/s ds. The DEM
decides between them.

:func:`quasi_static_of_run` measures one run. It reads the piston stress P(t) from the engine's
piston force and the grains' displacements w(h, t) from the dumps by grain id, and sets both beside
the two forms. The law (`tubedem law`) gives phi against the axial stress, read from the law's first
state on; l_f = delta/(mu_mob K) comes from the run's own loaded slices, as the calibrated continuum
takes it. SI units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tubedem.errors import UserInputError

__all__ = ["QuasiStaticLaw", "quasi_static_of_run", "quasi_static_of_runs", "quasi_static_numbers", "FORMS",
           "EARLIEST_SCALED_TIME"]

FORMS = ("total", "added")
EARLIEST_SCALED_TIME = 3.0      # the acoustic transient decays as e^(-t~/2): 22% left at t~ = 3
GRID = 4000                     # points of the G(Sigma) table


@dataclass(frozen=True)
class QuasiStaticLaw:
    """The quasi-static field of one bed: its law phi(Sigma_zz) (rising rows), the preload Sigma_pre and the
    solid fraction phi_pre it starts from, and the decay length l_f (m)."""

    sigma_pa: np.ndarray
    phi: np.ndarray
    preload_pa: float
    phi_pre: float
    length_m: float

    def compaction(self, sigma_pa) -> np.ndarray:
        """c = 1 - phi_pre/phi at axial stress Sigma: the law's rise in phi from the preload, added to
        the run's own phi_pre (NaN beyond the law)."""
        s = np.asarray(sigma_pa, float)
        ref = float(np.interp(max(self.preload_pa, float(self.sigma_pa[0])), self.sigma_pa, self.phi))
        dphi = np.interp(np.maximum(s, self.sigma_pa[0]), self.sigma_pa, self.phi) - ref
        c = np.maximum(dphi, 0.0) / (self.phi_pre + np.maximum(dphi, 0.0))
        return np.where(s <= self.sigma_pa[-1], c, np.nan)

    def table(self, form: str) -> tuple[np.ndarray, np.ndarray]:
        """(Sigma_p, G): the displaced volume per unit area and per l_f against the piston's axial stress."""
        if form not in FORMS:
            raise ValueError(f"form {form!r}: allowed: {', '.join(FORMS)}")
        top, pre = float(self.sigma_pa[-1]), self.preload_pa
        if form == "total":
            s = np.geomspace(pre, top, GRID)
            g = _cumtrapz(self.compaction(s), np.log(s))
            return s, g
        a = np.geomspace(1e-6 * pre, top - pre, GRID)        # the added stress
        s = np.minimum(pre + a, top)                         # not an ulp past the law's top
        g = _cumtrapz(self.compaction(s), np.log(a)) + float(self.compaction(s[0]))
        return s, g

    def piston_stress_pa(self, travel_m, form: str) -> np.ndarray:
        """The piston's axial stress after a travel X: G(Sigma_p) = X/l_f (NaN beyond the law)."""
        s, g = self.table(form)
        x = np.asarray(travel_m, float) / self.length_m
        return np.where(x <= g[-1], np.interp(x, g, s), np.nan)

    def displacement_m(self, depth_m, piston_stress_pa: float, form: str) -> np.ndarray:
        """w(h): how far the grains at Lagrangian depth h below the piston face have moved."""
        s, g = self.table(form)
        h = np.asarray(depth_m, float) / self.length_m
        if form == "total":
            sig = piston_stress_pa * np.exp(-h)         # below the preload: at rest (G's table starts there)
        else:
            sig = self.preload_pa + (piston_stress_pa - self.preload_pa) * np.exp(-h)
        return self.length_m * np.interp(sig, s, g, left=0.0)


def _cumtrapz(y, x):
    y, x = np.asarray(y, float), np.asarray(x, float)
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))])


def law_of_run(summary: dict, law_json: dict, length_m: float) -> QuasiStaticLaw:
    """The run's quasi-static field from a compaction_law.json (its axial stress column) and the run's
    preload and phi0."""
    try:
        sig = np.asarray(law_json["axial_stress_pa"], float)
        phi = np.asarray(law_json["solid_fraction"], float)
    except (KeyError, TypeError, ValueError):
        raise UserInputError("compaction law: no axial_stress_pa and solid_fraction columns; allowed: a "
                             "compaction_law.json of `tubedem law`") from None
    keep_s, keep_f = [float(sig[0])], [float(phi[0])]
    for a, b in zip(sig[1:], phi[1:]):
        if a > keep_s[-1] and b >= keep_f[-1]:
            keep_s.append(float(a))
            keep_f.append(float(b))
    if len(keep_s) < 3:
        raise UserInputError("compaction law: fewer than 3 rising rows; allowed: a law of `tubedem law`")
    pre = float(summary.get("preload_stress_pa") or 0.0)
    if not pre > 0:
        raise UserInputError("the quasi-static field needs a preloaded run (preload.stress_pa): a bed at zero "
                             "load has no finite G(Sigma) from Sigma = 0 on a Hertzian law")
    if not keep_s[-1] > pre:
        raise UserInputError(f"compaction law: its top ({keep_s[-1]:.3g} Pa) is not above the run's preload ({pre:.3g} Pa); "
                             f"allowed: a law measured beyond the preload")
    return QuasiStaticLaw(np.array(keep_s), np.array(keep_f), pre, float(summary["phi0"]), float(length_m))


def _displacements(first_path, frame_path, piston_start_m: float, depth_edges_m: np.ndarray):
    """(step, mean grain displacement toward the end plate in each bin of Lagrangian depth below the piston
    face's start, grains per bin) of the dump ``frame_path``, by grain id against the dump ``first_path``."""
    from tubedem.io.dumps import read_dump

    first, f = read_dump(first_path)[0], read_dump(frame_path)[0]
    if f.n_atoms != first.n_atoms or not np.array_equal(f["id"], first["id"]):
        raise UserInputError(f"{frame_path}: not the same grains as the first dump; allowed: a run whose "
                             f"grains all stay in the tube")
    b = np.digitize(piston_start_m - first["z"], depth_edges_m) - 1
    ok = (b >= 0) & (b < depth_edges_m.size - 1)
    counts = np.bincount(b[ok], minlength=depth_edges_m.size - 1)
    with np.errstate(invalid="ignore"):
        mean = np.bincount(b[ok], weights=(first["z"] - f["z"])[ok], minlength=counts.size) / counts
    return int(f.timestep), mean, counts


def quasi_static_of_run(run, law_json: dict, friction_length_m: float, time_scale_s: float, *,
                        continua: dict | None = None) -> dict:
    """One preloaded run against the quasi-static field in both forms (module docstring).

    ``run``: a :class:`tubedem.api.RunResult` with dumps; ``friction_length_m``: l_f = delta/(mu_mob K);
    ``time_scale_s``: l_f/a0, the unit of t~;
    ``continua``: optional {name: (time_s, axial stress at the piston)} of full continuum solutions, the
    preload included, each set beside it under its name. Returns, per form, the piston stress over the DEM's minus 1 at the
    last frame and its median over the frames from t~ = EARLIEST_SCALED_TIME; the displacement profile at
    the last frame, as the depth where w falls to half the travel, the form's over the DEM's, and the
    rms of the difference over the travel; and the histories behind them."""
    from tubedem.analysis.stability import thermo_rows
    from tubedem.geometry import PistonMotion
    from tubedem.io.dumps import frame_step
    from tubedem.io.logs import read_stage_log

    s = run.summary
    law = law_of_run(s, law_json, friction_length_m)
    log = read_stage_log(run.path)
    steps, f_pist = thermo_rows(log, "F_pist")
    motion = PistonMotion.of_run(s)
    stop = motion.stroke_end_step
    keep = steps > 0 if stop is None else (steps > 0) & (steps <= stop)
    steps, p_dem = steps[keep].astype(float), f_pist[keep] / run.section.area_m2
    t = steps * run.dt_s
    travel = motion.start_z_m - motion.face_z_m(steps)
    late = t >= EARLIEST_SCALED_TIME * time_scale_s
    out = {"friction_length_m": friction_length_m, "time_scale_s": time_scale_s, "preload_pa": law.preload_pa,
           "phi_pre": law.phi_pre, "time_s": t.tolist(), "travel_m": travel.tolist(), "piston_dem_pa": p_dem.tolist()}
    d = float(s["particle_diameter_m"])
    edges = np.arange(0.0, float(s["bed_length_m"]) + d, d)
    paths = run.dump_paths()
    if len(paths) < 2:
        raise UserInputError(f"{run.path}: fewer than 2 dumps; allowed: a run with output.frames >= 2")
    # the last frame of the stroke: a held or unloaded piston's later frames are not a loading field
    last = paths[-1] if stop is None else [q for q in paths if frame_step(q) <= stop][-1]
    step_last, w_dem, counts = _displacements(paths[0], last, motion.start_z_m, edges)
    h = 0.5 * (edges[1:] + edges[:-1])
    x_last = float(motion.start_z_m - motion.face_z_m([step_last])[0])
    full = counts >= 0.5 * np.median(counts[counts > 0])
    out["profile"] = {"step": step_last, "travel_m": x_last, "depth_m": h[full].tolist(), "dem_m": w_dem[full].tolist()}
    for name, (tc, pc) in (continua or {}).items():
        pcon = np.interp(t, np.asarray(tc, float), np.asarray(pc, float), left=np.nan, right=np.nan)
        out[f"piston_{name}_pa"] = pcon.tolist()
        rel = pcon / p_dem - 1.0
        out[name] = {"piston_over_dem_last": float(rel[-1]),
                     "piston_over_dem_late_median": float(np.nanmedian(rel[late])) if late.any() else math.nan}
    # the DEM's own decay: ln sigma_zz against the distance below the face over the moving zone, last frame
    l_fit = _stress_decay_length(run, law.preload_pa, 2.0 * d, step_last)
    out["stress_decay_length_m"] = l_fit
    out["in_situ_compaction_over_law"] = _in_situ(law, h[full], w_dem[full], x_last, run, step_last, 2.0 * d)
    for name, length in (("", friction_length_m), ("_fitted_length", l_fit)):
        qs = QuasiStaticLaw(law.sigma_pa, law.phi, law.preload_pa, law.phi_pre, length)
        for form in FORMS:
            p_qs = qs.piston_stress_pa(travel, form)
            p_end = float(qs.piston_stress_pa([x_last], form)[0])
            w_qs = qs.displacement_m(h[full], p_end, form)
            if not name:
                out[f"piston_{form}_pa"] = p_qs.tolist()
                out["profile"][f"{form}_m"] = w_qs.tolist()
            rel = p_qs / p_dem - 1.0
            out[form + name] = {
                "piston_over_dem_last": float(rel[-1]),
                "piston_over_dem_late_median": float(np.nanmedian(rel[late])) if late.any() else math.nan,
                "half_depth_over_dem": _half_depth(h[full], w_qs, x_last) / _half_depth(h[full], w_dem[full], x_last),
                "displacement_rms_over_travel": float(np.sqrt(np.nanmean((w_qs - w_dem[full]) ** 2)) / x_last)}
    return out


def _half_depth(h, w, travel) -> float:
    """The first depth at which w falls below half the travel (linear between bins)."""
    w = np.asarray(w, float)
    below = np.nonzero(w < 0.5 * travel)[0]
    if below.size == 0 or below[0] == 0:
        return math.nan
    j = int(below[0])
    return float(h[j - 1] + (w[j - 1] - 0.5 * travel) / (w[j - 1] - w[j]) * (h[j] - h[j - 1]))


def _last_profile(run, step: int):
    """(distance below the piston face, sigma_zz) of the profiles.csv frame nearest ``step``."""
    from tubedem.geometry import PistonMotion

    pr = run.profiles
    k = int(np.argmin(np.abs(np.asarray(pr.step) - step)))
    zp = float(PistonMotion.of_run(run.summary).face_z_m(np.asarray(pr.step)[k:k + 1])[0])
    return zp - np.asarray(pr.z_m, float), np.asarray(pr.sigma_zz_pa, float)[k]


def _stress_decay_length(run, preload_pa: float, exclude_m: float, step: int) -> float:
    """-1/slope of ln sigma_zz against the distance below the face, over the slices more than ``exclude_m``
    below it that carry twice the preload or more (the moving zone), at the profile frame nearest ``step``."""
    s, sig = _last_profile(run, step)
    ok = (s > exclude_m) & np.isfinite(sig) & (sig >= 2.0 * preload_pa)
    if ok.sum() < 4:
        return math.nan
    slope = np.polyfit(s[ok], np.log(sig[ok]), 1)[0]
    return float(-1.0 / slope) if slope < 0 else math.nan


def _in_situ(law: QuasiStaticLaw, h, w, travel: float, run, step: int, exclude_m: float) -> dict:
    """The DEM's own compaction c = -dw/dh (Lagrangian, over 3 diameters) against the law's c at the
    stress the grains carry now (profiles.csv, at their present distance s = h + w - X below the face):
    the median of their ratio over the depths loaded to twice the preload or more, and its quartiles."""
    h, w = np.asarray(h, float), np.asarray(w, float)
    k = 3
    if h.size < 2 * k + 2:
        return {"median": math.nan, "quartiles": [math.nan, math.nan], "depths": 0}
    c = -(w[2 * k:] - w[:-2 * k]) / (h[2 * k:] - h[:-2 * k])
    hc, wc = h[k:-k], w[k:-k]
    s_prof, sig_prof = _last_profile(run, step)
    order = np.argsort(s_prof)
    sig = np.interp(hc + wc - travel, s_prof[order], sig_prof[order], left=np.nan, right=np.nan)
    ok = np.isfinite(sig) & (sig >= 2.0 * law.preload_pa) & (hc + wc - travel > exclude_m)
    ratio = c[ok] / law.compaction(sig[ok])
    ratio = ratio[np.isfinite(ratio)]
    if ratio.size < 3:
        return {"median": math.nan, "quartiles": [math.nan, math.nan], "depths": int(ratio.size)}
    return {"median": float(np.median(ratio)), "quartiles": [float(x) for x in np.percentile(ratio, [25, 75])],
            "depths": int(ratio.size)}


def quasi_static_of_runs(runs, law_path, histories, also: dict | None = None) -> tuple[list[dict], list[dict]]:
    """Every preloaded run of a regime sweep against the quasi-static field: ``runs`` the
    :class:`tubedem.api.RunResult`, ``histories`` :func:`tubedem.study.regime.regime_of_runs`' (their
    calibrations and the continuum's piston stress, set beside as 'continuum'); ``also``: {name: the
    histories of another continuum of the same runs}, each set beside under its name. Returns (one dict a
    run, with its piston speed and t~ at the end; the runs left out, each with its one-line reason)."""
    import json

    try:
        law_json = json.loads(open(law_path, encoding="utf-8").read())
    except (OSError, ValueError) as exc:
        raise UserInputError(f"compaction law {law_path}: cannot be read ({exc.__class__.__name__})") from None
    # a run's name is unique within one sweep, its piston speed tells two sweeps' runs apart
    def key(h):
        return h["run"], float(h["calibration"]["piston_speed_m_s"])

    by_name = {(r.path.name, float(r.summary["piston_speed_m_s"])): r for r in runs}
    others = {name: {key(h): h for h in hs} for name, hs in (also or {}).items()}
    out, left = [], []
    for h in histories:
        cal = h["calibration"]
        run = by_name.get(key(h))
        if run is None:
            continue
        continua = {name: (g["piston_continuum"]["time_s"], g["piston_continuum"]["axial_stress_pa"])
                    for name, g in (("continuum", h), *((n, o.get(key(h))) for n, o in others.items()))
                    if g and g.get("piston_continuum")}
        try:
            q = quasi_static_of_run(run, law_json, float(cal["friction_length_m"]), float(cal["time_s"]),
                                    continua=continua)
        except (UserInputError, ValueError, KeyError) as exc:      # a damaged dump or log, a law out of range
            left.append({"label": h["run"], "status": "not measured", "error": f"{exc.__class__.__name__}: {exc}"
                         if not isinstance(exc, UserInputError) else str(exc)})
            continue
        q.update(run=h["run"], piston_speed_m_s=float(cal["piston_speed_m_s"]), mach_piston=float(cal["mach_piston"]),
                 scaled_time_end=float(q["time_s"][-1]) / float(cal["time_s"]))
        out.append(q)
    return out, left


def quasi_static_numbers(q: dict) -> dict:
    """One run's result of :func:`quasi_static_of_runs` without its histories and profile: the numbers."""
    keep = ("run", "piston_speed_m_s", "mach_piston", "scaled_time_end", "friction_length_m", "stress_decay_length_m",
            "in_situ_compaction_over_law", "preload_pa", "phi_pre", "total", "added", "total_fitted_length",
            "added_fitted_length", "continuum")
    return {k: q[k] for k in keep if k in q}
