"""Hard cases stay numerically stable: each small scene runs end to end and its instruments stay
inside the limits (energy and momentum residuals below 2%, no grain lost, overlaps bounded, the
contact step below its limit); a step past the limit is refused, and one let through blows up with
the contact step's warning first."""
from __future__ import annotations

import json

import pytest

from helpers import assert_documented, run_cli

pytestmark = pytest.mark.liggghts

BASE = {
    "scene": {"name": "hard", "seed": 15485863},
    "material": {"density_kg_m3": 2500.0, "youngs_modulus_pa": 6.3e9, "poisson_ratio": 0.22, "restitution": 0.5},
    "friction": {"particle": 0.5, "tube_wall": 0.3},
    "tube": {"diameter_m": 0.006},
    "bed": {"particle_diameter_m": 0.001, "length_m": 0.012, "solid_fraction": 0.52},
    "piston": {"speed_m_s": 0.1, "stroke_m": 0.0015, "target_stress_pa": 1.0e6},
    "output": {"frames": 30, "friction_length_fit": False},
}

CASES = {
    # piston Mach far above critical: 20 m/s into a loose bed
    # (at glass's modulus: grains hit at 20 m/s overlap by 7% of a radius at E/10 already by Hertz),
    # stopped at 20 MPa, once the compaction wave has reached the end plate
    "fast_piston": {"bed": {"solid_fraction": 0.48}, "material": {"youngs_modulus_pa": 63e9},
                    "piston": {"speed_m_s": 20.0, "stroke_m": 0.003, "target_stress_pa": 2.0e7}},
    "high_friction": {"friction": {"particle": 1.0, "tube_wall": 1.0}},
    # small grains squeezed between large ones overlap most (relative to their radius): 0.3 MPa; the bed
    # is relaxation-packed (the pour of 1,400 grains with a 4x smaller step took 60% of this case's time)
    "size_ratio_1_to_4": {"packing": {"method": "relaxation"}, "bed": {"particle_diameter_m": 0.0012, "size_ratio": 4.0, "large_volume_fraction": 0.85,
                                  "length_m": 0.008, "solid_fraction": 0.55},
                          "piston": {"stroke_m": 0.001, "target_stress_pa": 3.0e5}, "output": {"frames": 60}},
    "stiff_glass_63gpa": {"material": {"youngs_modulus_pa": 63e9}, "piston": {"speed_m_s": 0.5}},
    "stiff_tungsten_carbide_600gpa": {"material": {"density_kg_m3": 15600.0, "youngs_modulus_pa": 600e9,
                                                   "poisson_ratio": 0.22}, "piston": {"speed_m_s": 0.5}},
    # at LIGGGHTS' modulus floor the overlaps are large by construction; the bound is stated here:
    # 40% of a radius at 0.1 MPa (measured: a third)
    "soft_modulus_floor": {"material": {"youngs_modulus_pa": 5e6}, "piston": {"target_stress_pa": 1.0e5,
                                                                                 "stroke_m": 0.003},
                           "numerics": {"max_overlap_over_radius": 0.4}},
    "restitution_0_99_long": {"material": {"restitution": 0.99}, "piston": {"speed_m_s": 0.05},
                              "output": {"frames": 60}},
    "timestep_just_inside": {"numerics": {"dt_fraction_rayleigh": 0.34}},
}


def toml(data: dict) -> str:
    lines = []
    for section, body in data.items():
        lines.append(f"[{section}]")
        for k, v in body.items():
            lines.append(f"{k} = {json.dumps(v)}")
    return "\n".join(lines) + "\n"


def merged(extra: dict) -> dict:
    d = json.loads(json.dumps(BASE))
    for section, body in extra.items():
        d.setdefault(section, {}).update(body)
    return d


@pytest.mark.parametrize("case", list(CASES))
def test_hard_case_is_stable(tmp_path, case):
    data = merged(CASES[case])
    path = tmp_path / f"{case}.toml"
    path.write_text(toml(data))
    out = tmp_path / case
    proc = run_cli("run", path, "--out", out)
    summary = json.loads((out / "summary.json").read_text())
    assert_documented(out)
    st = summary["stability"]
    print(case, json.dumps({k: st[k] for k in ("energy_residual_max", "momentum_residual_max",
                                              "max_overlap_over_radius", "particles_lost", "contact_step_max")}))
    assert proc.returncode == 0, proc.stderr[-1500:]
    assert st["stable"] and summary["stable"]
    assert st["energy_residual_max"] < 0.02
    assert st["momentum_residual_max"] < 0.02
    assert st["particles_lost"] == 0 and st["particles_outside_max"] == 0 and st["nonfinite_values_max"] == 0
    assert st["max_overlap_over_radius"] < data.get("numerics", {}).get("max_overlap_over_radius", 0.05)
    assert st["contact_step_max"] < st["limits"]["contact_step"]
    assert st["piston_work_j"] > 0 and st["dissipated_energy_j"] >= 0
    assert summary["timestep_over_rayleigh"] <= 0.35 and summary["steps_per_hertz_collision"] >= 10


def test_timestep_just_outside_is_refused(tmp_path):
    path = tmp_path / "outside.toml"
    path.write_text(toml(merged({"numerics": {"dt_fraction_rayleigh": 0.36}})))
    proc = run_cli("run", path, "--out", tmp_path / "run")
    assert proc.returncode == 2
    assert "numerics.dt_fraction_rayleigh = 0.36" in proc.stderr and "<= 0.35" in proc.stderr
    assert not (tmp_path / "run").exists()


# frames between the contact step's first warning and the first grain lost, at 1.5 Rayleigh times:
# 5 to 7 over 5 packing seeds of this scene (bench/INSTRUMENTS.md); the test asks for 3
WARNING_FRAMES = 3


def test_too_large_step_with_override_is_caught_by_the_instruments(tmp_path):
    """An injected fault: a step of 1.5 Rayleigh times, let through by the override, blows up. The
    contact step fires first, frames before the first grain is lost; containment follows."""
    path = tmp_path / "fault.toml"
    path.write_text(toml(merged({"numerics": {"dt_fraction_rayleigh": 1.5, "allow_unsafe_timestep": True},
                                 "perturb": {"speed_m_s": 0.0}})))
    out = tmp_path / "run"
    proc = run_cli("run", path, "--out", out)
    assert proc.returncode == 3, proc.stderr[-1500:]
    st = json.loads((out / "summary.json").read_text())["stability"]
    assert not st["stable"] and st["violations"]
    assert "unstable" in proc.stderr
    assert json.loads((out / "summary.json").read_text())["stable"] is False
    v = st["violations"]
    print(json.dumps({k: x.get("frame") for k, x in v.items()}))
    first = min((x["frame"], k) for k, x in v.items() if x.get("frame") is not None)
    assert first[1] == "contact_step", v
    assert v["containment"]["frame"] - v["contact_step"]["frame"] >= WARNING_FRAMES
