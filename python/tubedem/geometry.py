"""Tube cross-sections: area, perimeter, delta = A/P, containment, wall normals and wall overlaps.

The continuum theory needs the section only through delta = A/P, the area-to-perimeter ratio of
Hill & Kapila, section 3 (D/4 for a circle, w_x w_y / (2 (w_x + w_y)) for a rectangle; see
docs/theory.md); the DEM side needs the wall geometry to place grains, to find their overlaps with
the walls and to resolve wall forces into normal and shear parts. Two sections share one
interface: ``CircularSection`` (a cylinder wall) and ``RectangularSection`` (four plane walls),
both centred on the z axis; :class:`PistonMotion` moves the piston face along it. Lengths in m,
areas in m^2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np


@dataclass(frozen=True)
class CircularSection:
    """Circular tube of inner diameter ``diameter_m`` centred on the z axis."""

    diameter_m: float
    kind: ClassVar[str] = "circle"

    @property
    def radius_m(self) -> float:
        return 0.5 * self.diameter_m

    @property
    def half_extent_m(self) -> float:
        """Half-width of the smallest square box (centred on the axis) holding the section."""
        return self.radius_m

    @property
    def half_widths_m(self) -> tuple[float, float]:
        """Half-widths of the bounding box along x and y."""
        return self.radius_m, self.radius_m

    @property
    def inradius_m(self) -> float:
        """Largest distance from a wall a point of the section can have."""
        return self.radius_m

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

    def wall_overlaps(self, x, y, r) -> list[np.ndarray]:
        """Overlap of every sphere with each wall (one wall: the cylinder); positive where it touches."""
        return [np.hypot(x, y) + r - self.radius_m]

    def inset_area_m2(self, margin_m: float) -> float:
        """Area left for centres kept ``margin_m`` from the wall."""
        return math.pi * (self.radius_m - margin_m) ** 2

    def random_xy(self, n: int, rng: np.random.Generator, margin_m: float = 0.0):
        """``n`` points (x, y) uniform over the section shrunk by ``margin_m`` (scalar or per point) from the wall."""
        a = self.radius_m - np.asarray(margin_m, float)
        if np.any(a <= 0):
            raise ValueError(f"a margin of {np.max(margin_m):g} m leaves no room in a circle of radius {self.radius_m:g} m")
        u = rng.random((n, 2))
        rho = a * np.sqrt(u[:, 0])
        t = 2.0 * math.pi * u[:, 1]
        return rho * np.cos(t), rho * np.sin(t)

    def as_dict(self) -> dict:
        return {"kind": self.kind, "diameter_m": self.diameter_m, "area_m2": self.area_m2,
                "perimeter_m": self.perimeter_m, "delta_m": self.delta_m}


@dataclass(frozen=True)
class RectangularSection:
    """Rectangular tube of inner widths ``width_x_m`` by ``width_y_m`` centred on the z axis.

    The walls are the planes x = +-width_x_m/2 and y = +-width_y_m/2.
    """

    width_x_m: float
    width_y_m: float
    kind: ClassVar[str] = "rectangle"

    def __post_init__(self):
        if not (self.width_x_m > 0 and self.width_y_m > 0):
            raise ValueError(f"rectangle widths must be > 0, got {self.width_x_m!r} x {self.width_y_m!r}")

    @property
    def half_widths_m(self) -> tuple[float, float]:
        return 0.5 * self.width_x_m, 0.5 * self.width_y_m

    @property
    def half_extent_m(self) -> float:
        """Half-width of the smallest square box (centred on the axis) holding the section."""
        return 0.5 * max(self.width_x_m, self.width_y_m)

    @property
    def inradius_m(self) -> float:
        return 0.5 * min(self.width_x_m, self.width_y_m)

    @property
    def area_m2(self) -> float:
        return self.width_x_m * self.width_y_m

    @property
    def perimeter_m(self) -> float:
        return 2.0 * (self.width_x_m + self.width_y_m)

    @property
    def delta_m(self) -> float:
        """Area over perimeter, w/4 for a square of side w (as D/4 for a circle)."""
        return self.area_m2 / self.perimeter_m

    def _wall_distances(self, x, y):
        hx, hy = self.half_widths_m
        return hx - np.abs(np.asarray(x, float)), hy - np.abs(np.asarray(y, float))

    def contains(self, x, y, r=0.0, tol=0.0):
        """True where a sphere of radius ``r`` centred at (x, y) lies inside the tube (within ``tol``)."""
        return self.wall_gap(x, y, r) >= -tol

    def outward_normal(self, x, y):
        """Unit outward normal (nx, ny) of the wall nearest to (x, y).

        Ties (the diagonals, and the axis of a square) go to the x walls; on x = 0 or y = 0 the
        normal points to +x or +y.
        """
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        dx, dy = self._wall_distances(x, y)
        to_x = dx <= dy
        sx = np.where(x >= 0, 1.0, -1.0)
        sy = np.where(y >= 0, 1.0, -1.0)
        return np.where(to_x, sx, 0.0), np.where(to_x, 0.0, sy)

    def wall_gap(self, x, y, r):
        """Distance from a sphere's surface to the nearest wall (negative where it overlaps a wall)."""
        dx, dy = self._wall_distances(x, y)
        return np.minimum(dx, dy) - np.asarray(r, float)

    def wall_overlaps(self, x, y, r) -> list[np.ndarray]:
        """Overlap of every sphere with each pair of plane walls (a corner grain touches two)."""
        hx, hy = self.half_widths_m
        return [np.abs(x) + r - hx, np.abs(y) + r - hy]

    def inset_area_m2(self, margin_m: float) -> float:
        """Area left for centres kept ``margin_m`` from every wall."""
        hx, hy = self.half_widths_m
        return 4.0 * (hx - margin_m) * (hy - margin_m)

    def random_xy(self, n: int, rng: np.random.Generator, margin_m: float = 0.0):
        """``n`` points (x, y) uniform over the section shrunk by ``margin_m`` (scalar or per point) from every wall."""
        hx, hy = self.half_widths_m
        m = np.asarray(margin_m, float)
        ax, ay = hx - m, hy - m
        if np.any(ax <= 0) or np.any(ay <= 0):
            raise ValueError(f"a margin of {np.max(m):g} m leaves no room in a {self.width_x_m:g} x {self.width_y_m:g} m rectangle")
        u = rng.random((n, 2))
        return ax * (2.0 * u[:, 0] - 1.0), ay * (2.0 * u[:, 1] - 1.0)

    def as_dict(self) -> dict:
        return {"kind": self.kind, "width_x_m": self.width_x_m, "width_y_m": self.width_y_m,
                "area_m2": self.area_m2, "perimeter_m": self.perimeter_m, "delta_m": self.delta_m}


Section = CircularSection | RectangularSection


@dataclass(frozen=True)
class PistonMotion:
    """The piston's path through one piston stage, one value instead of five.

    The face starts at ``start_z_m`` (the top of the bed, m) and moves toward the end plate (z = 0) at
    ``speed_m_s`` with steps of ``dt_s``; it stands still from ``held_from_step`` on when the piston
    was held (piston.hold_frames), and backs out at the same speed from ``reversed_from_step`` on when
    it was unloaded (piston.unload); None where it was not.
    """

    start_z_m: float
    speed_m_s: float
    dt_s: float
    held_from_step: int | None = None
    reversed_from_step: int | None = None

    @classmethod
    def of_run(cls, summary: dict) -> "PistonMotion":
        """The motion of a finished run, from its summary.json."""
        return cls(float(summary["bed_length_m"]), float(summary["piston_speed_m_s"]), float(summary["timestep_s"]),
                   summary.get("piston_held_from_step"), summary.get("piston_reversed_from_step"))

    @property
    def stroke_end_step(self) -> int | None:
        """The last step of the stroke into the bed (None: the piston never stopped)."""
        return self.held_from_step if self.held_from_step is not None else self.reversed_from_step

    def backing(self, step: float) -> bool:
        """Whether the piston backs out of the bed at ``step``."""
        return self.reversed_from_step is not None and step > self.reversed_from_step

    def face_z_m(self, steps):
        """The piston face at the given steps of the stage, m."""
        steps = np.asarray(steps, float)
        stop = self.stroke_end_step
        travel = steps if stop is None else np.minimum(steps, float(stop))
        if self.reversed_from_step is not None:
            travel = travel - np.maximum(steps - float(self.reversed_from_step), 0.0)
        return self.start_z_m - self.speed_m_s * travel * self.dt_s
