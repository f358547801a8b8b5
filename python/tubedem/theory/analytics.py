"""Closed-form and ODE results of the Hill & Kapila theory of piston compaction with wall friction.

Hill & Kapila, sections 4 and 5 (the equations are in docs/theory.md, sections 1.5-1.8): the
zero-friction compaction shock (section 4.1: for any law by the root of the jump conditions, in
closed form for the Hill & Kapila law), the quasi-static friction wave (section 4.2:
p~ = P(t) e^{-h~} with the volume constraint, mapped to the Eulerian frame), the developed
friction-wave speed and the Janssen decay of a bed of fixed solid fraction, the critical piston
Mach number, the asymptotic shock strength and the inertialess approximation (section 4.3: ODEs
for the shock position and the piston pressure, solved with scipy's solve_ivp), and the heating of
a half-space wall (section 5: constant flux, Duhamel integral, time to melt). The Janssen decay and
the wall heating are in SI units; everything else is dimensionless in the compressibility scaling
of ``tubedem.theory.compaction`` (p~ = S0 p, h~ = h/l_f, t~ = a0 t/l_f, M = u/a0, psi = rho0/rho).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.integrate import cumulative_trapezoid, quad, solve_ivp
from scipy.optimize import brentq

from tubedem.theory.compaction import CompactionLaw, HillKapilaLaw


# ------------------------------------------------------------------------------------------
# Shock jump conditions (section 4.1)
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ShockState:
    """A compaction shock into the bed at rest: Lagrangian (= Eulerian, the bed ahead being at rest
    and undeformed) speed ``speed`` W, pressure behind ``pressure`` (p~ = M W), specific volume ratio
    ``psi`` (1 - psi = M/W), particle Mach number behind ``particle_mach`` M."""

    speed: float
    pressure: float
    psi: float
    particle_mach: float

    def phi(self, phi0: float) -> float:
        """Solid fraction behind the shock, phi0/psi."""
        return phi0 / self.psi


def _check_mach(mach: float) -> None:
    if not (mach > 0.0 and math.isfinite(mach)):
        raise ValueError(f"piston Mach number must be > 0, got {mach}")


def zero_friction_shock_hk(mach_piston: float, phi0: float) -> ShockState:
    """Closed form for the Hill & Kapila law: W = (M_p/(2 eps)) [1 + sqrt(1 + 4 eps^2/M_p^2)]."""
    _check_mach(mach_piston)
    eps = 1.0 - phi0
    w = (mach_piston + math.sqrt(mach_piston**2 + 4.0 * eps**2)) / (2.0 * eps)
    p = mach_piston * w
    return ShockState(w, p, 1.0 - mach_piston / w, mach_piston)


def zero_friction_shock(mach_piston: float, law: CompactionLaw) -> ShockState:
    """Steady shock driven by a frictionless piston, for any law: the root of p (1 - psi(p)) = M_p^2
    (from p = M_p W and 1 - psi = M_p/W). Assumes the Hugoniot is admissible (psi convex in p)."""
    _check_mach(mach_piston)
    target = mach_piston**2

    def g(p):
        return p * float(law.one_minus_psi(p)) - target

    hi = max(target, 1e-12)
    while g(hi) < 0.0:
        hi *= 2.0
    p = brentq(g, 0.0, hi, xtol=1e-15, rtol=1e-14, maxiter=500)
    w = p / mach_piston
    return ShockState(w, p, 1.0 - float(law.one_minus_psi(p)), mach_piston)


def _zero_slope_speed(law: CompactionLaw) -> float:
    """Lagrangian sound speed of the undisturbed bed (1 when S0 is the law's own slope)."""
    return float(np.sqrt(-law.dpt_dpsi(law.psi(0.0))))


def shock_speed_of_pressure(y, law: CompactionLaw):
    """Shock speed W(y) = sqrt(y/(1 - psi(y))) for a shock of pressure y into the bed at rest
    (HK law: sqrt(1 + y/eps)); tends to the sound speed as y -> 0."""
    y = np.asarray(y, float)
    if isinstance(law, HillKapilaLaw):
        return np.sqrt(1.0 + y / law.eps)
    tiny = y < 1e-9
    safe = np.where(tiny, 1.0, y)
    w = np.sqrt(safe / law.one_minus_psi(safe))
    return np.where(tiny, _zero_slope_speed(law), w)


def shock_particle_mach_of_pressure(y, law: CompactionLaw):
    """Particle Mach number behind a shock of pressure y into the bed at rest: M = y/W(y)."""
    y = np.asarray(y, float)
    return y / shock_speed_of_pressure(y, law)


# ------------------------------------------------------------------------------------------
# Friction wave, critical Mach, Janssen (sections 4.2, 4.3)
# ------------------------------------------------------------------------------------------
def friction_wave_speed(mach_piston: float, phi0: float, phi1: float = 1.0) -> float:
    """Developed friction-wave speed M_fw = M_p phi1/(phi1 - phi0) (M_p/(1 - phi0) for phi1 = 1):
    mass conservation, the bed behind the wave being compacted to phi1 and moving with the piston."""
    return mach_piston * phi1 / (phi1 - phi0)


def critical_piston_mach(phi0: float, phi1: float = 1.0) -> float:
    """Piston Mach number above which the friction wave is supersonic: (phi1 - phi0)/phi1."""
    return (phi1 - phi0) / phi1


def asymptotic_shock_pressure(mach_piston: float, law: CompactionLaw) -> float:
    """Long-time leading-shock pressure: 0 below M_crit; above it the shock rides on the friction
    wave at W = M_fw, so y solves (1 - psi(y)) W^2 = y (HK law: (M_p^2 - eps^2)/eps)."""
    w = friction_wave_speed(mach_piston, law.phi0, law.phi_max)
    c0 = _zero_slope_speed(law)
    if w <= c0:
        return 0.0
    if isinstance(law, HillKapilaLaw):
        return (mach_piston**2 - law.eps**2) / law.eps

    def g(y):
        return float(law.one_minus_psi(y)) * w * w - y

    hi = 1.0
    while g(hi) > 0.0:
        hi *= 2.0
    lo = min(1e-6, 0.5 * hi)
    while g(lo) <= 0.0 and lo > 1e-200:  # g ~ y (W^2/c0^2 - 1) > 0 for small y
        lo *= 0.01
    return brentq(g, lo, hi, xtol=1e-14, rtol=1e-13)


def janssen_stress_pa(x_m, sigma_piston_pa: float, length_m: float):
    """Axial stress Sigma(x) = sigma_p exp(-x/l) in a bed of fixed solid fraction, l = delta/(mu_w K)."""
    return sigma_piston_pa * np.exp(-np.asarray(x_m, float) / length_m)


# ------------------------------------------------------------------------------------------
# Quasi-static limit (section 4.2)
# ------------------------------------------------------------------------------------------
def _volume_integral(P: float, law: CompactionLaw) -> float:
    """F(P) = int_0^P (1 - psi(p))/p dp: the volume displaced per unit area by the field P e^{-h}."""
    c0 = -1.0 / float(law.dpt_dpsi(law.psi(0.0)))

    def g(p):
        return float(law.one_minus_psi(p)) / p if p > 1e-12 else c0

    first = quad(g, 0.0, min(P, 1.0), limit=200)[0]
    if P <= 1.0:
        return first
    return first + quad(lambda s: float(law.one_minus_psi(math.exp(s))), 0.0, math.log(P), limit=200)[0]


def quasi_static_piston_pressure(t, mach_piston: float, law: CompactionLaw):
    """Piston pressure P(t~) of the quasi-static friction wave, from F(P) = M_p t with P(0) = 0
    (HK law: P = eps (e^{M_p t/eps} - 1))."""
    _check_mach(mach_piston)
    t = np.asarray(t, float)
    if isinstance(law, HillKapilaLaw):
        return law.eps * np.expm1(mach_piston * t / law.eps)
    out = np.empty(t.shape)
    for idx, ti in np.ndenumerate(t):
        target = mach_piston * ti
        if target <= 0.0:
            out[idx] = 0.0
            continue
        hi = max(target, 1e-6)
        while _volume_integral(hi, law) < target:
            hi *= 4.0
        out[idx] = brentq(lambda P: _volume_integral(P, law) - target, 0.0, hi, rtol=1e-12)
    return out[()] if out.ndim == 0 else out


def _integrated_psi(h, P: float, law: CompactionLaw):
    """int_0^h psi(P e^{-h'}) dh' on sorted or unsorted h >= 0 (closed form for the HK law)."""
    h = np.asarray(h, float)
    if isinstance(law, HillKapilaLaw):
        eps = law.eps
        if P <= 0.0:
            return h.copy()
        lp = math.log(P)
        return law.phi0 * h + eps * (np.logaddexp(math.log(eps) + h, lp) - np.logaddexp(math.log(eps), lp))
    hmax = float(np.max(h)) if h.size else 0.0
    grid = np.linspace(0.0, max(hmax, 1e-12), 20001)
    vals = cumulative_trapezoid(law.psi(P * np.exp(-grid)), grid, initial=0.0)
    return np.interp(h, grid, vals)


@dataclass(frozen=True)
class FieldSnapshot:
    """Fields at one time: Lagrangian h~, Eulerian x~ (piston at M_p t~), pressure p~ (equal to the
    dimensionless axial stress S0 Sigma/kappa), psi, phi and particle Mach number M."""

    t: float
    h: np.ndarray
    x: np.ndarray
    p: np.ndarray
    psi: np.ndarray
    phi: np.ndarray
    M: np.ndarray


def quasi_static_fields(h, t: float, mach_piston: float, law: CompactionLaw) -> FieldSnapshot:
    """Quasi-static friction wave at time t~: p = P e^{-h}, psi = psi(p),
    M = M_p (1 - psi(p))/(1 - psi(P)) (from the mass equation), x = M_p t + int_0^h psi dh."""
    h = np.asarray(h, float)
    P = float(quasi_static_piston_pressure(t, mach_piston, law))
    p = P * np.exp(-h)
    psi = law.psi(p)
    if P > 0.0:
        M = mach_piston * law.one_minus_psi(p) / float(law.one_minus_psi(P))
    else:
        M = np.zeros_like(h)
    x = mach_piston * t + _integrated_psi(h, P, law)
    return FieldSnapshot(t, h, x, p, psi, law.phi0 / psi, M)


def developed_front_width(law: CompactionLaw, lo: float = 0.05, hi: float = 0.95) -> float:
    """Eulerian width (in l_f) of the developed quasi-static compaction field between the points
    where the compaction degree c = (phi - phi0)/(phi1 - phi0) is ``lo`` and ``hi``.

    Once P exceeds p(hi) the profile translates unchanged: width = int_{p_lo}^{p_hi} psi(p)/p dp."""
    p_lo, p_hi = law.S0_per_pa * law.pressure_pa(law.phi0 + np.array([lo, hi]) * (law.phi_max - law.phi0))
    return quad(lambda s: float(law.psi(math.exp(s))), math.log(p_lo), math.log(p_hi), limit=200)[0]


def profile_width(x, phi, phi0: float, phi1: float = 1.0, lo: float = 0.05, hi: float = 0.95) -> float:
    """Distance between the points where a monotone decreasing compaction profile phi(x) passes the
    compaction degrees ``hi`` and ``lo`` (linear interpolation; nan if a level is not reached)."""
    x = np.asarray(x, float)
    c = (np.asarray(phi, float) - phi0) / (phi1 - phi0)
    pts = []
    for level in (hi, lo):
        above = np.nonzero(c >= level)[0]
        if above.size == 0 or above[-1] + 1 >= c.size:
            return float("nan")
        j = above[-1]
        frac = (c[j] - level) / (c[j] - c[j + 1])
        pts.append(x[j] + frac * (x[j + 1] - x[j]))
    return float(pts[1] - pts[0])


# ------------------------------------------------------------------------------------------
# Inertialess approximation (section 4.3)
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class InertialessSolution:
    """Leading shock at h~ = shock_h with pressure y = P e^{-h_s}, quasi-static field P e^{-h~} behind.

    Arrays against t~: piston pressure P, shock position shock_h (Lagrangian = Eulerian), shock
    pressure shock_p, shock speed shock_speed."""

    mach_piston: float
    law: CompactionLaw
    t: np.ndarray
    P: np.ndarray
    shock_h: np.ndarray
    shock_p: np.ndarray
    shock_speed: np.ndarray

    def fields(self, i: int, h) -> FieldSnapshot:
        """Fields at output time index i on Lagrangian points h (undisturbed ahead of the shock)."""
        h = np.asarray(h, float)
        t, P, hs = float(self.t[i]), float(self.P[i]), float(self.shock_h[i])
        behind = h < hs
        p = np.where(behind, P * np.exp(-h), 0.0)
        psi = self.law.psi(p)
        x = np.where(behind, self.mach_piston * t + _integrated_psi(np.minimum(h, hs), P, self.law), h)
        ys = float(self.shock_p[i])
        ms = float(shock_particle_mach_of_pressure(ys, self.law))
        dlnp = (self.mach_piston - ms) / float(self.law.one_minus_psi(P) - self.law.one_minus_psi(ys))
        M = np.where(behind, self.mach_piston - dlnp * (self.law.one_minus_psi(P) - self.law.one_minus_psi(p)), 0.0)
        return FieldSnapshot(t, h, x, p, psi, self.law.phi0 / psi, M)


def _inertialess_rhs(law: CompactionLaw, mach_piston: float):
    def rhs(_t, z):
        hs, lnP = z
        y = math.exp(lnP - hs)
        w = float(shock_speed_of_pressure(y, law))
        ms = y / w
        # psi(y) - psi(P) written as (1 - psi(P)) - (1 - psi(y)) to avoid cancellation near psi = 1
        den = float(law.one_minus_psi(math.exp(lnP)) - law.one_minus_psi(y))
        return [w, (mach_piston - ms) / den]

    return rhs


def solve_inertialess(mach_piston: float, law: CompactionLaw, t_end: float, t_eval=None,
                      rtol: float = 1e-9) -> InertialessSolution:
    """Integrate dh_s/dt = W(y), d ln P/dt = (M_p - M_s(y))/(psi(y) - psi(P)), y = P e^{-h_s},
    from P(0) = P_sw, h_s(0) = 0 (friction coefficient 1 in this scaling).

    The right side is 0/0 at t = 0; the regular solution starts as ln(P/P_sw) = r t with
    r = c W0/(W0 + c), c = -M_s'(P_sw)/psi'(P_sw), and the integration starts there at t = 1e-7."""
    _check_mach(mach_piston)
    if not t_end > 0.0:
        raise ValueError(f"t_end must be > 0, got {t_end}")
    sw = zero_friction_shock(mach_piston, law)
    P0, W0 = sw.pressure, sw.speed
    dy = 1e-6 * P0
    dms = float(shock_particle_mach_of_pressure(P0 + dy, law) - shock_particle_mach_of_pressure(P0 - dy, law)) / (2 * dy)
    dpsi = float(law.psi(P0 + dy) - law.psi(P0 - dy)) / (2 * dy)
    c = -dms / dpsi
    r = c * W0 / (W0 + c)
    t0 = 1e-7
    if t_eval is None:
        t_eval = np.linspace(0.0, t_end, 401)
    t_eval = np.asarray(t_eval, float)
    sol = solve_ivp(_inertialess_rhs(law, mach_piston), (t0, t_end), [W0 * t0, math.log(P0) + r * t0],
                    method="LSODA", rtol=rtol, atol=1e-12, t_eval=np.clip(t_eval, t0, t_end),
                    dense_output=False)
    if not sol.success:
        raise RuntimeError(f"inertialess integration failed: {sol.message}")
    hs, lnP = sol.y
    start = t_eval <= t0
    hs = np.where(start, W0 * t_eval, hs)
    lnP = np.where(start, math.log(P0) + r * t_eval, lnP)
    y = np.exp(lnP - hs)
    return InertialessSolution(mach_piston, law, t_eval, np.exp(lnP), hs, y,
                               np.asarray(shock_speed_of_pressure(y, law), float))


# ------------------------------------------------------------------------------------------
# Wall heating (section 5), SI units
# ------------------------------------------------------------------------------------------
def heat_penetration_coefficient(k_w_m_k: float, rho_kg_m3: float, c_j_kg_k: float) -> float:
    """b_w = sqrt(k rho c) (J m^-2 K^-1 s^-1/2) of the wall material."""
    return math.sqrt(k_w_m_k * rho_kg_m3 * c_j_kg_k)


def wall_heat_flux_w_m2(mu: float, phi, K: float, sigma_pa, u_m_s):
    """Frictional work rate at the wall q_w = tau_w u = (mu phi) (K Sigma) u (W/m^2)."""
    return mu * np.asarray(phi, float) * K * np.asarray(sigma_pa, float) * np.asarray(u_m_s, float)


def wall_temperature_rise_constant_flux(t_s, q_w_m2: float, b_w: float):
    """T_w - T0 = 2 q sqrt(t/pi)/b_w for a constant flux into a half-space wall (K)."""
    return 2.0 * q_w_m2 * np.sqrt(np.asarray(t_s, float) / math.pi) / b_w


def wall_temperature_rise_duhamel(t_s, q_of_t: Callable[[float], float], b_w: float):
    """T_w - T0 = (1/(b_w sqrt(pi))) int_0^t q(s) (t - s)^{-1/2} ds for a flux history q(s) (W/m^2).

    The 1/sqrt singularity is removed by s = t - w^2: the integral becomes 2 int_0^sqrt(t) q(t - w^2) dw."""
    t = np.asarray(t_s, float)
    out = np.empty(t.shape)
    for idx, ti in np.ndenumerate(t):
        if ti <= 0.0:
            out[idx] = 0.0
            continue
        rt = math.sqrt(ti)
        out[idx] = 2.0 * quad(lambda w: q_of_t(ti - w * w), 0.0, rt, limit=200, epsrel=1e-10)[0]
    out /= b_w * math.sqrt(math.pi)
    return out[()] if out.ndim == 0 else out


def wall_temperature_rise_sampled(t_s, q_w_m2, b_w: float):
    """Duhamel integral for a sampled flux (q linear between samples, t_s[0] = 0): exact product
    integration of the 1/sqrt(t - s) kernel; returns T_w - T0 at every sample time. Uniform grids
    use an FFT convolution (O(n log n)); others an O(n^2) sum in blocks of bounded memory."""
    t = np.asarray(t_s, float)
    q = np.asarray(q_w_m2, float)
    if t.ndim != 1 or t.shape != q.shape or t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
        raise ValueError("t_s must start at 0 and increase strictly; q_w_m2 must match it")
    dt = np.diff(t)
    if np.all(np.abs(dt - dt[0]) <= 1e-9 * dt[0]):
        return _duhamel_uniform(q, float(dt[0])) / (b_w * math.sqrt(math.pi))
    slope = np.diff(q) / dt
    alpha = q[:-1] - slope * t[:-1]
    out = np.empty(t.size)
    rows = max(1, 2_000_000 // max(t.size, 1))  # O(n^2) work in blocks of bounded memory
    for i0 in range(0, t.size, rows):
        tn = t[i0:i0 + rows, None]
        ta = np.clip(tn - t[None, :-1], 0.0, None)  # t_n - t_k
        tb = np.clip(tn - t[None, 1:], 0.0, None)  # t_n - t_{k+1}
        seg = (alpha + slope * tn) * 2.0 * (np.sqrt(ta) - np.sqrt(tb)) - slope * (2.0 / 3.0) * (ta**1.5 - tb**1.5)
        out[i0:i0 + rows] = seg.sum(axis=1)
    return out / (b_w * math.sqrt(math.pi))


def wall_temperature_rise_slices(t_s, q_w_m2, b_w: float):
    """(t_s, rise): the Duhamel rise of :func:`wall_temperature_rise_sampled` at every sample of each
    column (a wall slice) of the flux ``q_w_m2`` (samples x slices, W/m^2); samples not starting at
    t = 0 gain a zero-flux one there (the wall is cold before the first)."""
    t, q = np.asarray(t_s, float), np.nan_to_num(np.asarray(q_w_m2, float))
    if t[0] != 0.0:
        t, q = np.concatenate([[0.0], t]), np.vstack([np.zeros(q.shape[1]), q])
    return t, np.column_stack([wall_temperature_rise_sampled(t, q[:, j], b_w) for j in range(q.shape[1])])


def post_shock_wall_flux_w_m2(piston_speed_m_s: float, law: CompactionLaw, rho_solid_kg_m3: float,
                              K: float, mu: float) -> dict:
    """Frictional heat flux into the wall just behind the zero-friction shock (the constant state
    the paper assumes "after the leading shock passes"): q_w = mu phi K Sigma u_p, SI units."""
    from tubedem.theory.compaction import kappa_from_lateral_ratio, sound_speed_m_s

    kappa = kappa_from_lateral_ratio(K)
    a0 = sound_speed_m_s(kappa, law.phi0 * rho_solid_kg_m3, law.S0_per_pa)
    sw = zero_friction_shock(piston_speed_m_s / a0, law)
    sigma = kappa * sw.pressure / law.S0_per_pa
    phi = sw.phi(law.phi0)
    return {"a0_m_s": a0, "mach_piston": piston_speed_m_s / a0, "shock_speed_m_s": sw.speed * a0,
            "pressure_pa": sw.pressure / law.S0_per_pa, "axial_stress_pa": sigma, "phi": phi,
            "q_w_m2": float(wall_heat_flux_w_m2(mu, phi, K, sigma, piston_speed_m_s))}


def _duhamel_uniform(q, dt: float):
    """int_0^{t_n} q(s) (t_n - s)^{-1/2} ds for q linear between uniform samples: a convolution of q
    with the hat-function weights A(m) (rising half) + B(m) (falling half), m = n - k, minus the
    missing rising half of the first sample. Differences of powers are written without cancellation."""
    m = np.arange(q.size, dtype=float)
    r0, r1 = np.sqrt(m), np.sqrt(m + 1.0)
    d_sqrt = 1.0 / (r0 + r1)  # sqrt(m+1) - sqrt(m)
    d_32 = (3.0 * m * m + 3.0 * m + 1.0) / (r1**3 + r0**3)  # (m+1)^1.5 - m^1.5
    a = 2.0 * (m + 1.0) * d_sqrt - (2.0 / 3.0) * d_32
    b = np.zeros_like(m)
    # B(m) = (2/3)(m^1.5 - (m-1)^1.5) - 2 (m-1)(sqrt(m) - sqrt(m-1)), m >= 1: shift of the above
    b[1:] = (2.0 / 3.0) * d_32[:-1] - 2.0 * (m[1:] - 1.0) * d_sqrt[:-1]
    from scipy.signal import fftconvolve

    w = a + b
    conv = fftconvolve(q, w)[: q.size] if q.size > 64 else np.convolve(q, w)[: q.size]
    out = math.sqrt(dt) * (conv - q[0] * a)
    out[0] = 0.0
    return out


def time_to_melt_s(delta_t_k: float, b_w: float, q_w_m2: float | None = None,
                   q_of_t: Callable[[float], float] | None = None, t_max_s: float = 1.0) -> float:
    """Time for the wall surface to rise by ``delta_t_k`` (e.g. T_melt - T0): pi (b_w dT/(2 q))^2 for
    a constant flux, else the root of the Duhamel integral (inf if not reached by ``t_max_s``)."""
    if delta_t_k <= 0.0:
        return 0.0
    if q_of_t is None:
        if q_w_m2 is None or q_w_m2 <= 0.0:
            return math.inf
        return math.pi * (b_w * delta_t_k / (2.0 * q_w_m2)) ** 2

    def g(t):
        return float(wall_temperature_rise_duhamel(t, q_of_t, b_w)) - delta_t_k

    if g(t_max_s) < 0.0:
        return math.inf
    return brentq(g, 0.0, t_max_s, rtol=1e-10, xtol=1e-15)
