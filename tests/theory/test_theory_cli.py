"""The ``tubedem theory`` sub-command (tubedem.cli.theory), through a stand-in main parser."""
import argparse
import json
import math

import pytest

from tubedem.cli.theory import add_theory_parser, run_theory


def parser():
    p = argparse.ArgumentParser(prog="tubedem")
    sub = p.add_subparsers(dest="command", required=True)
    add_theory_parser(sub)
    return p


def run(capsys, *argv):
    args = parser().parse_args(["theory", *argv])
    assert args.command == "theory"
    rc = run_theory(args)
    out, err = capsys.readouterr()
    return rc, out, err


def run_json(capsys, *argv):
    rc, out, err = run(capsys, *argv)
    assert rc == 0, err
    return json.loads(out)


def test_shock_fig4(capsys):
    d = run_json(capsys, "shock", "--phi0", "0.65", "--mach", "0.6")
    assert d["shock_pressure"] == pytest.approx(1.3045, abs=5e-4)
    assert d["shock_mach"] == pytest.approx(d["shock_mach_closed_form"], rel=1e-10)
    assert d["phi"] == pytest.approx(0.65 / d["psi"])


def test_shock_dimensional(capsys):
    d = run_json(capsys, "shock", "--phi0", "0.65", "--piston-speed-m-s", "100", "--s0-per-pa", "2e-8",
                 "--rho-solid-kg-m3", "1900", "--lateral-ratio", "0.5")
    a0 = math.sqrt((3 / 2.0) / (0.65 * 1900 * 2e-8))
    assert d["scales"]["a0_m_s"] == pytest.approx(a0)
    assert d["mach_piston"] == pytest.approx(100 / a0)
    assert d["shock_speed_m_s"] == pytest.approx(d["shock_mach"] * a0)
    assert d["shock_pressure_pa"] == pytest.approx(d["shock_pressure"] / 2e-8)
    assert d["shock_axial_stress_pa"] == pytest.approx(1.5 * d["shock_pressure_pa"])


def test_critical(capsys):
    d = run_json(capsys, "critical", "--phi0", "0.65", "--mach", "0.6")
    assert d["critical_mach"] == pytest.approx(0.35)
    assert d["friction_wave_mach"] == pytest.approx(0.6 / 0.35)
    assert d["regime"] == "finite-shock"
    assert d["asymptotic_shock_pressure"] == pytest.approx(0.679, abs=5e-4)
    d = run_json(capsys, "critical", "--phi0", "0.65", "--phi1", "0.9", "--mach", "0.2")
    assert d["critical_mach"] == pytest.approx(0.25 / 0.9)
    assert d["regime"] == "shock-decays-to-zero"


def test_friction_wave(capsys, tmp_path):
    png = tmp_path / "fw.png"
    d = run_json(capsys, "friction-wave", "--mach", "0.05", "--tau", "1,6", "--plot", str(png))
    assert d["friction_wave_mach"] == pytest.approx(0.05 / 0.35)
    assert d["developed_width_5_95"] == pytest.approx(4.72, abs=0.01)
    s1, s6 = d["snapshots"]
    assert s1["piston_pressure"] == pytest.approx(0.35 * math.expm1(1.0))
    assert s1["width_5_95"] is None  # not yet 95% compacted at the piston
    assert s6["width_5_95"] == pytest.approx(4.72, abs=0.01)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_inertialess(capsys):
    d = run_json(capsys, "inertialess", "--mach", "0.6", "--t-end", "6", "--n-out", "7")
    assert d["shock_pressure"][0] == pytest.approx(1.3045, abs=5e-4)
    assert d["shock_pressure"][-1] == pytest.approx(0.679, abs=2e-3)
    assert d["critical_mach"] == pytest.approx(0.35)


def test_solve_against_inertialess(capsys, tmp_path):
    png = tmp_path / "solve.png"
    d = run_json(capsys, "solve", "--mach", "0.6", "--t-end", "2", "--n-out", "3", "--cells", "600",
                 "--plot", str(png))
    assert d["t"] == [0.0, 1.0, 2.0]
    assert d["shock_pressure"][1] == pytest.approx(0.85, abs=0.02)
    for full, ie in zip(d["shock_h"][1:], d["inertialess"]["shock_h"][1:]):
        assert full == pytest.approx(ie, rel=0.02)
    assert png.stat().st_size > 1000


def test_solve_zero_friction(capsys):
    d = run_json(capsys, "solve", "--mach", "0.6", "--t-end", "2", "--n-out", "2", "--cells", "400",
                 "--friction", "0")
    assert "inertialess" not in d
    assert d["shock_pressure"][-1] == pytest.approx(d["zero_friction_shock"]["pressure"], rel=0.01)


def test_wall_heating_constant_flux(capsys):
    d = run_json(capsys, "wall-heating", "--q-w-m2", "1e9", "--b-w", "10000", "--t-end-s", "1e-6")
    assert d["temperature_rise_k"] == pytest.approx(2e9 * math.sqrt(1e-6 / math.pi) / 1e4)
    assert d["time_to_melt_s"] == pytest.approx(math.pi * (1e4 * 222.0 / 2e9) ** 2)


def test_wall_heating_paper_estimate(capsys):
    # defaults: Class A HMX behind the zero-friction shock at 100 m/s, steel wall
    d = run_json(capsys, "wall-heating")
    assert 30.0 < d["mean_rate_k_per_us"] < 300.0  # "of order 100 C per microsecond"
    assert d["post_shock_state"]["phi"] > 0.563


@pytest.mark.parametrize("argv,option", [
    (["shock", "--phi0", "1.5", "--mach", "0.6"], "--phi0"),
    (["shock", "--phi0", "0", "--mach", "0.6"], "--phi0"),
    (["shock", "--mach", "-0.6"], "--mach"),
    (["shock"], "--mach"),
    (["solve", "--mach", "0"], "--mach"),
    (["solve", "--mach", "0.6", "--friction", "-1"], "--friction"),
    (["solve", "--mach", "0.6", "--cells", "3"], "--cells"),
    (["inertialess", "--mach", "0.6", "--t-end", "-1"], "--t-end"),
    (["critical", "--phi0", "0.65", "--phi1", "0.5"], "--phi1"),
    (["friction-wave", "--mach", "0.1", "--tau", "1,-2"], "--tau"),
    (["wall-heating", "--b-w", "-5"], "--b-w"),
    (["wall-heating", "--poisson", "0.7"], "--poisson"),
    (["shock", "--mach", "0.6", "--law-table", "/nonexistent/table.csv"], "--law-table"),
])
def test_bad_input_one_line_exit_2(capsys, argv, option):
    rc, out, err = run(capsys, *argv)
    assert rc == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and option in lines[0] and "Traceback" not in err


def test_bad_range_message_names_range(capsys):
    rc, _, err = run(capsys, "shock", "--phi0", "1.5", "--mach", "0.6")
    assert rc == 2 and "(0, 1)" in err


def test_unparsable_number_exits_2_one_line(capsys):
    from tubedem.cli import main

    assert main(["theory", "shock", "--phi0", "abc"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--phi0" in err[0]


def test_law_table(capsys, tmp_path):
    from tubedem.theory.compaction import HillKapilaLaw
    import numpy as np

    hk = HillKapilaLaw(0.6, 1e-8)
    p = np.concatenate([[0.0], np.geomspace(1e4, 1e10, 60)])
    table = tmp_path / "law.csv"
    table.write_text("# p_pa, phi\n" + "\n".join(f"{a:.10g}, {b:.12g}" for a, b in zip(p, hk.phi(p))))
    d = run_json(capsys, "shock", "--law-table", str(table), "--mach", "0.5")
    ref = run_json(capsys, "shock", "--phi0", "0.6", "--mach", "0.5")
    assert d["law"] == "TabulatedLaw" and d["phi0"] == pytest.approx(0.6)
    assert d["phi"] == pytest.approx(ref["phi"], abs=3e-3)
    bad = tmp_path / "bad.csv"
    bad.write_text("0, 0.6\n1, 0.5\n2, 0.7\n")
    rc, _, err = run(capsys, "shock", "--law-table", str(bad), "--mach", "0.5")
    assert rc == 2 and "--law-table" in err and len(err.strip().splitlines()) == 1


def test_from_run_feeds_the_scales_with_what_the_bed_measured(capsys, tmp_path):
    """--from-run takes phi0, K, mu_mob, delta and the grain density of a run's summary.json: the
    friction length of the continuum scales is then delta/(mu_mob K), the DEM's own."""
    summary = {"phi0": 0.55, "K": 0.45, "mu_mobilised": 0.29, "delta_m": 0.0025, "density_kg_m3": 2500.0,
               "piston_speed_m_s": 0.1}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    out = run_json(capsys, "friction-wave", "--mach", "0.01", "--s0-per-pa", "1e-7", "--from-run", str(tmp_path))
    assert out["phi0"] == 0.55
    assert out["scales"]["K"] == 0.45
    assert out["scales"]["length_m"] == pytest.approx(0.0025 / (0.29 * 0.45), rel=1e-12)
    assert out["from_run"]["options"]["mu"] == pytest.approx(0.29 / 0.55, rel=1e-12)
    # an option given on the command line wins over the run's value
    out = run_json(capsys, "friction-wave", "--mach", "0.01", "--s0-per-pa", "1e-7", "--phi0", "0.6",
                   "--from-run", str(tmp_path))
    assert out["phi0"] == 0.6 and "phi0" not in out["from_run"]["options"]


def test_from_run_without_a_finished_run_is_one_line(capsys, tmp_path):
    rc, out, err = run(capsys, "shock", "--mach", "0.5", "--from-run", str(tmp_path))
    assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1 and "--from-run" in err
