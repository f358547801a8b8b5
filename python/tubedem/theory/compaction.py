"""Compaction laws phi = f(p) and the reference scales of the Hill & Kapila tube-compaction theory.

The rheology and the scales of Hill & Kapila, sections 2 and 3 (the equations are in
docs/theory.md, sections 1.1-1.4): a compaction law giving the solid volume fraction phi of the bed
as a function of the pressure p (the Hill & Kapila law, or a monotone table measured from DEM,
behind one ``CompactionLaw`` interface), the lateral stress ratio K = sigma_r/Sigma, the axial
stress Sigma = kappa p with kappa = 3/(1 + 2K), the bed's zero-pressure longitudinal sound speed a0
and the friction length l_f. The scaling is the compressibility scaling, under which every result
the paper quotes holds as written: S0 = (1/rho0) d rho/dp at p = 0 = f'(0)/phi0, p~ = S0 p,
psi = rho0/rho = phi0/phi, h~ = h/l_f, t~ = a0 t/l_f, M = u/a0, with a0 = sqrt(kappa/(rho0 S0)) and
l_f = delta/(phi0 mu K); then d psi/dt~ = dM/dh~ and dM/dt~ = -dp~/dh~ - p~. The paper's own S0, the
slope f'(0) of phi(p), is ``slope_per_pa``. Dimensional values are SI (Pa, kg/m^3, m, m/s).
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator


class CompactionLaw(ABC):
    """A loading law phi = f(p), f(0) = phi0, increasing, bounded by ``phi_max``.

    Dimensional methods take pressures in Pa measured from the initial (reference) state; the
    dimensionless methods use p~ = S0 p and psi = phi0/phi (module docstring).
    """

    phi0: float
    S0_per_pa: float

    @property
    def phi_max(self) -> float:
        """Solid fraction of the fully compacted state (phi1; 1 for the Hill & Kapila law)."""
        return 1.0

    @property
    def slope_per_pa(self) -> float:
        """f'(0) = d phi/dp at p = 0 (the paper's "zero-pressure slope")."""
        return self.phi0 * self.S0_per_pa

    @property
    def psi_min(self) -> float:
        """rho0/rho of the fully compacted state, phi0/phi_max."""
        return self.phi0 / self.phi_max

    # dimensional forms -------------------------------------------------------------------
    @abstractmethod
    def phi(self, p_pa):
        """Solid fraction at pressure ``p_pa``."""

    @abstractmethod
    def pressure_pa(self, phi):
        """Pressure (Pa) at which the bed reaches solid fraction ``phi``."""

    def dphi_dp(self, p_pa):
        """d phi/dp (1/Pa) at pressure ``p_pa`` (from dp~/dpsi)."""
        p = np.asarray(p_pa, float)
        psi = self.psi(self.S0_per_pa * p)
        return -self.S0_per_pa * (self.phi0 / psi) / psi / self.dpt_dpsi(psi)

    # dimensionless forms (p~ = S0 p, psi = phi0/phi) -----------------------------------------
    def psi(self, pt):
        """Specific volume ratio rho0/rho at dimensionless pressure ``pt``."""
        return self.phi0 / self.phi(np.asarray(pt, float) / self.S0_per_pa)

    def pt_of_psi(self, psi):
        """Dimensionless pressure at specific volume ratio ``psi`` (inverse of ``psi``)."""
        return self.S0_per_pa * self.pressure_pa(self.phi0 / np.asarray(psi, float))

    @abstractmethod
    def dpt_dpsi(self, psi):
        """d p~/d psi (negative); minus its square root is the Lagrangian impedance Z."""

    def impedance(self, pt):
        """Lagrangian impedance Z = sqrt(-dp~/dpsi) at dimensionless pressure ``pt`` (1 at p = 0)."""
        return np.sqrt(-self.dpt_dpsi(self.psi(pt)))

    def one_minus_psi(self, pt):
        """1 - psi(p~), the volumetric strain; overridden where cancellation matters."""
        return 1.0 - self.psi(pt)


@dataclass(frozen=True)
class HillKapilaLaw(CompactionLaw):
    """The Hill & Kapila law 1 - phi = (1 - phi0)^2 / ((1 - phi0) + f'(0) p).

    ``S0_per_pa`` is the zero-pressure compressibility (1/rho0) d rho/dp = f'(0)/phi0 (see module
    docstring); use ``from_slope`` to give the paper's slope f'(0) instead. Dimensionless form:
    psi(p~) = phi0 + eps^2/(eps + p~), eps = 1 - phi0, impedance Z = 1 + p~/eps.
    """

    phi0: float
    S0_per_pa: float = 1.0

    def __post_init__(self):
        if not 0.0 < self.phi0 < 1.0:
            raise ValueError(f"phi0 must be in (0, 1), got {self.phi0}")
        if not self.S0_per_pa > 0.0:
            raise ValueError(f"S0_per_pa must be > 0, got {self.S0_per_pa}")

    @classmethod
    def from_slope(cls, phi0: float, dphi_dp_per_pa: float) -> "HillKapilaLaw":
        """Build from the paper's zero-pressure slope f'(0) = d phi/dp (1/Pa)."""
        return cls(phi0, dphi_dp_per_pa / phi0)

    @property
    def eps(self) -> float:
        return 1.0 - self.phi0

    def phi(self, p_pa):
        p = np.asarray(p_pa, float)
        return 1.0 - self.eps**2 / (self.eps + self.slope_per_pa * p)

    def pressure_pa(self, phi):
        phi = np.asarray(phi, float)
        return (self.eps**2 / (1.0 - phi) - self.eps) / self.slope_per_pa

    def dphi_dp(self, p_pa):
        p = np.asarray(p_pa, float)
        return self.slope_per_pa * self.eps**2 / (self.eps + self.slope_per_pa * p) ** 2

    def psi(self, pt):
        return self.phi0 + self.eps**2 / (self.eps + np.asarray(pt, float))

    def one_minus_psi(self, pt):
        pt = np.asarray(pt, float)
        return self.eps * pt / (self.eps + pt)

    def pt_of_psi(self, psi):
        return self.eps**2 / (np.asarray(psi, float) - self.phi0) - self.eps

    def dpt_dpsi(self, psi):
        return -self.eps**2 / (np.asarray(psi, float) - self.phi0) ** 2

    def impedance(self, pt):
        return 1.0 + np.asarray(pt, float) / self.eps


class TabulatedLaw(CompactionLaw):
    """A measured compaction law: monotone (PCHIP) interpolation of phi through (p_pa, phi) rows.

    The first row is the initial state (phi0 = phi[0]); pressures are measured from it, so a DEM
    table starting at a preload p_ref has p_ref subtracted (kept as ``p_ref_pa``). S0 defaults to
    the interpolant's slope at the first row (or the first secant if PCHIP's end slope vanishes)
    divided by phi0 (override with ``S0_per_pa``: for a
    Hertzian bed the zero-load slope is ill-defined and a0 must be taken at the preload).
    Beyond the last row phi follows a hyperbolic tail matching value and slope and tending to
    ``phi_limit`` (default 1); below the first row it is extended linearly (tension, only met in
    numerical undershoots).
    """

    def __init__(self, p_pa, phi, S0_per_pa: float | None = None, phi_limit: float = 1.0):
        p = np.asarray(p_pa, float).ravel()
        f = np.asarray(phi, float).ravel()
        if p.size != f.size or p.size < 3:
            raise ValueError("need at least 3 (p, phi) rows of equal length")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(f))):
            raise ValueError("table contains non-finite values")
        if np.any(np.diff(p) <= 0.0):
            raise ValueError("pressures must be strictly increasing")
        if np.any(np.diff(f) <= 0.0):
            raise ValueError("phi must be strictly increasing with pressure (monotone compaction)")
        if not (0.0 < f[0] and f[-1] < phi_limit <= 1.0):
            raise ValueError("need 0 < phi[0] and phi[-1] < phi_limit <= 1")
        if p[0] < 0.0:
            raise ValueError("pressures must be >= 0")
        self.p_ref_pa = float(p[0])
        self._p = p - p[0]
        self._phi = f
        self._f = PchipInterpolator(self._p, f, extrapolate=False)
        self._df = self._f.derivative()
        self.phi0 = float(f[0])
        self._phi_limit = float(phi_limit)
        slope0 = float(self._df(0.0))
        if not slope0 > 0.0:
            # PCHIP's one-sided end slope can vanish, which would make the bed rigid at zero load
            # (an infinite impedance): start on the first secant instead, a cubic Hermite that stays
            # monotone (PCHIP's next slope is at most three secants, Fritsch & Carlson)
            slope0 = float((f[1] - f[0]) / (self._p[1] - self._p[0]))
            d = self._df(self._p)
            d[0] = slope0
            self._f = CubicHermiteSpline(self._p, f, d, extrapolate=False)
            self._df = self._f.derivative()
        self._slope0 = slope0
        self.S0_per_pa = float(S0_per_pa) if S0_per_pa is not None else slope0 / self.phi0
        if not self.S0_per_pa > 0.0:
            raise ValueError("zero-pressure slope is not positive; give S0_per_pa at the preload")
        self._p_end, self._phi_end = float(self._p[-1]), float(f[-1])
        self._slope_end = float(self._df(self._p_end))
        if not self._slope_end > 0.0:
            self._slope_end = (f[-1] - f[-2]) / (self._p[-1] - self._p[-2])
        self._tail_b = (self._phi_limit - self._phi_end) / self._slope_end
        self._build_inverse()

    @property
    def phi_max(self) -> float:
        return self._phi_limit

    def _build_inverse(self):
        # Dense monotone resampling so that p(phi) is the inverse of phi(p) to interpolation accuracy.
        segments = [np.linspace(a, b, 65)[:-1] for a, b in zip(self._p[:-1], self._p[1:])]
        pd = np.concatenate(segments + [self._p[-1:]])
        fd = self._f(pd)
        keep = np.concatenate([[True], np.diff(fd) > 0.0])
        self._p_of_phi = PchipInterpolator(fd[keep], pd[keep], extrapolate=False)
        self._dp_dphi = self._p_of_phi.derivative()

    def _pieces(self, p_pa, table, below, above):
        """The table inside [0, p_end], the linear start below it, the hyperbolic tail above it."""
        p = np.asarray(p_pa, float)
        out = np.empty_like(p)
        lo, hi = p < 0.0, p > self._p_end
        mid = ~(lo | hi)
        out[mid] = table(p[mid])
        out[lo] = below(p[lo])
        out[hi] = above(p[hi] - self._p_end, self._tail_b, self._phi_limit - self._phi_end)
        return out[()] if out.ndim == 0 else out

    def phi(self, p_pa):
        return self._pieces(p_pa, self._f, lambda p: self.phi0 + self._slope0 * p,
                            lambda dp, b, gap: self._phi_limit - gap * b / (b + dp))

    def dphi_dp(self, p_pa):
        return self._pieces(p_pa, self._df, lambda p: np.full_like(p, self._slope0),
                            lambda dp, b, gap: gap * b / (b + dp) ** 2)

    def pressure_pa(self, phi):
        f = np.asarray(phi, float)
        out = np.empty_like(f)
        lo, hi = f < self.phi0, f > self._phi_end
        mid = ~(lo | hi)
        out[mid] = self._p_of_phi(f[mid])
        out[lo] = (f[lo] - self.phi0) / self._slope0
        b, dl = self._tail_b, self._phi_limit - self._phi_end
        with np.errstate(divide="ignore", invalid="ignore"):
            out[hi] = self._p_end + b * (dl / (self._phi_limit - f[hi]) - 1.0)
        return out[()] if out.ndim == 0 else out

    def dpt_dpsi(self, psi):
        psi = np.asarray(psi, float)
        phi = self.phi0 / psi
        p = self.pressure_pa(phi)
        # dp~/dpsi = S0 (dp/dphi)(dphi/dpsi), dphi/dpsi = -phi/psi
        return -self.S0_per_pa * (phi / psi) / self.dphi_dp(p)


# ------------------------------------------------------------------------------------------
# Stress state, sound speed and lengths (dimensional, SI)
# ------------------------------------------------------------------------------------------
def lateral_ratio_from_poisson(nu: float) -> float:
    """Lateral stress ratio K = sigma_r/Sigma = nu/(1 - nu) under uniaxial strain."""
    if not 0.0 <= nu < 1.0:
        raise ValueError(f"Poisson's ratio must be in [0, 1), got {nu}")
    return nu / (1.0 - nu)


def kappa_from_lateral_ratio(K: float) -> float:
    """kappa = Sigma/p = 3/(1 + 2K) (p = (Sigma + 2 K Sigma)/3)."""
    if K < 0.0:
        raise ValueError(f"K must be >= 0, got {K}")
    return 3.0 / (1.0 + 2.0 * K)


def pressure_from_axial_stress(sigma_pa, K: float):
    """Mean pressure p = Sigma (1 + 2K)/3 from the axial compressive stress Sigma (Pa)."""
    return np.asarray(sigma_pa, float) / kappa_from_lateral_ratio(K)


def axial_stress_from_pressure(p_pa, K: float):
    """Axial compressive stress Sigma = kappa p (Pa)."""
    return np.asarray(p_pa, float) * kappa_from_lateral_ratio(K)


def sound_speed_m_s(kappa: float, rho0_kg_m3: float, S0_per_pa: float) -> float:
    """Zero-pressure longitudinal sound speed a0 = sqrt(kappa/(rho0 S0)) of the bed (m/s).

    rho0 is the bed's initial (bulk) density, S0 the compressibility (1/rho0) d rho/dp."""
    return math.sqrt(kappa / (rho0_kg_m3 * S0_per_pa))


def friction_length_m(delta_m: float, phi0: float, mu: float, K: float) -> float:
    """Friction length l_f = delta/(phi0 mu K) (m): the e-folding length of the stress in mass
    coordinates, and the Janssen length of the initial bed (wall friction mu phi0)."""
    return delta_m / (phi0 * mu * K)


def janssen_length_m(delta_m: float, mu_w: float, K: float) -> float:
    """Janssen decay length delta/(mu_w K) of a bed of fixed solid fraction (m).

    mu_w is the friction the bed as a whole sees at the wall (mu phi in the Hill & Kapila model;
    the mobilised ratio wall shear / wall normal stress in a DEM bed)."""
    return delta_m / (mu_w * K)


def delta_circle_m(diameter_m: float) -> float:
    """Area over perimeter of a circular tube, D/4 (m)."""
    return 0.25 * diameter_m


@dataclass(frozen=True)
class Scaling:
    """Reference scales of the dimensionless theory (compressibility scaling, module docstring).

    length_m = l_f, speed_m_s = a0, time_s = l_f/a0, pressure_pa = 1/S0, so that
    p = p~ * pressure_pa, Sigma = kappa p, u = M * speed_m_s, h = h~ * length_m, t = t~ * time_s.
    """

    phi0: float
    S0_per_pa: float
    rho0_kg_m3: float
    K: float
    delta_m: float
    mu: float

    @classmethod
    def from_bed(cls, law: CompactionLaw, rho_solid_kg_m3: float, delta_m: float, mu: float,
                 K: float) -> "Scaling":
        """Scales for a bed of grain density ``rho_solid_kg_m3`` obeying ``law``."""
        return cls(law.phi0, law.S0_per_pa, law.phi0 * rho_solid_kg_m3, K, delta_m, mu)

    @property
    def kappa(self) -> float:
        return kappa_from_lateral_ratio(self.K)

    @property
    def speed_m_s(self) -> float:
        return sound_speed_m_s(self.kappa, self.rho0_kg_m3, self.S0_per_pa)

    @property
    def length_m(self) -> float:
        return friction_length_m(self.delta_m, self.phi0, self.mu, self.K)

    @property
    def time_s(self) -> float:
        return self.length_m / self.speed_m_s

    @property
    def pressure_pa(self) -> float:
        return 1.0 / self.S0_per_pa

    @property
    def axial_stress_pa(self) -> float:
        return self.kappa / self.S0_per_pa

    def mach(self, u_m_s):
        return np.asarray(u_m_s, float) / self.speed_m_s

    def paper_literal_factors(self) -> dict:
        """Factors from this scaling to the literal one (S0 = f'(0), h = int phi dx, l_f = delta/(mu K)):
        pressures x phi0, times x 1/phi0, Lagrangian speeds x phi0 (docs/theory.md)."""
        return {"pressure": self.phi0, "time": 1.0 / self.phi0, "lagrangian_speed": self.phi0}
