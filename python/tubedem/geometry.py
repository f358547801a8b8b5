"""Tube cross-sections: area, perimeter, hydraulic length delta = A/P, containment and wall normals.

The continuum theory (Hill & Kapila, seeds/000, section 3) needs the section only through
delta = A/P, the area-to-perimeter ratio (D/4 for a circle); the DEM side needs the wall geometry
to place grains and to resolve wall forces into normal and shear parts. All lengths in metres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CircularSection:
    """Circular tube of inner diameter ``diameter_m`` centred on the z axis."""

    diameter_m: float

    @property
    def radius_m(self) -> float:
        return 0.5 * self.diameter_m

    @property
    def area_m2(self) -> float:
        return math.pi * self.radius_m**2

    @property
    def perimeter_m(self) -> float:
        return math.pi * self.diameter_m

    @property
    def delta_m(self) -> float:
        """Area over perimeter, D/4 for a circle."""
        return self.area_m2 / self.perimeter_m

    def contains(self, x, y, r=0.0, tol=0.0):
        """True where a sphere of radius ``r`` centred at (x, y) lies inside the tube (within ``tol``)."""
        rho = np.hypot(np.asarray(x, float), np.asarray(y, float))
        return rho + np.asarray(r, float) <= self.radius_m + tol

    def outward_normal(self, x, y):
        """Unit outward wall normal (nx, ny) at the wall point nearest to (x, y).

        At the axis, where the direction is undefined, the normal is taken as +x; a grain there
        cannot touch the wall anyway.
        """
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        rho = np.hypot(x, y)
        safe = np.where(rho > 0, rho, 1.0)
        nx = np.where(rho > 0, x / safe, 1.0)
        ny = np.where(rho > 0, y / safe, 0.0)
        return nx, ny

    def wall_gap(self, x, y, r):
        """Distance from a sphere's surface to the wall (negative where it overlaps the wall)."""
        return self.radius_m - (np.hypot(np.asarray(x, float), np.asarray(y, float)) + np.asarray(r, float))
