"""The uniaxial-strain cell: a scene's bed strained along the tube at one constant rate, loaded and unloaded.

The law a continuum shock needs (Hill & Kapila section 4.1; docs/theory.md 2.11) is the bed's
sigma_zz(phi) under uniaxial strain at the rate the shock strains it. A slow piston measures it at
one low rate and from a bed with loose end layers, and a faster piston no longer strains the bed
uniformly. The cell has neither limit: the scene's grains are relaxation-packed (Menikoff & Kober
section 4.1) in a bed periodic along the tube, inside the scene's own tube wall, and LIGGGHTS
shrinks the period at a constant engineering rate (``inputs/in.cell``, ``fix deform ... remap v``)
with the grains on the affine velocity field, so every grain is strained alike at any rate. Each
thermo line is one point of the law: the cell's solid fraction, the stresses from the contact virial
plus the kinetic part about the affine flow (compressive positive, Pa), and the wall's normal
stress. The run directory holds the scene, the packing, the script and its variables, the log,
``cell.csv`` (the points) and ``cell.json`` (what ran); :func:`read_cell` reads it back. A cell
directory is tubedem's own: it is made new and nothing outside it is written.
"""
from __future__ import annotations

import csv
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tubedem.engines.includes import cell_script_text
from tubedem.engines.liggghts import LaunchProfile, Liggghts, Stage
from tubedem.engines.stages import material_values
from tubedem.errors import RunDirError, UserInputError, value_range
from tubedem.geometry import CircularSection
from tubedem.io.atomic import write_json_atomic
from tubedem.io.datafile import write_data
from tubedem.packing.relaxation import relax
from tubedem.packing.shrink import sphere_volume
from tubedem.scene import Scene

__all__ = ["CellSpec", "run_cell", "read_cell", "is_cell_dir", "CELL_COLUMNS", "RATE_RANGE_PER_S"]

RATE_RANGE_PER_S = (0.1, 1.0e5)       # strain rates the cell accepts, 1/s
CELL_COLUMNS = ("step", "time_s", "branch", "strain", "solid_fraction", "sigma_zz_pa", "sigma_xx_pa",
                "sigma_yy_pa", "pressure_pa", "wall_normal_stress_pa", "lateral_ratio", "kinetic_energy_j")
BRANCHES = {-1: "load", 0: "hold", 1: "unload"}     # by the sign of the affine velocity gradient
POINTS_PER_BRANCH = 400               # thermo lines over the loading branch's largest strain


@dataclass(frozen=True)
class CellSpec:
    """One cell run: engineering compressive ``strain_rate_per_s``, loaded until sigma_zz exceeds
    ``max_stress_pa`` (or the strain ``max_strain``), held at that strain for ``hold_s``, unloaded
    until sigma_zz falls below ``end_stress_fraction`` of its top; the period ``length_d`` grain diameters long
    at the scene's phi0 (``solid_fraction``: another phi0), packed with ``seed`` (default: the scene's)."""

    strain_rate_per_s: float
    max_stress_pa: float = 1.5e7
    max_strain: float = 0.12
    end_stress_fraction: float = 0.01
    hold_s: float = 0.0
    length_d: float = 20.0
    seed: int | None = None
    solid_fraction: float | None = None
    processes: int = 2

    def check(self) -> None:
        """One line naming the option and what is allowed, before anything runs."""
        lo, hi = RATE_RANGE_PER_S
        if not (math.isfinite(self.strain_rate_per_s) and lo <= self.strain_rate_per_s <= hi):
            raise UserInputError(f"--rate {self.strain_rate_per_s:g}: must be {value_range(lo=lo, hi=hi, unit='1/s')}")
        if not (math.isfinite(self.max_stress_pa) and 1e3 <= self.max_stress_pa <= 1e9):
            raise UserInputError(f"--max-stress-pa {self.max_stress_pa:g}: must be {value_range(lo=1e3, hi=1e9, unit='Pa')}")
        if not (0.001 <= self.max_strain <= 0.3):
            raise UserInputError(f"--max-strain {self.max_strain:g}: must be {value_range(lo=0.001, hi=0.3)}")
        if not (0.0 < self.end_stress_fraction < 1.0):
            raise UserInputError(f"--end-stress-fraction {self.end_stress_fraction:g}: must be {value_range(lo=0, hi=1, lo_open=True, hi_open=True)}")
        if not (math.isfinite(self.hold_s) and 0.0 <= self.hold_s <= 1.0):
            raise UserInputError(f"--hold-s {self.hold_s:g}: must be {value_range(lo=0, hi=1, unit='s')}")
        if not (6.0 <= self.length_d <= 1000.0):
            raise UserInputError(f"--length-d {self.length_d:g}: must be {value_range(lo=6, hi=1000)} (grain diameters)")
        if not (1 <= self.processes <= 64):
            raise UserInputError(f"--np {self.processes}: must be {value_range('an integer', 1, 64)}")


def _values(scene: Scene, spec: CellSpec, r: np.ndarray, length_m: float) -> tuple[dict, int]:
    dt = scene.piston_step_s(float(r.min()))
    steps_max = spec.max_strain / (spec.strain_rate_per_s * dt)
    every = max(1, int(steps_max // POINTS_PER_BRANCH))
    if every >= 10:
        every -= every % 10              # ten samples of sigma_zz per block for the stop tests
    blocks = int(math.ceil(steps_max / every)) + 1
    hold_every = every * max(1, int(spec.hold_s / (dt * every * POINTS_PER_BRANCH)))
    hold = hold_every * int(math.ceil(spec.hold_s / (dt * hold_every))) if spec.hold_s > 0 else 0
    v = material_values(scene, "piston", dt, float(r.max()))
    v.pop("gravity", None)          # the cell has no gravity (rolling and cohesion are refused before)
    v |= {"data": "packing/cell.data", "grain_volume": float(np.sum(sphere_volume(r))),
          "strain_rate": spec.strain_rate_per_s, "max_stress": spec.max_stress_pa, "max_strain": spec.max_strain,
          "end_fraction": spec.end_stress_fraction, "thermo_every": every, "avg_every": max(1, every // 10),
          "max_blocks": blocks,
          "hold_steps": hold, "hold_every": hold_every}
    return v, 2 * blocks * every + hold


def _new_dir(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise RunDirError(f"cell directory {out}: exists and is not empty; allowed: a new or empty directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "packing").mkdir()
    except OSError as exc:
        raise RunDirError(f"cell directory {out}: cannot be made ({exc.strerror})") from None


def run_cell(scene: Scene, spec: CellSpec, out_dir: str | Path, *, echo=print, progress: bool | None = None) -> dict:
    """Pack, strain and unload the cell of ``scene`` in the new directory ``out_dir``; returns cell.json's dict."""
    spec.check()
    section = scene.section
    if not isinstance(section, CircularSection):
        raise UserInputError("tube.shape: the cell has a circular tube only (its wall is LIGGGHTS' zcylinder); "
                             "allowed: a circular tube")
    if scene.physics.cohesion_energy_density_j_m3 or scene.physics.rolling_friction:
        raise UserInputError("physics.cohesion_energy_density_j_m3 / physics.rolling_friction: the cell has "
                             "neither; allowed: 0 (a scene without cohesion and rolling resistance)")
    out = Path(out_dir)
    _new_dir(out)
    phi0 = scene.bed.solid_fraction if spec.solid_fraction is None else spec.solid_fraction
    seed = scene.scene.seed if spec.seed is None else spec.seed
    dist = scene.size_distribution()
    length_m = spec.length_d * dist.mean_m
    n = max(8, int(round(section.area_m2 * length_m * phi0 / dist.mean_volume_m3)))
    t0 = time.perf_counter()
    bed = relax(section, dist, n, phi0, seed, periodic_z=True, key="bed.solid_fraction")
    t_pack = time.perf_counter() - t0
    period = float(bed.info["length_m"])
    p, r = bed.positions_m, bed.radii_m
    v = np.zeros_like(p)
    v[:, 2] = -spec.strain_rate_per_s * (p[:, 2] - 0.5 * period)     # the affine field of the box's deformation
    w = 1.05 * section.radius_m
    write_data(out / "packing" / "cell.data", bed.ids, bed.types, p[:, 0], p[:, 1], p[:, 2], r,
               scene.material.density_kg_m3, [(-w, w), (-w, w), (0.0, period)], v=v,
               title=f"tubedem cell of scene {scene.scene.name!r}, periodic along z")
    (out / "scene.toml").write_text(scene.text)
    values, total = _values(scene, spec, r, period)
    echo(f"[cell] {n} grains, period {period * 1e3:.3g} mm, phi0 {phi0:g}; strain rate "
         f"{spec.strain_rate_per_s:g} 1/s to {spec.max_stress_pa:g} Pa on {spec.processes} process(es)")
    script = cell_script_text()
    stage = Stage("cell", "in.cell", values, total_steps=total, script_text=script)
    result = Liggghts(out, LaunchProfile(spec.processes), progress=progress).calculate(stage)
    result.checked()
    rows = _points(result.log)
    _write_csv(out / "cell.csv", rows)
    load = [q for q in rows if q["branch"] == "load"]
    top = max(load, key=lambda q: q["sigma_zz_pa"]) if load else None
    info = {
        "kind": "tubedem uniaxial-strain cell", "scene": scene.scene.name, "seed": int(seed),
        "strain_rate_per_s": spec.strain_rate_per_s, "rate_kind": "engineering, on the initial length",
        "grains": int(n), "period_m": period, "solid_fraction_initial": float(phi0),
        "particle_diameter_m": float(dist.mean_m), "density_kg_m3": float(scene.material.density_kg_m3),
        "tube_radius_m": float(section.radius_m), "friction_tube_wall": float(scene.friction.tube_wall),
        "friction_particle": float(scene.friction.particle), "youngs_modulus_pa": float(scene.material.youngs_modulus_pa),
        "restitution": float(scene.material.restitution),
        "max_stress_pa": spec.max_stress_pa, "max_strain": spec.max_strain, "hold_s": values["hold_steps"] * values["dt"],
        "end_stress_fraction": spec.end_stress_fraction, "dt_s": values["dt"], "thermo_every": values["thermo_every"],
        "points_loading": len(load), "points_hold": sum(q["branch"] == "hold" for q in rows),
        "points_unloading": sum(q["branch"] == "unload" for q in rows),
        "top_sigma_zz_pa": top["sigma_zz_pa"] if top else None, "top_strain": top["strain"] if top else None,
        "packing_time_s": t_pack, "engine_wall_s": result.wall_time_s, "processes": spec.processes,
        "engine_version": result.log.version,
    }
    write_json_atomic(out / "cell.json", info, indent=1)
    return info


def _points(log) -> list[dict]:
    """The thermo lines as points of the law, each step once (the blocks repeat their first line)."""
    seen, rows = set(), []
    for run in log.runs:
        if "szz" not in run:
            continue
        for k in range(len(run["Step"])):
            step = int(run["Step"][k])
            if step in seen or step == 0:
                continue
            seen.add(step)
            szz, sxx, syy = float(run["szz"][k]), float(run["sxx"][k]), float(run["syy"][k])
            wall = float(run["swall"][k])
            rows.append({"step": step, "time_s": float(run["Time"][k]),
                         "branch": BRANCHES[int(np.sign(run["vrate"][k]))], "strain": float(run["strain"][k]),
                         "solid_fraction": float(run["phi"][k]), "sigma_zz_pa": szz, "sigma_xx_pa": sxx,
                         "sigma_yy_pa": syy, "pressure_pa": (sxx + syy + szz) / 3.0, "wall_normal_stress_pa": wall,
                         "lateral_ratio": wall / szz if szz > 0 else float("nan"),
                         "kinetic_energy_j": float(run["KinEng"][k])})
    rows.sort(key=lambda q: q["step"])
    return rows


def _write_csv(path: Path, rows: list[dict]) -> None:
    tmp = path.with_suffix(".csv.part")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CELL_COLUMNS)
        for q in rows:
            w.writerow([q[c] if isinstance(q[c], str) else repr(q[c]) for c in CELL_COLUMNS])
    tmp.replace(path)


def is_cell_dir(path: str | Path) -> bool:
    return (Path(path) / "cell.json").is_file() and (Path(path) / "cell.csv").is_file()


def read_cell(path: str | Path) -> dict:
    """cell.json's dict with ``load``, ``hold`` and ``unload``: each a dict of CELL_COLUMNS arrays (floats)."""
    import json

    path = Path(path)
    try:
        info = json.loads((path / "cell.json").read_text())
        with open(path / "cell.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, ValueError) as exc:
        raise UserInputError(f"cell directory {path}: not a finished `tubedem cell` directory "
                             f"({exc.__class__.__name__})") from None
    for branch in BRANCHES.values():
        sel = [q for q in rows if q["branch"] == branch]
        info[branch] = {c: np.array([float(q[c]) for q in sel]) for c in CELL_COLUMNS if c != "branch"}
    info["path"] = str(path)
    return info
