"""The energy budget on cases computable by hand: one sphere squeezed between piston and end plate,
and two stacked spheres in a frictionless tube, both elastic (restitution 1) and frictionless, so
that the piston work must equal the Hertz energy stored in the contacts."""
from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from helpers import SMALL_SCENE
from tubedem.io.dumps import iter_dumps
from tubedem.engines.liggghts import Liggghts, Stage
from tubedem.geometry import CircularSection, PistonMotion
from tubedem.io.datafile import write_data
from tubedem.engines.render import render_stage
from tubedem.scene import from_dict
from tubedem.analysis.stability import HERTZ_ENERGY, GrainMaterial, StabilitySetup, assess, effective_modulus_pa
from tubedem.engines.stages import piston_values
from tubedem.engines.stl import write_piston

pytestmark = pytest.mark.liggghts
R = 5e-4


def elastic_scene():
    data = tomllib.loads(SMALL_SCENE)
    data["friction"] = {"particle": 0.0, "tube_wall": 0.0}
    data["material"]["restitution"] = 1.0
    data["piston"] = {"speed_m_s": 0.01, "stroke_m": 5e-6}
    data["output"] = {"friction_length_fit": False, "frames": 10}
    return from_dict(data)


def squeeze(tmp_path, z_centres):
    """Squeeze spheres on the axis by 1% of a radius; returns (instruments, scene)."""
    sc = elastic_scene()
    sec = CircularSection(sc["tube.diameter_m"])
    n = len(z_centres)
    top = max(z_centres) + R
    for d in ("inputs", "packing", "dumps"):
        (tmp_path / d).mkdir()
    write_data(tmp_path / "packing" / "packing.data", range(1, n + 1), [1] * n, np.zeros(n), np.zeros(n),
               np.array(z_centres), np.full(n, R), sc["material.density_kg_m3"],
               [(-0.0032, 0.0032), (-0.0032, 0.0032), (-1e-4, top + 4 * R)])
    write_piston(tmp_path / "inputs" / "piston.stl", top, sec.radius_m)
    values, steps, _ = piston_values(sc, R, R)
    log = Liggghts(tmp_path, progress=False).run(
        Stage("piston", "in.piston", {}, script_text=render_stage(sc, "piston", values)))
    material = GrainMaterial(sc["material.youngs_modulus_pa"], sc["material.poisson_ratio"], sc["material.density_kg_m3"])
    inst = assess(iter_dumps(str(tmp_path / "dumps" / "dump.*.txt")), log,
                  StabilitySetup(section=sec, piston=PistonMotion(top, 0.01, values["dt"]),
                                 thermo_every=values["thermo_every"], material=material, dissipative=False))
    travel = 0.01 * steps * values["dt"]
    return inst, sc, travel


def test_one_sphere_between_piston_and_end_plate(tmp_path):
    inst, sc, s = squeeze(tmp_path, [R])
    e_star = effective_modulus_pa(sc["material.youngs_modulus_pa"], sc["material.poisson_ratio"])
    exact = 2 * HERTZ_ENERGY * e_star * math.sqrt(R) * (s / 2) ** 2.5   # two equal contacts
    last = inst.rows[-1]
    assert last["piston_work_j"] == pytest.approx(exact, rel=0.02)
    assert last["elastic_energy_j"] == pytest.approx(exact, rel=0.02)
    assert inst.summary()["energy_residual_max"] < 0.01
    assert inst.stable, inst.violations


def test_two_spheres_in_a_frictionless_tube(tmp_path):
    inst, sc, s = squeeze(tmp_path, [R, 3 * R])
    e_star = effective_modulus_pa(sc["material.youngs_modulus_pa"], sc["material.poisson_ratio"])
    # equal force through three contacts: wall ones (R* = R) and the middle one (R* = R/2)
    d_wall = s / (2 + 2 ** (1 / 3))
    d_mid = d_wall * 2 ** (1 / 3)
    exact = HERTZ_ENERGY * e_star * (2 * math.sqrt(R) * d_wall**2.5 + math.sqrt(R / 2) * d_mid**2.5)
    last = inst.rows[-1]
    assert last["piston_work_j"] == pytest.approx(exact, rel=0.03)
    assert inst.summary()["energy_residual_max"] < 0.01
    assert inst.summary()["momentum_residual_max"] < 0.01
