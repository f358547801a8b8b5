"""The contact law on both engines: two glass spheres, LIGGGHTS' `gran model hertz` and LAMMPS'
`granular hertz/material ... damping coeff_restitution` (the `lammps` wheel, GRANULAR), against the
hand-computed Hertz force F = 4/3 E* sqrt(R* delta) delta with E* = E / (2 (1 - nu^2)) and
R* = r/2 for two equal spheres (docs/theory.md 2.6), and a head-on collision whose rebound speed
gives the restitution coefficient both damping models are built from.
"""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from tubedem.engines.lammps import lammps_env, lammps_executable

pytestmark = pytest.mark.liggghts

E_PA, NU, RHO, E_REST, MU = 6.3e9, 0.22, 2500.0, 0.5, 0.5
D_M = 1.0e-3


def two_spheres(engine: str, gap_m: float, speed_m_s: float, steps: int) -> str:
    """Two spheres on the z axis, centres 2 * (d/2 + gap) apart, closing at 2 * speed; prints the
    z force and z velocity of the upper one after ``steps`` steps of 1 ns."""
    z = D_M / 2 + gap_m
    common = [f"create_atoms 1 single 0.0 0.0 {-z!r}" + (" units box" if engine == "liggghts" else ""),
              f"create_atoms 1 single 0.0 0.0 {z!r}" + (" units box" if engine == "liggghts" else "")]
    if engine == "liggghts":
        head = ["atom_style granular", "atom_modify map array", "boundary f f f", "newton off",
                "communicate single vel yes", "units si", "hard_particles yes",
                "region box block -0.01 0.01 -0.01 0.01 -0.01 0.01 units box", "create_box 1 box",
                "neighbor 0.0002 bin", "neigh_modify delay 0",
                f"fix m1 all property/global youngsModulus peratomtype {E_PA!r}",
                f"fix m2 all property/global poissonsRatio peratomtype {NU!r}",
                f"fix m3 all property/global coefficientRestitution peratomtypepair 1 {E_REST!r}",
                f"fix m4 all property/global coefficientFriction peratomtypepair 1 {MU!r}",
                "pair_style gran model hertz tangential history", "pair_coeff * *", "timestep 1e-9", *common,
                f"set atom 1 diameter {D_M!r} density {RHO!r} vz {speed_m_s!r}",
                f"set atom 2 diameter {D_M!r} density {RHO!r} vz {-speed_m_s!r}"]
    else:
        head = ["units si", "atom_style sphere", "atom_modify map array", "boundary f f f", "newton off",
                "comm_modify vel yes", "region box block -0.01 0.01 -0.01 0.01 -0.01 0.01", "create_box 1 box", *common,
                f"set type 1 diameter {D_M!r}", f"set type 1 density {RHO!r}",
                "pair_style granular",
                f"pair_coeff * * hertz/material {E_PA!r} {E_REST!r} {NU!r} tangential mindlin NULL 1.0 {MU!r} "
                "damping coeff_restitution",
                f"set atom 1 vz {speed_m_s!r}", f"set atom 2 vz {-speed_m_s!r}", "timestep 1e-9"]
    tail = ["fix integr all nve/sphere", "variable f2 equal fz[2]", "variable v2 equal vz[2]",
            "thermo_style custom step v_f2 v_v2", "thermo_modify format float %.15g", f"run {steps}",
            'print "RESULT ${f2} ${v2}"']
    return "\n".join(head + tail) + "\n"


def run(engine: str, script: str, tmp_path: Path) -> tuple[float, ...]:
    """The numbers of the script's last ``RESULT`` line, run on ``engine``."""
    path = tmp_path / f"in.{engine}"
    path.write_text(script)
    if engine == "liggghts":
        cmd, env = ["liggghts", "-in", str(path)], None
    else:
        if lammps_executable() is None:
            pytest.skip("the lammps wheel is not installed (make setup installs it)")
        cmd, env = [lammps_executable(), "-in", str(path), "-log", "none"], {**os.environ, **lammps_env()}
    out = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120, env=env).stdout
    hit = re.findall(r"^RESULT (.+)$", out, re.M)
    assert hit, out[-2000:]
    return tuple(float(v) for v in hit[-1].split())


@pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts is not on PATH")
@pytest.mark.parametrize("engine", ["liggghts", "lammps"])
def test_two_spheres_squeezed_give_the_hertz_force(engine, tmp_path):
    overlap = 2.0e-6                       # 0.4% of a radius: elastic, no damping at rest
    force, _ = run(engine, two_spheres(engine, -overlap / 2, 0.0, 0), tmp_path)
    e_star, r_star = E_PA / (2 * (1 - NU**2)), D_M / 4
    hertz = 4.0 / 3.0 * e_star * math.sqrt(r_star * overlap) * overlap
    assert force == pytest.approx(hertz, rel=1e-3)        # the 0.1%; both are exact to 1e-12


@pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts is not on PATH")
def test_a_head_on_collision_rebounds_alike_on_both_engines(tmp_path):
    """LIGGGHTS' Hertz damping and LAMMPS' coeff_restitution are the same model: the rebound speeds agree
    to 1e-12 and give back e = 0.5 (0.49999 after 0.2 ms, the spheres apart)."""
    v = {e: run(e, two_spheres(e, 1.0e-5, 0.1, 200000), tmp_path)[1] for e in ("liggghts", "lammps")}
    assert v["lammps"] == pytest.approx(v["liggghts"], rel=1e-9)
    assert v["liggghts"] / 0.1 == pytest.approx(E_REST, rel=1e-3)


def sheared_pair(engine: str, overlap_m: float, shear_speed_m_s: float, steps: int) -> str:
    """Two spheres pressed ``overlap_m`` together along z, the upper one carried sideways along x at
    ``shear_speed_m_s`` (fix move, the lower one still), no damping (e = 1), mu = 0.5; prints the x
    and z force on the upper one after ``steps`` steps of 1 ns."""
    text = two_spheres(engine, -overlap_m / 2, 0.0, 0)
    text = text.replace(f"coefficientRestitution peratomtypepair 1 {E_REST!r}", "coefficientRestitution peratomtypepair 1 1.0")
    text = text.replace(f"hertz/material {E_PA!r} {E_REST!r}", f"hertz/material {E_PA!r} 1.0")
    head = text.split("fix integr all nve/sphere")[0]
    return head + "\n".join([
        "group top id 2", f"fix carry top move linear {shear_speed_m_s!r} 0.0 0.0",
        "variable f2 equal fx[2]", "variable g2 equal fz[2]", "variable x2 equal x[2]",
        "thermo_style custom step v_f2 v_g2", "thermo_modify format float %.15g", f"run {steps}",
        'print "RESULT ${f2} ${g2} ${x2}"']) + "\n"


@pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts is not on PATH")
@pytest.mark.parametrize("engine", ["liggghts", "lammps"])
def test_a_sheared_contact_gives_the_mindlin_spring(engine, tmp_path):
    """LIGGGHTS' `tangential history` and LAMMPS' `tangential mindlin NULL` are the same Mindlin spring
    k_t = 8 G* a, a = sqrt(R* delta), G* = G / (2 (2 - nu)): carried sideways by x below sliding, the
    upper sphere feels -k_t x plus the sideways part of the Hertz force, to 0.1%; past the Coulomb
    limit, mu F_n on both."""
    overlap = 2.0e-6
    e_star, r_star = E_PA / (2 * (1 - NU**2)), D_M / 4
    g_star = E_PA / (2 * (1 + NU)) / (2 * (2 - NU))
    for steps, sliding in ((200, False), (2000, True)):      # x = 0.2 um, then 2 um (the limit: 0.77 um)
        f = run(engine, sheared_pair(engine, overlap, 1.0, steps), tmp_path)
        x = f[2]
        dz = D_M - overlap
        dist = math.hypot(dz, x)
        delta = D_M - dist
        a = math.sqrt(r_star * delta)
        fn = 4.0 / 3.0 * e_star * a * delta
        ft = min(8.0 * g_star * a * x * dz / dist, MU * fn)     # the spring along the tangent, capped
        fx = fn * x / dist - ft * dz / dist
        assert f[0] == pytest.approx(fx, rel=1e-3), (engine, sliding)



MU_R = 0.2


def rolling_pair(engine: str, overlap_m: float, spin_rad_s: float, steps: int) -> str:
    """Two spheres pressed ``overlap_m`` together along z, rolling on each other without slip: the upper one
    spun about x at ``spin_rad_s`` and the lower one at minus that (fix move rotate about their own centres), no
    damping, rolling friction mu_r; prints the x torque and the z force on the lower one after ``steps`` of 1 ns."""
    from tubedem.engines.lammps import ROLLING_OVERLAP

    text = two_spheres(engine, -overlap_m / 2, 0.0, 0)
    text = text.replace(f"coefficientRestitution peratomtypepair 1 {E_REST!r}", "coefficientRestitution peratomtypepair 1 1.0")
    text = text.replace(f"hertz/material {E_PA!r} {E_REST!r}", f"hertz/material {E_PA!r} 1.0")
    if engine == "liggghts":
        text = text.replace("pair_style gran model hertz tangential history",
                            "pair_style gran model hertz tangential history rolling_friction cdt")
        text = text.replace(f"fix m4 all property/global coefficientFriction peratomtypepair 1 {MU!r}",
                            f"fix m4 all property/global coefficientFriction peratomtypepair 1 {MU!r}\n"
                            f"fix m5 all property/global coefficientRollingFriction peratomtypepair 1 {MU_R!r}")
    else:
        g_star = E_PA / (2 * (1 + NU)) / (2 * (2 - NU))
        k_roll = 8 * g_star * math.sqrt(0.5 * (D_M / 2) * ROLLING_OVERLAP * (D_M / 2))
        text = text.replace(f"tangential mindlin NULL 1.0 {MU!r}", f"tangential mindlin NULL 1.0 {MU!r} rolling sds {k_roll!r} 0.0 {MU_R!r}")
    head = text.split("fix integr all nve/sphere")[0]
    z = D_M / 2 - overlap_m / 2
    period = 2 * math.pi / spin_rad_s
    return head + "\n".join([
        "group top id 2", "group low id 1",
        f"fix spin_top top move rotate 0.0 0.0 {z!r} 1.0 0.0 0.0 {period!r}",
        f"fix spin_low low move rotate 0.0 0.0 {-z!r} -1.0 0.0 0.0 {period!r}",
        *(["variable t1 equal tqx[1]"] if engine == "liggghts" else
          ["compute tq low property/atom tqx", "compute tq1 low reduce sum c_tq",
           "variable t1 equal c_tq1"]),       # LAMMPS has no tqx[i] in a formula: the lower sphere's, summed
        "variable g1 equal fz[1]",
        "thermo_style custom step v_t1 v_g1", "thermo_modify format float %.15g", f"run {steps}",
        'print "RESULT ${t1} ${g1}"']) + "\n"


@pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts is not on PATH")
@pytest.mark.parametrize("engine", ["liggghts", "lammps"])
def test_a_rolling_contact_holds_mu_r_fn_r_star(engine, tmp_path):
    """Rolling resistance on two spheres that roll on each other without slip (docs/theory.md 2.7): LIGGGHTS'
    cdt holds mu_r F_n R* against the rolling from the first turn; LAMMPS' sds spring holds k R*^2 theta (theta
    the relative rotation) until it reaches that same cap, at theta = mu_r F_n/(k R*), 2.4e-3 rad here."""
    from tubedem.engines.lammps import ROLLING_OVERLAP

    overlap, spin = 2.0e-6, 1.0e3
    e_star, r_star = E_PA / (2 * (1 - NU**2)), D_M / 4
    fn = 4.0 / 3.0 * e_star * math.sqrt(r_star * overlap) * overlap
    cap = MU_R * fn * r_star
    g_star = E_PA / (2 * (1 + NU)) / (2 * (2 - NU))
    k_roll = 8 * g_star * math.sqrt(0.5 * (D_M / 2) * ROLLING_OVERLAP * (D_M / 2))
    for steps in (500, 5000):                 # theta = 1e-3 rad (below the sds cap), then 1e-2 rad (past it)
        torque, fz = run(engine, rolling_pair(engine, overlap, spin, steps), tmp_path)
        assert abs(fz) == pytest.approx(fn, rel=1e-3)
        spring = k_roll * r_star**2 * 2 * spin * steps * 1e-9
        want = cap if engine == "liggghts" else min(spring, cap)
        assert abs(torque) == pytest.approx(want, rel=2e-3), (engine, steps)


K_COH = 1.0e7          # J/m^3: large enough that the pull is a few per cent of the Hertz force here


def cohesive_pair(engine: str, overlap_m: float) -> str:
    """Two spheres squeezed ``overlap_m`` together at rest with cohesion: LIGGGHTS' sjkr (energy density K_COH),
    LAMMPS' DMT with the surface energy that stands for it (tubedem.engines.lammps.cohesion_gamma)."""
    text = two_spheres(engine, -overlap_m / 2, 0.0, 0)
    if engine == "liggghts":
        text = text.replace("pair_style gran model hertz tangential history",
                            "pair_style gran model hertz tangential history cohesion sjkr")
        return text.replace(f"fix m4 all property/global coefficientFriction peratomtypepair 1 {MU!r}",
                            f"fix m4 all property/global coefficientFriction peratomtypepair 1 {MU!r}\n"
                            f"fix m6 all property/global cohesionEnergyDensity peratomtypepair 1 {K_COH!r}")
    from tubedem.engines.lammps import COHESION_OVERLAP

    gamma = 0.5 * K_COH * COHESION_OVERLAP * D_M / 2
    text = text.replace(f"hertz/material {E_PA!r} {E_REST!r} {NU!r}", f"dmt {E_PA!r} 0.0 {NU!r} {gamma!r}")
    return text.replace("damping coeff_restitution", "damping viscoelastic")


@pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts is not on PATH")
def test_cohesion_sjkr_against_its_lammps_stand_in(tmp_path):
    """LIGGGHTS' sjkr pulls two spheres together with k_c times their contact area, k_c pi delta (4 r - delta)/4;
    LAMMPS has no such model, and its DMT pull 4 pi gamma R* is constant. With gamma = k_c delta_ref/2 the two
    agree at delta_ref = 1e-3 r; at four times that overlap sjkr pulls four times as hard (docs/theory.md 2.7).
    Each engine's force is its own formula to 0.1%."""
    from tubedem.engines.lammps import COHESION_OVERLAP

    e_star, r_star, r = E_PA / (2 * (1 - NU**2)), D_M / 4, D_M / 2
    gamma = 0.5 * K_COH * COHESION_OVERLAP * r
    pulls = {}
    for overlap in (COHESION_OVERLAP * r, 4 * COHESION_OVERLAP * r):
        hertz = 4.0 / 3.0 * e_star * math.sqrt(r_star * overlap) * overlap
        sjkr = K_COH * math.pi * overlap * (4 * r - overlap) / 4
        dmt = 4 * math.pi * gamma * r_star
        for engine, pull in (("liggghts", sjkr), ("lammps", dmt)):
            force, _ = run(engine, cohesive_pair(engine, overlap), tmp_path)
            assert force == pytest.approx(hertz - pull, rel=1e-3), (engine, overlap)
            pulls[engine, overlap] = hertz - force
    lo, hi = COHESION_OVERLAP * r, 4 * COHESION_OVERLAP * r
    assert pulls["lammps", lo] == pytest.approx(pulls["liggghts", lo], rel=2e-3)
    assert pulls["liggghts", hi] / pulls["lammps", hi] == pytest.approx(4.0, rel=2e-3)


@pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts is not on PATH")
def test_cohesive_lammps_damping_matches_at_its_reference_overlap_only(tmp_path):
    """LAMMPS takes its coeff_restitution damping with a non-cohesive normal model only, so a cohesive scene's
    contacts are damped viscoelastically, eta_n = eta_n0 a m*, matched to LIGGGHTS' restitution damping
    (which grows as sqrt(a)) at the reference overlap (tubedem.engines.lammps.cohesion_damping). A head-on
    collision then rebounds at e = 0.5 on LIGGGHTS at any speed, and on LAMMPS a little above it at 0.1 m/s (its
    overlap below the reference: less damping) and below it at 1 m/s (measured: 0.56 and 0.40)."""
    import types

    from tubedem.engines.lammps import cohesion_damping

    sc = types.SimpleNamespace(material=types.SimpleNamespace(youngs_modulus_pa=E_PA, poisson_ratio=NU, density_kg_m3=RHO,
                                                              restitution=E_REST),
                               bed=types.SimpleNamespace(particle_diameter_m=D_M))
    eta = cohesion_damping(sc)
    e = {}
    for speed, steps in ((0.1, 200000), (1.0, 40000)):
        e["liggghts", speed] = run("liggghts", two_spheres("liggghts", 1e-5, speed, steps), tmp_path)[1] / speed
        text = two_spheres("lammps", 1e-5, speed, steps).replace(
            f"hertz/material {E_PA!r} {E_REST!r} {NU!r}", f"dmt {E_PA!r} {eta!r} {NU!r} 0.0").replace(
            "damping coeff_restitution", "damping viscoelastic")
        e["lammps", speed] = run("lammps", text, tmp_path)[1] / speed
    assert e["liggghts", 0.1] == pytest.approx(E_REST, rel=1e-3) and e["liggghts", 1.0] == pytest.approx(E_REST, rel=1e-3)
    assert E_REST < e["lammps", 0.1] < 0.65 and 0.35 < e["lammps", 1.0] < E_REST
