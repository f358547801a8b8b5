"""The stability instruments on hand-made frames and logs: they read what is there, and they
catch each injected fault (energy created, momentum not conserved, a grain outside, NaN, a contact
too stiff for the step)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tubedem.io.dumps import Frame
from tubedem.geometry import CircularSection, PistonMotion
from tubedem.io.logs import read_log
from tubedem.analysis.contact_step import contact_step_numbers, frame_contacts
from tubedem.analysis.stability import (HERTZ_ENERGY, GrainMaterial, Limits, StabilitySetup, assess, contact_overlaps,
                                       effective_modulus_pa, elastic_energy_j)

SECTION = CircularSection(0.01)
E, NU, RHO = 1e9, 0.25, 2500.0
R = 5e-4


def frame(step, x, y, z, r=R):
    n = len(x)
    cols = {"id": np.arange(1, n + 1, dtype=float), "type": np.ones(n), "x": np.asarray(x, float),
            "y": np.asarray(y, float), "z": np.asarray(z, float), "radius": np.full(n, r)}
    return Frame(step, None, np.array([[-1, 1], [-1, 1], [-1, 1]], float), cols)


HEADER = "Step Atoms KinEng F_pist F_end F_tube E_kin E_rot P_z W_blk Fp_blk Fe_blk Ft_blk dt_R dt_H"


def log_text(rows):
    body = "\n".join(" ".join(repr(float(v)) if k else str(int(v)) for k, v in enumerate(r)) for r in rows)
    return f"LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0)\n{HEADER}\n{body}\nLoop time of 1.0 on 1 procs for {int(rows[-1][0])} steps with 2 atoms\n"


def row(step, ke=0.0, pz=0.0, w=0.0, fp=0.0, fe=0.0, ft=0.0):
    return [step, 2, ke, fp, fe, ft, ke, 0.0, pz, w, fp, fe, ft, 0.1, 0.05]


def test_hertz_energy_of_two_touching_spheres():
    delta = 1e-6
    f = frame(0, [0.0, 0.0], [0.0, 0.0], [0.003, 0.003 + 2 * R - delta])
    d, r_eff, r_min = contact_overlaps(f, SECTION, piston_z_m=1.0)
    assert d == pytest.approx([delta], rel=1e-6) and r_eff == pytest.approx([R / 2])
    e_star = effective_modulus_pa(E, NU)
    assert e_star == pytest.approx(E / (2.0 * (1.0 - NU**2)), rel=1e-12)      # two grains of one material
    # the energy is the work of Hertz's force F = 4/3 E* sqrt(R*) x^(3/2) up to the overlap, integrated here
    from scipy.integrate import quad

    work = quad(lambda x: 4.0 / 3.0 * e_star * math.sqrt(R / 2) * x**1.5, 0.0, delta, epsabs=0, epsrel=1e-12)[0]
    assert elastic_energy_j(d, r_eff, e_star) == pytest.approx(work, rel=1e-9)


def test_wall_piston_and_plate_overlaps():
    f = frame(0, [0.005 - R + 2e-6, 0.0, 0.0], [0.0, 0.0, 0.0], [0.003, R - 3e-6, 0.010 - R + 4e-6])
    d, r_eff, _ = contact_overlaps(f, SECTION, piston_z_m=0.010)
    assert sorted(d) == pytest.approx([2e-6, 3e-6, 4e-6], rel=1e-6)
    assert np.all(r_eff == R)


def _assess(frames, rows, dissipative=True, piston=PistonMotion(0.02, 0.0, 1e-6), **kw):
    return assess(frames, read_log(log_text(rows)),
                  StabilitySetup(section=SECTION, piston=piston, thermo_every=10,
                                 material=GrainMaterial(E, NU, RHO), dissipative=dissipative, **kw))


def plug(n_frames=4, vz=-0.1):
    """Two free grains moving at constant speed: nothing acts on them."""
    m = RHO * 4 / 3 * math.pi * R**3
    frames = [frame(10 * k, [0.0, 0.002], [0.0, 0.0], [0.008 + vz * 1e-5 * k, 0.008 + vz * 1e-5 * k])
              for k in range(n_frames)]
    rows = [row(10 * k, ke=m * vz * vz, pz=2 * m * vz) for k in range(n_frames)]
    return frames, rows


def test_plug_at_constant_speed_conserves_momentum_and_energy():
    frames, rows = plug()
    inst = _assess(frames, rows, dissipative=False)
    assert inst.stable, inst.violations
    assert all(r["momentum_residual"] == 0.0 and r["energy_residual"] == 0.0 for r in inst.rows)


def test_momentum_fault_is_caught():
    frames, rows = plug()
    rows[1][10] = 1e-3          # the piston pushes during block 1 (impulse -1e-3 N x 10 steps x 1 us) ...
    for r in rows[1:]:
        r[8] -= 1e-8            # ... and the bed's momentum follows
    assert _assess(frames, rows, dissipative=False).stable
    rows[2][8] *= 1.5           # then the bed gains momentum with no force acting
    inst = _assess(frames, rows, dissipative=False)
    assert "momentum" in inst.violations and inst.violations["momentum"]["frame"] == 2


def test_energy_created_is_caught():
    frames, rows = plug()
    for k, r in enumerate(rows):
        r[9] = 1.0              # the piston does 10 uJ per block ...
    rows[3][2] = rows[3][6] = rows[0][6] + 5e-4   # ... but the bed gains 500 uJ
    inst = _assess(frames, rows, dissipative=True)
    assert "energy" in inst.violations and inst.violations["energy"]["frame"] == 3
    # the same budget with dissipation only going up is fine
    frames, rows = plug()
    for r in rows:
        r[9] = 1.0
    assert "energy" not in _assess(frames, rows, dissipative=True).violations


def test_grain_outside_the_tube_and_nan_are_caught():
    frames, rows = plug()
    frames[1].columns["x"][0] = 0.0051          # centre beyond the wall
    frames[3].columns["z"][1] = float("nan")
    inst = _assess(frames, rows, dissipative=False)
    assert inst.violations["containment"]["frame"] == 1
    assert inst.violations["finite"]["frame"] == 3
    assert not inst.stable


def test_lost_grain_is_caught():
    frames, rows = plug()
    cols = {k: v[:1] for k, v in frames[2].columns.items()}
    frames[2] = Frame(frames[2].timestep, None, frames[2].box, cols)
    inst = _assess(frames, rows, dissipative=False, n_initial=2)
    assert inst.violations["containment"]["frame"] == 2
    assert inst.summary()["particles_lost"] == 1


def test_overlap_limit():
    frames, rows = plug()
    frames[2].columns["z"][1] = frames[2].columns["z"][0]
    frames[2].columns["x"][1] = 2 * R * 0.9      # 10% overlap of the two grains
    inst = _assess(frames, rows, dissipative=False, limits=Limits(overlap=0.05))
    assert inst.violations["overlap"]["frame"] == 2
    assert inst.rows[2]["max_overlap_over_radius"] == pytest.approx(0.2)


# --- the contact step ----------------------------------------------------------------------------
def test_contact_step_of_a_grain_squeezed_between_plate_and_piston():
    """One grain pressed by delta onto the end plate and by the piston: k = 2 E* sqrt(R delta) from each."""
    delta = 1e-6
    f = frame(0, [0.0], [0.0], [R - delta])
    c = frame_contacts(f, SECTION, piston_z_m=2 * R - 2 * delta)
    assert sorted(c.delta_m) == pytest.approx([delta, delta], rel=1e-6) and list(c.j) == [-1, -1]
    e_star, dt = effective_modulus_pa(E, NU), 1e-7
    m = RHO * 4 / 3 * math.pi * R**3
    expected = dt * math.sqrt(2 * 2 * e_star * math.sqrt(R * delta) / m)
    assert contact_step_numbers(c, e_star, RHO, dt) == pytest.approx([expected], rel=1e-6)


def test_contact_step_of_two_grains_counts_the_contact_for_both():
    delta = 2e-6
    f = frame(0, [0.0, 0.0], [0.0, 0.0], [0.003, 0.003 + 2 * R - delta])
    c = frame_contacts(f, SECTION, piston_z_m=1.0)
    e_star, dt = effective_modulus_pa(E, NU), 1e-7
    m = RHO * 4 / 3 * math.pi * R**3
    k = 2 * e_star * math.sqrt(R / 2 * delta)
    assert contact_step_numbers(c, e_star, RHO, dt) == pytest.approx([dt * math.sqrt(k / m)] * 2, rel=1e-6)
    assert contact_step_numbers(frame_contacts(frame(0, [0.0], [0.0], [0.003]), SECTION, 1.0), e_star, RHO, dt) == [0.0]


def test_contact_step_fires_at_the_frame_it_exceeds_its_limit():
    """A pair pressed harder frame by frame: the step number grows as delta^(1/4) and the instrument
    names the first frame beyond the limit."""
    frames, rows = plug()
    for k, f in enumerate(frames):
        f.columns["x"][1] = 2 * R - 1e-7 * 10**k      # overlaps 1e-7 ... 1e-4 m
    inst = _assess(frames, rows, dissipative=False)
    steps = [r["contact_step"] for r in inst.rows]
    assert steps == sorted(steps) and steps[3] / steps[2] == pytest.approx(10**0.25, rel=1e-3)
    limit = 0.5 * (steps[2] + steps[3])
    inst = _assess(frames, rows, dissipative=False, limits=Limits(overlap=1.0, contact_step=limit))
    assert inst.violations["contact_step"]["frame"] == 3
    assert inst.summary()["contact_step_max"] == pytest.approx(steps[3])
    quiet = _assess(frames, rows, dissipative=False, limits=Limits(overlap=1.0, contact_step=1.01 * steps[3]))
    assert "contact_step" not in quiet.violations


def test_an_unloading_bed_may_give_back_what_its_tangential_springs_hold():
    """A squeezed pair whose budget then gains energy X with no work done: in a loading bed that is
    energy created; once the piston backs out (piston.unload) a gain up to the tangential springs'
    most, (5/24) mu^2 E*/G* of the Hertz energy, is their stored energy coming back."""
    from tubedem.analysis.stability import tangential_share

    assert tangential_share(0.5, 0.25) == pytest.approx(5 / 24 * 0.25 * 2 * 1.75 / 0.75)
    assert tangential_share(0.0, 0.25) == 0.0
    delta = 1e-5
    u_el = HERTZ_ENERGY * effective_modulus_pa(E, NU) * math.sqrt(R / 2) * delta**2.5
    allowance = tangential_share(0.5, NU) * u_el

    def budget(gain):
        frames = [frame(10 * k, [0.0, 0.0], [0.0, 0.0], [0.003, 0.003 + 2 * R - delta]) for k in range(4)]
        rows = [row(10 * k, w=0.05 if k in (1, 2) else 0.0) for k in range(4)]   # 5e-7 J of work a block
        rows[3][2] = rows[3][6] = gain
        return frames, rows

    for gain, unloading, flagged in ((0.6 * allowance, False, True), (0.6 * allowance, True, False),
                                     (1.5 * allowance, True, True)):
        frames, rows = budget(gain)
        kw = {"friction_max": 0.5, "piston": PistonMotion(0.02, 0.0, 1e-6, reversed_from_step=15 if unloading else None)}
        inst = _assess(frames, rows, dissipative=True, **kw)
        assert ("energy" in inst.violations) is flagged, (gain / allowance, unloading)
