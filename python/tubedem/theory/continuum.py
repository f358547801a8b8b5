"""Full 1-D continuum solution of piston-driven compaction in a tube with wall friction.

Solves the Lagrangian mass and momentum equations of Hill & Kapila, section 3 (the "full numerical
solution" of section 4.3 and its Fig. 4; equations and scheme in docs/theory.md, section 1.7), in
the compressibility scaling of ``tubedem.theory.compaction`` (p~ = S0 p, h~ = h/l_f, t~ = a0 t/l_f,
M = u/a0, psi = rho0/rho):  d psi/dt = dM/dh,  dM/dt = -d(p + q)/dh - c_f p, with c_f = 1 (c_f = 0:
no friction; a preloaded bed's wall can hold its preload's share too, ``preload``) and q a von
Neumann-Richtmyer plus linear artificial viscosity. Staggered finite
volumes (psi in cells, M at nodes; conservative, so captured shocks obey the jump conditions) are
advanced with the L-stable two-stage SDIRK scheme; each stage is one tridiagonal Newton solve in
the nodal velocities. The implicit step is essential: the Lagrangian sound speed
Z = sqrt(-dp/dpsi) grows as e^{M_p t/eps} at the piston, so the step is set by the shock region
only. Only the disturbed part of the tube (plus a buffer) is solved. The friction term assumes that
the bed slides forward (u >= 0), which holds behind the leading shock in every case computed here
(docs/hill-kapila-notes.md, item 5).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg.lapack import dgtsv

from tubedem.theory.analytics import zero_friction_shock
from tubedem.theory.compaction import CompactionLaw

_GAMMA = 1.0 - 1.0 / math.sqrt(2.0)  # SDIRK2 (Alexander), stiffly accurate and L-stable


@dataclass
class ContinuumSolution:
    """Result of ``solve_piston``. Profiles are stored at ``times`` (rows): cell values ``p`` (p~,
    equal to the dimensionless axial stress S0 Sigma/kappa), ``psi`` (rho0/rho) on ``h_cells``, nodal
    particle Mach number ``M`` and Eulerian positions ``x_nodes`` on ``h_nodes``. The history arrays
    (every step) hold the tracked leading shock (Lagrangian position, pressure just behind it) and
    the piston pressure."""

    law: CompactionLaw
    mach_piston: float
    friction: float
    h_nodes: np.ndarray
    times: np.ndarray
    p: np.ndarray
    psi: np.ndarray
    M: np.ndarray
    x_nodes: np.ndarray
    hist_t: np.ndarray
    hist_shock_h: np.ndarray
    hist_shock_p: np.ndarray
    hist_piston_p: np.ndarray
    n_steps: int = 0
    n_newton: int = 0
    stats: dict = field(default_factory=dict)

    @property
    def h_cells(self) -> np.ndarray:
        return 0.5 * (self.h_nodes[1:] + self.h_nodes[:-1])

    @property
    def phi(self) -> np.ndarray:
        return self.law.phi0 / self.psi

    @property
    def x_cells(self) -> np.ndarray:
        return 0.5 * (self.x_nodes[:, 1:] + self.x_nodes[:, :-1])

    def dimensional(self, scaling) -> dict:
        """Profiles in SI units with a ``tubedem.theory.compaction.Scaling``: t_s, h_m, x_m, p_pa,
        sigma_pa (axial stress kappa p), u_m_s."""
        return {"t_s": self.times * scaling.time_s, "h_m": self.h_nodes * scaling.length_m,
                "x_m": self.x_nodes * scaling.length_m, "p_pa": self.p * scaling.pressure_pa,
                "sigma_pa": self.p * scaling.axial_stress_pa, "u_m_s": self.M * scaling.speed_m_s}

    def shock_at(self, t: float) -> tuple[float, float]:
        """Tracked (Lagrangian shock position, shock pressure) interpolated to time t."""
        return (float(np.interp(t, self.hist_t, self.hist_shock_h)),
                float(np.interp(t, self.hist_t, self.hist_shock_p)))


class _Stepper:
    """Implicit SDIRK2 stepping of the staggered Lagrangian system on the active cells."""

    def __init__(self, law, mach, friction, dh, c_quad, c_lin, preload=0.0, slip_mach=1.0):
        self.law, self.mach, self.cf, self.dh = law, mach, friction, dh
        self.cq, self.cl = c_quad, c_lin
        self.psi_min = law.psi_min
        self.pre, self.slip = preload, slip_mach

    def _state(self, d, bpsi, a, z):
        psi = bpsi + (a / self.dh) * d
        p = self.law.pt_of_psi(psi)
        dp = self.law.dpt_dpsi(psi)
        comp = d < 0.0
        q = np.where(comp, self.cq * d * d - self.cl * z * d, 0.0)
        dq = np.where(comp, 2.0 * self.cq * d - self.cl * z, 0.0)
        return psi, p, dp, q, dq

    def _feasible_start(self, m, bpsi, a):
        """Blend the guess m with a velocity field that shares the compression among cells in
        proportion to their remaining compressibility, so that every psi stays above psi_min."""
        d = np.diff(m)
        psi = bpsi + (a / self.dh) * d
        if np.all(psi > self.psi_min):
            return m
        cap = np.maximum(bpsi - self.psi_min, 0.0)
        total = cap.sum() * self.dh / a
        drop = m[0] - m[-1]
        if total <= drop:
            return None
        d_f = -drop * cap / cap.sum()
        m_f = m[0] + np.concatenate([[0.0], np.cumsum(d_f)])
        psi_f = bpsi + (a / self.dh) * d_f
        dpsi = psi - psi_f
        with np.errstate(divide="ignore", invalid="ignore"):
            lim = np.where(dpsi < 0.0, 0.9 * (psi_f - self.psi_min) / -dpsi, np.inf)
        theta = min(1.0, float(lim.min()))
        return m_f + theta * (m - m_f)

    def stage(self, m0, bpsi, bm, a, tol, max_iter=30):
        """Solve M = bm - a [(s_i - s_{i-1})/dh + c_f (p_{i-1} + p_i)/2 + c_f p_pre tanh(M_i/M_s)],
        psi = bpsi + a dM/dh for interior nodal M (m0: guess with boundary values set; p_pre = 0 without a
        preload's friction). Returns (M, psi, iterations)."""
        m = self._feasible_start(m0.copy(), bpsi, a)
        if m is None:
            return None
        r_dh, acf = a / self.dh, 0.5 * a * self.cf
        n = m.size - 1
        # the impedance in the linear viscosity is frozen at the starting guess: exact Newton
        z = np.sqrt(-self.law.dpt_dpsi(bpsi + r_dh * np.diff(m)))
        for it in range(1, max_iter + 1):
            d = np.diff(m)
            psi, p, dp, q, dq = self._state(d, bpsi, a, z)
            s = p + q
            ds = dp * r_dh + dq
            dpd = dp * r_dh
            res = m[1:n] - bm[1:n] + r_dh * (s[1:] - s[:-1]) + acf * (p[:-1] + p[1:])
            diag = 1.0 - r_dh * (ds[1:] + ds[:-1]) + acf * (dpd[:-1] - dpd[1:])
            if self.pre > 0.0:
                # the wall's hold on the preload, Coulomb in the direction of slip (tanh of M/slip: a bed
                # at rest carries none of it, one sliding faster than slip all of it)
                th = np.tanh(m[1:n] / self.slip)
                res = res + 2.0 * acf * self.pre * th
                diag = diag + 2.0 * acf * self.pre * (1.0 - th * th) / self.slip
            upper = r_dh * ds[1:-1] + acf * dpd[1:-1]
            lower = r_dh * ds[1:-1] - acf * dpd[1:-1]
            *_, delta, info = dgtsv(lower, diag, upper, -res, 1, 1, 1, 1)
            if info != 0 or not np.all(np.isfinite(delta)):
                return None
            step = np.zeros(n + 1)
            step[1:n] = delta
            dpsi = r_dh * np.diff(step)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):     # masked entries
                lim = np.where(dpsi < 0.0, 0.9 * (psi - self.psi_min) / -dpsi, np.inf)
            lam = min(1.0, float(lim.min()))
            m += lam * step
            if lam == 1.0 and np.max(np.abs(delta)) < tol:
                d = np.diff(m)
                return m, bpsi + r_dh * d, it
        return None

    def step(self, psi, m, dt, tol, m_guess=None):
        """One SDIRK2 step; returns (psi, M, newton iterations) or None if a stage failed.
        ``m_guess``: predicted end-of-step velocities (e.g. extrapolated from the last step)."""
        a = _GAMMA * dt
        g1 = m if m_guess is None else m + _GAMMA * (m_guess - m)
        s1 = self.stage(g1, psi, m, a, tol)
        if s1 is None:
            return None
        m1, psi1, it1 = s1
        c = (1.0 - _GAMMA) / _GAMMA
        bpsi = psi + c * (psi1 - psi)
        bm = m + c * (m1 - m)
        bm[0], bm[-1] = m[0], m[-1]
        g2 = m + (m1 - m) / _GAMMA
        s2 = self.stage(g2, bpsi, bm, a, tol)
        if s2 is None:
            return None
        m2, psi2, it2 = s2
        return psi2, m2, it1 + it2


def _half_crossing(p, j0, level, h_cells, dh):
    below = np.nonzero(p[j0:] < level)[0]
    if below.size == 0 or j0 + int(below[0]) == 0:
        return float("nan")
    j = j0 + int(below[0])
    return float(h_cells[j - 1] + (p[j - 1] - level) / (p[j - 1] - p[j]) * dh)


def locate_shock(h_cells, p, t, dh, friction=1.0, c0=1.0):
    """Leading shock in a captured profile: (Lagrangian position h_s, pressure y just behind it);
    (nan, 0) if there is none.

    Only h >= 0.95 c0 t is searched (a shock into the bed at rest is supersonic). There the field
    behind the shock is convex (the e^{-h} friction profile, or flat), so the shock's rear corner is
    the most concave point of p. The smooth profile a few shock widths behind is extrapolated
    (log-linearly) to h_s, the point where p falls to half the extrapolated value."""
    n = p.size
    j_lo = int(max(1.0, (0.95 * c0 * t) / dh - 20.0))
    if j_lo >= n - 2:
        return float("nan"), 0.0
    curv = p[j_lo - 1:-2] - 2.0 * p[j_lo:-1] + p[j_lo + 1:]
    k = j_lo + int(np.argmin(curv))
    if not (curv[k - j_lo] < 0.0 and p[k] > 0.0):
        return float("nan"), 0.0
    hs = _half_crossing(p, k, 0.5 * p[k], h_cells, dh)
    if not math.isfinite(hs):
        return float("nan"), 0.0
    width = max(2.0, (hs - h_cells[k]) / dh)
    jb = max(k - int(math.ceil(2.0 * width)) - 4, 0)
    ja = max(jb - 8, 0)
    slope = 0.0
    if jb > ja and p[ja] > 0.0 and p[jb] > 0.0:
        slope = math.log(p[ja] / p[jb]) / (h_cells[jb] - h_cells[ja])
    y = float(p[jb])
    for _ in range(3):
        hs_new = _half_crossing(p, jb, 0.5 * y, h_cells, dh)
        if not math.isfinite(hs_new):
            break
        hs = hs_new
        y = float(p[jb]) * math.exp(-min(max(slope * (hs - h_cells[jb]), -0.5), 0.5))
    return float(hs), y


def solve_piston(law: CompactionLaw, mach_piston: float, t_end: float, *, friction: float = 1.0,
                 n_cells: int = 2000, length: float | None = None, output_times=None,
                 cfl: float = 1.0, dt_max: float | None = None, c_quad: float = 1.0,
                 c_lin: float = 1.0, tol: float = 1e-10, buffer_cells: int = 96,
                 max_steps: int = 200_000, preload: float = 0.0, slip_share: float = 1e-3) -> ContinuumSolution:
    """Impulsively started piston at constant Mach ``mach_piston`` into a bed at rest (dimensionless).

    ``preload``: the scaled axial stress p~_pre the bed carries before the piston moves (its pressures
    p~ are measured from it). By default the wall holds c_f p~ of the added stress only. With
    ``preload`` > 0 it holds c_f (p~ + p~_pre) where the bed slides, as a Coulomb wall does: the preload's part
    is c_f p~_pre tanh(M/M_s), with M_s = ``slip_share`` M_p. A bed at rest carries none of it, so the
    undisturbed bed stays at rest, and a bed sliding much faster than M_s carries all of it.

    The tube h~ in [0, length] (default: 5% beyond the zero-friction shock, the fastest wave) is cut
    into ``n_cells`` equal mass cells; the far end is rigid but is never reached by the disturbance.
    The step is dt = cfl dh/Z(y) with Z(y) the impedance behind the current leading shock (>= the
    sound speed ahead), capped by ``dt_max``; failed Newton solves halve it."""
    if not (mach_piston > 0.0 and math.isfinite(mach_piston)):
        raise ValueError(f"piston Mach number must be > 0, got {mach_piston}")
    if not t_end > 0.0:
        raise ValueError(f"t_end must be > 0, got {t_end}")
    if friction < 0.0:
        raise ValueError(f"friction must be >= 0, got {friction}")
    if n_cells < 20:
        raise ValueError(f"n_cells must be >= 20, got {n_cells}")
    if not (preload >= 0.0 and math.isfinite(preload)):
        raise ValueError(f"preload must be a finite number >= 0, got {preload}")
    if not slip_share > 0.0:
        raise ValueError(f"slip_share must be > 0, got {slip_share}")
    sw = zero_friction_shock(mach_piston, law)
    c0 = float(np.sqrt(-law.dpt_dpsi(1.0)))
    if length is None:
        length = 1.05 * max(sw.speed, c0) * t_end + 1.0
    dh = length / n_cells
    h_nodes = np.linspace(0.0, length, n_cells + 1)
    h_cells = 0.5 * (h_nodes[1:] + h_nodes[:-1])
    if output_times is None:
        output_times = np.linspace(0.0, t_end, 7)
    out_t = np.unique(np.clip(np.asarray(output_times, float), 0.0, t_end))
    dt_max = dt_max if dt_max is not None else math.inf
    stepper = _Stepper(law, mach_piston, friction, dh, c_quad, c_lin, preload, slip_share * mach_piston)
    m_tol = tol * max(mach_piston, 1e-6)

    psi = np.ones(n_cells)
    m = np.zeros(n_cells + 1)
    m[0] = mach_piston
    n_act = min(n_cells, buffer_cells)

    rows = {"p": [], "psi": [], "M": [], "x": []}
    hist_t, hist_h, hist_y, hist_pp = [0.0], [0.0], [sw.pressure], [sw.pressure]

    def record(t):
        p_full = np.zeros(n_cells)
        p_full[:n_act] = law.pt_of_psi(psi[:n_act])
        rows["p"].append(p_full)
        rows["psi"].append(psi.copy())
        rows["M"].append(m.copy())
        rows["x"].append(mach_piston * t + np.concatenate([[0.0], np.cumsum(psi * dh)]))

    t, i_out, n_steps, n_newton, n_retry = 0.0, 0, 0, 0, 0
    while i_out < out_t.size and out_t[i_out] <= 0.0:
        record(0.0)
        i_out += 1
    y_front = sw.pressure
    dt_scale = 1.0
    m_prev, dt_prev = None, 1.0
    while i_out < out_t.size:
        z_front = max(float(law.impedance(max(y_front, 0.0))), c0)
        dt = min(cfl * dh / z_front * dt_scale, dt_max, out_t[i_out] - t)
        guess = None
        if m_prev is not None and m_prev.size == n_act + 1:
            guess = m[:n_act + 1] + (dt / dt_prev) * (m[:n_act + 1] - m_prev)
        if n_steps >= max_steps:
            raise RuntimeError(f"more than {max_steps} steps before t = {out_t[i_out]:.6g}")
        res = stepper.step(psi[:n_act], m[:n_act + 1], dt, m_tol, guess)
        if res is None:
            dt_scale *= 0.5
            n_retry += 1
            if dt_scale < 1e-6:
                raise RuntimeError(f"implicit step failed at t = {t:.6g}")
            continue
        dt_scale = min(1.0, dt_scale * 2.0)
        m_prev, dt_prev = m[:n_act + 1].copy(), dt
        psi[:n_act], m[:n_act + 1], its = res
        t += dt
        n_steps += 1
        n_newton += its
        if t >= out_t[i_out] - 1e-12 * max(1.0, t):
            t = out_t[i_out]
        # grow the active region ahead of the disturbance
        moving = np.nonzero(np.abs(m[:n_act + 1]) > 1e-12 * mach_piston)[0]
        front = int(moving[-1]) if moving.size else 0
        if front + buffer_cells // 2 > n_act and n_act < n_cells:
            n_act = min(n_cells, front + buffer_cells)
        p_act = law.pt_of_psi(psi[:n_act])
        hs, y = locate_shock(h_cells[:n_act], p_act, t, dh, friction, c0)
        if math.isfinite(hs):
            y_front = min(y, sw.pressure)  # friction only weakens the leading shock
        hist_t.append(t)
        hist_h.append(hs)
        hist_y.append(y)
        hist_pp.append(float(p_act[0]) * math.exp(0.5 * friction * dh))
        while i_out < out_t.size and t >= out_t[i_out]:
            record(t)
            i_out += 1
    return ContinuumSolution(
        law=law, mach_piston=mach_piston, friction=friction, h_nodes=h_nodes, times=out_t,
        p=np.array(rows["p"]), psi=np.array(rows["psi"]), M=np.array(rows["M"]),
        x_nodes=np.array(rows["x"]), hist_t=np.array(hist_t), hist_shock_h=np.array(hist_h),
        hist_shock_p=np.array(hist_y), hist_piston_p=np.array(hist_pp), n_steps=n_steps,
        n_newton=n_newton, stats={"retries": n_retry, "dh": dh, "length": length},
    )
