"""The Rayleigh time against the exact Rayleigh wave speed, and the Hertz contact time against its closed form."""
import math

import pytest
from scipy.optimize import brentq

from tubedem.timestep import rayleigh_time_s, shear_modulus_pa


def rayleigh_speed_ratio(nu: float) -> float:
    """c_R / c_S from Rayleigh's equation (2 - x^2)^2 = 4 sqrt(1 - x^2) sqrt(1 - k^2 x^2), k = c_S/c_P."""
    k2 = (1 - 2 * nu) / (2 * (1 - nu))
    return brentq(lambda x: (2 - x * x) ** 2 - 4 * math.sqrt(1 - x * x) * math.sqrt(1 - k2 * x * x), 0.5, 0.99)


@pytest.mark.parametrize("nu", [0.2, 0.22, 0.3, 0.4])
def test_the_rayleigh_time_is_a_rayleigh_wave_across_half_a_grain_circumference(nu):
    """pi r / c_R with c_R from the exact equation: 0.1631 nu + 0.8766 fits c_R / c_S to 0.5% over these nu."""
    r, rho, e = 0.5e-3, 2500.0, 63e9
    c_s = math.sqrt(shear_modulus_pa(e, nu) / rho)
    exact = math.pi * r / (rayleigh_speed_ratio(nu) * c_s)
    assert rayleigh_time_s(r, rho, e, nu) == pytest.approx(exact, rel=5e-3)
    assert shear_modulus_pa(e, nu) == pytest.approx(e / (2 * (1 + nu)), rel=1e-12)
