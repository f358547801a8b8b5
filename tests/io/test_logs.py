"""Tests of tubedem.io.logs on a synthetic LIGGGHTS 3.8 log with two runs and interleaved junk."""
from __future__ import annotations

import numpy as np
import pytest

from tubedem.io.logs import Log, ThermoStream, read_log

LOG_TEXT = """\
LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled 2018-11-09-13:20:56 by dem, git commit 86548e2b)
atom_style	granular
atom_modify	map array
boundary	f f f
newton		off
communicate	single vel yes
units		si
region		reg cylinder z 0 0 0.025 -0.001 0.101 units box
create_box	1 reg
Created orthogonal box = (-0.025 -0.025 -0.001) to (0.025 0.025 0.101)
  1 by 1 by 2 MPI processor grid
fix		m1 all property/global youngsModulus peratomtype 5.e6
fix		tube all wall/gran model hertz tangential history mesh n_meshes 1 meshes cad1 store_force yes
compute		1 all erotate/sphere
thermo_style	custom step atoms ke c_1 vol
thermo		100
thermo_modify	lost ignore norm no
compute_modify	thermo_temp dynamic yes
WARNING: Changing thermo_temp compute to be dynamic (../thermo.cpp:495)
run		1000
Setting up run at Tue Jan 16 10:12:31 2024

INFO: Particle insertion ins: inserting every 0 steps
Memory usage per processor = 4.52325 Mbytes
    Step    Atoms         KinEng            c_1         Volume 
       0        0             -0              0      0.0002549 
INFO: Particle insertion ins: inserted 300 particle templates (mass 8.168141e-04) at step 1
 - a total of 300 particle templates (mass 8.168141e-04) inserted so far.
     100      300  0.00012345678   1.2345e-05      0.0002549 
INFO: Particle insertion ins: done here
WARNING: Particle insertion: Less insertions than requested (../fix_insert.cpp:802)
     200      300  0.00023456789   2.3456e-05      0.0002549 
     300      300 
     400      300          -nan    3.4567e-05      0.0002549 
     500      300   1e-4   4e-05 0.0002549 trailing
      0.5     300   1e-4   4e-05 0.0002549
    1000      300        1.1e-06        3.3e-07      0.0002549 
Loop time of 1.234 on 2 procs for 1000 steps with 300 atoms

Pair  time (%) = 0.201 (16.3)
Neigh time (%) = 0.05 (4.1)
Nlocal:    150 ave 152 max 148 min
Histogram: 1 0 0 0 0 0 0 0 0 1
Total # of neighbors = 1234
Dangerous builds = 0
thermo_style	custom step atoms ke c_1 vol cpu
fix		piston all move/mesh mesh cad2 linear 0. 0. -0.05
run		2000 upto
Setting up run at Tue Jan 16 10:12:33 2024

Memory usage per processor = 4.6 Mbytes
    Step    Atoms         KinEng            c_1         Volume            CPU 
    1000      300        1.1e-06        3.3e-07      0.0002549              0 
    1500      300   0.0004     5e-05      0.0002540     0.62 
WARNING: Wall/gran: Particle-wall overlap > 10% of radius (../fix_wall_gran.cpp:712)
    2000      300   0.0005     6e-05      0.0002531     1.25 
Loop time of 2.5 on 2 procs for 1000 steps with 300 atoms

Total wall time: 0:00:03
"""


@pytest.fixture
def log_path(tmp_path):
    path = tmp_path / "log.liggghts"
    path.write_text(LOG_TEXT)
    return path


def test_two_runs_thermo_blocks(log_path):
    log = read_log(log_path)
    assert isinstance(log, Log)
    assert len(log.runs) == 2
    first, second = log.runs
    assert list(first) == ["Step", "Atoms", "KinEng", "c_1", "Volume"]
    assert first["Step"].dtype == np.int64
    np.testing.assert_array_equal(first["Step"], [0, 100, 200, 400, 1000])
    np.testing.assert_array_equal(first["Atoms"], [0, 300, 300, 300, 300])
    np.testing.assert_array_equal(first["c_1"], [0, 1.2345e-05, 2.3456e-05, 3.4567e-05, 3.3e-07])
    ke = first["KinEng"]
    assert ke[0] == 0 and ke[1] == 0.00012345678 and np.isnan(ke[3]) and ke[4] == 1.1e-06
    assert list(second) == ["Step", "Atoms", "KinEng", "c_1", "Volume", "CPU"]
    np.testing.assert_array_equal(second["Step"], [1000, 1500, 2000])
    np.testing.assert_array_equal(second["Volume"], [0.0002549, 0.0002540, 0.0002531])
    np.testing.assert_array_equal(second["CPU"], [0, 0.62, 1.25])
    np.testing.assert_array_equal(log.column("Step"), [0, 100, 200, 400, 1000, 1000, 1500, 2000])
    with pytest.raises(KeyError):
        log.column("Temp")


def test_loop_times_atoms_warnings(log_path):
    log = read_log(log_path)
    assert log.loop_times_s == [1.234, 2.5]
    assert log.n_procs == [2, 2] and log.n_steps == [1000, 1000]
    assert log.n_atoms == 300 and log.n_atoms_per_run == [300, 300]
    assert log.version.startswith("Version LIGGGHTS-PUBLIC 3.8.0")
    assert log.warnings == [
        "WARNING: Changing thermo_temp compute to be dynamic (../thermo.cpp:495)",
        "WARNING: Particle insertion: Less insertions than requested (../fix_insert.cpp:802)",
        "WARNING: Wall/gran: Particle-wall overlap > 10% of radius (../fix_wall_gran.cpp:712)",
    ]
    assert log.errors == [] and log.completed


def test_text_and_path_give_the_same_log(log_path):
    a, b = read_log(log_path), read_log(LOG_TEXT)
    assert a.loop_times_s == b.loop_times_s and a.warnings == b.warnings
    for ra, rb in zip(a.runs, b.runs):
        assert ra.keys() == rb.keys()
        for k in ra:
            np.testing.assert_array_equal(ra[k], rb[k])


def test_run_that_dies_with_an_error():
    text = LOG_TEXT.split("Loop time of 2.5")[0] + (
        "ERROR: Lost atoms: original 300 current 299 (../thermo.cpp:398)\n"
        "Last command: run 2000 upto\n"
        "    2500      300   0.0005     6e-05      0.0002531     1.25 \n"
    )
    log = read_log(text)
    assert len(log.runs) == 2
    np.testing.assert_array_equal(log.runs[1]["Step"], [1000, 1500, 2000])  # nothing after the ERROR
    assert log.errors == ["ERROR: Lost atoms: original 300 current 299 (../thermo.cpp:398)"]
    assert log.loop_times_s == [1.234]
    assert not log.completed


def test_openmp_loop_line_and_no_thermo():
    log = read_log("Step Temp\n0 1.5\n10 1.25\n"
                   "Loop time of 0.5 on 4 procs (2 MPI x 2 OpenMP) for 10 steps with 32000 atoms\n")
    assert log.loop_times_s == [0.5] and log.n_procs == [4] and log.n_atoms == 32000
    np.testing.assert_array_equal(log.runs[0]["Temp"], [1.5, 1.25])
    empty = read_log("LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0)\nunits si\n")
    assert empty.runs == [] and empty.n_atoms is None and empty.loop_times_s == []


def test_thermo_stream_line_by_line_matches_read_log():
    stream = ThermoStream()
    seen = []
    progress = []
    for line in LOG_TEXT.splitlines(keepends=True):
        for step, row in stream.feed(line):
            seen.append((stream.run_index, step, row))
            progress.append(stream.progress(step, first_step=0))
    log = read_log(LOG_TEXT)
    assert [s for _, s, _ in seen] == log.column("Step").tolist()
    run0 = [row for k, _, row in seen if k == 0]
    assert run0[1] == {"Step": 100, "Atoms": 300.0, "KinEng": 0.00012345678, "c_1": 1.2345e-05,
                       "Volume": 0.0002549}
    assert isinstance(run0[1]["Step"], int)
    assert [row["CPU"] for k, _, row in seen if k == 1] == [0.0, 0.62, 1.25]
    assert stream.run_steps == 2000 and progress[-1] == 1.0 and progress[1] == pytest.approx(0.1)
    assert stream.loop_times_s == [1.234, 2.5] and len(stream.warnings) == 3
    assert not stream.in_block and stream.header is None


def test_thermo_stream_generator_and_chunks():
    stream = ThermoStream()
    assert stream.progress(10) is None
    rows = list(stream.rows(iter(["Step Atoms\n", "INFO: something\n", "5 10\n", "junk junk\n", "6 11"])))
    assert [(s, r["Atoms"]) for s, r in rows] == [(5, 10.0), (6, 11.0)]
    assert stream.in_block and stream.header == ["Step", "Atoms"]
    # Several complete lines in one call.
    assert [s for s, _ in stream.feed("7 12\n8 13\nLoop time of 1 on 1 procs for 3 steps with 13 atoms\n")] == [7, 8]
    assert not stream.in_block and stream.n_atoms == [13]
    assert stream.feed("9 14\n") == []  # outside a block


def test_a_run_0_block_is_dropped_with_its_setup_values(log_path):
    text = LOG_TEXT.replace("Total wall time: 0:00:03\n", """run 0 post no
Setting up run at Tue Jan 16 10:12:36 2024

Memory usage per processor = 4.6 Mbytes
    Step    Atoms         KinEng            c_1         Volume            CPU 
    2000      300   0.0005     1.2e-04      0.0002531     1.25 
Loop time of 3.7e-07 on 2 procs for 0 steps with 300 atoms

Total wall time: 0:00:03
""")
    log = read_log(text)
    assert log.n_steps == [1000, 1000, 0] and log.column("c_1")[-1] == 1.2e-04
    kept = log.without_empty_runs()
    assert kept.n_steps == [1000, 1000] and len(kept.runs) == 2 and kept.completed
    assert kept.column("c_1")[-1] == 6e-05
    assert read_log(LOG_TEXT).without_empty_runs().column("Step").tolist() == log.column("Step").tolist()[:-1]


def test_the_progress_bar_shows_rate_and_time_left(capsys):
    from tubedem.engines.liggghts import progress_bar

    bar = progress_bar(1000, "piston", "step")
    bar.update(400)
    bar.close()
    err = capsys.readouterr().err
    assert "piston" in err and "400/1.00k" in err and "step/s" in err and "<" in err    # rate, elapsed<left
