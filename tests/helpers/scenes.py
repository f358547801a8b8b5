"""The scenes the engine tests run and bench/seeds_bench.py calibrates their bounds on (other seeds)."""

from __future__ import annotations


JANSSEN_SCENE = """
[scene]
name = "janssen"
seed = 15485863

[material]
density_kg_m3 = 2500.0
youngs_modulus_pa = 6.3e9
poisson_ratio = 0.22
restitution = 0.5

[friction]
particle = 0.5
tube_wall = 0.3

[tube]
diameter_m = 0.012

[bed]
particle_diameter_m = 0.001
length_m = 0.024
solid_fraction = 0.55

[piston]
speed_m_s = 0.1
stroke_m = 0.003
target_stress_pa = 1.0e6

[output]
frames = 40
fit_frames = 2
"""


SHOCK_SCENE = """
[scene]
name = "tiny_shock"
seed = 15485863

[material]
youngs_modulus_pa = 63e9
restitution = 0.5

[packing]
method = "relaxation"

[friction]
particle = 0.5
tube_wall = 0.0

[tube]
diameter_m = 0.006

[bed]
particle_diameter_m = 0.001
length_m = 0.030
solid_fraction = 0.55

[piston]
speed_m_s = 20.0
stroke_m = 0.0008      # the front reaches the end plate after about 0.9 mm

[output]
friction_length_fit = false
wave_tracking = true
frames = 40
"""


UNLOAD_SCENE = '''
[scene]
name = "unload_test"
seed = 15485863

[material]
youngs_modulus_pa = 63e9
restitution = 0.5

[packing]
method = "relaxation"

[friction]
particle = 0.5
tube_wall = 0.0

[tube]
diameter_m = 0.008

[bed]
particle_diameter_m = 0.001
length_m = 0.012
solid_fraction = 0.55

[piston]
speed_m_s = 0.5
stroke_m = 0.0005
target_stress_pa = 5.0e6
unload = true

[output]
friction_length_fit = false
wall_stress_profiles = false
frames = 30
'''


BED = '''
[scene]
name = "regime_test"
seed = 15485863

[material]
youngs_modulus_pa = 63e9
restitution = 0.5

[packing]
method = "relaxation"

[friction]
particle = 0.5
tube_wall = {mu_w}

[tube]
diameter_m = 0.006

[bed]
particle_diameter_m = 0.001
length_m = 0.030
solid_fraction = 0.55

[preload]
stress_pa = 1e5
speed_m_s = 1.0
settle_s = 5e-4

[piston]
speed_m_s = {u}
stroke_m = {stroke}
target_stress_pa = {target}

[output]
friction_length_fit = false
wall_stress_profiles = {walls}
wall_heating = {heat}
frames = 40

[numerics]
max_overlap_over_radius = 0.08
'''


def regime_scene(u: float, law: bool = False) -> str:
    if law:        # the law of the same pressed bed: frictionless walls, slowly to 15 MPa
        return BED.format(mu_w=0.0, u=0.5, stroke=0.003, target=1.5e7, walls="false", heat="false")
    # a stroke of 1.5 crossings of the bed at 400 m/s: the frames fall while the front is in it
    return BED.format(mu_w=0.3, u=u, stroke=u * 1.5 * 0.03 / 400.0, target=3e7, walls="true", heat="true")


def _heating_scene() -> str:
    from helpers import SMALL_SCENE

    return SMALL_SCENE.replace("fit_frames = 2", "fit_frames = 2\nwall_heating = true").replace(
        'name = "small"', 'name = "small_heating"')


# the small scene with the wall's frictional heating on (tests/engines/test_lammps_run.py: both engines)
HEATING_SCENE = _heating_scene()
