"""Parameter sweeps (tubedem.study.sweep): the grid, its validation before anything runs, resuming,
sweep.csv, a dask executor, and a clean stop on Ctrl-C. The runs here are a stand-in command that
writes a summary.json from its scene, so the machinery is tested in seconds."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from tubedem.errors import UserInputError

from helpers import SMALL_SCENE
from tubedem.study.sweep import Sweep, SweepInputError, parse_values, plan

FAKE = textwrap.dedent("""
    import json, sys, time, tomllib, pathlib
    args = sys.argv[1:]
    scene = tomllib.loads(pathlib.Path(args[1]).read_text())
    out = pathlib.Path(args[args.index("--out") + 1]); out.mkdir(parents=True, exist_ok=True)
    u = scene["piston"]["speed_m_s"]
    time.sleep(float(scene.get("pour", {}).get("rest_speed_m_s", 0.002)) * 1000 - 2)  # 0.002: no wait
    if u > 0.25:
        (out / "FAILED").write_text("EngineError: boom\\n"); print("tubedem: boom", file=sys.stderr); sys.exit(4)
    (out / "summary.json").write_text(json.dumps({"piston_speed_m_s": u, "wave_speed_m_s": 300 + 1.4 * u,
                                                   "seed": scene["scene"]["seed"], "stable": True}))
""")


@pytest.fixture
def scene_file(tmp_path):
    p = tmp_path / "small.toml"
    p.write_text(SMALL_SCENE)
    return p


@pytest.fixture
def fake(tmp_path):
    f = tmp_path / "fake_tubedem.py"
    f.write_text(FAKE)
    return [sys.executable, str(f)]


def test_grid_times_seeds_each_point_validated(scene_file):
    grid = {"piston.speed_m_s": parse_values("piston.speed_m_s", "0.1,0.2"),
            "friction.tube_wall": parse_values("friction.tube_wall", "0.2,0.4,0.6")}
    pts = plan(scene_file, grid, seeds=2)
    assert len(pts) == 12 and len({p.label for p in pts}) == 12
    assert {p.seed for p in pts} == {15485863, 15486863}
    assert {(p.values["piston.speed_m_s"], p.values["friction.tube_wall"]) for p in pts} == \
        {(u, m) for u in (0.1, 0.2) for m in (0.2, 0.4, 0.6)}
    assert all("speed_m_s = " in p.scene_text for p in pts)


@pytest.mark.parametrize("key,values,needle", [
    ("piston.speed", "0.1", "did you mean 'piston.speed_m_s'"),
    ("piston.speed_m_s", "0.1,fast", "'fast' is not a number"),
    ("piston.speed_m_s", "0.1,0.1", "distinct values"),
    ("output.frames", "10,2.5", "'2.5' is not an integer"),
])
def test_bad_values_name_the_option(key, values, needle):
    with pytest.raises(SweepInputError, match=needle):
        parse_values(key, values)


def test_a_point_the_schema_refuses_stops_the_sweep_before_it_runs(scene_file, tmp_path):
    with pytest.raises(SweepInputError, match="piston.speed_m_s = -0.1"):
        plan(scene_file, {"piston.speed_m_s": [0.1, -0.1]}, seeds=1)
    assert not (tmp_path / "sweep").exists()


def test_np_and_engine_set_every_point_without_naming_it(scene_file):
    """tubedem sweep --np 2 --engine lammps: every point's scene runs so, and its label stays the grid's."""
    import tomllib

    pts = plan(scene_file, {"piston.speed_m_s": [0.1, 0.2]}, seeds=1,
               fixed={"numerics.processes": 2, "numerics.engine": "lammps"})
    assert all(tomllib.loads(p.scene_text)["numerics"] == {**tomllib.loads(p.scene_text)["numerics"], "processes": 2,
                                                             "engine": "lammps"} for p in pts)
    assert all("processes" not in p.label and "engine" not in p.label for p in pts)
    with pytest.raises(SweepInputError, match="numerics.processes"):
        plan(scene_file, {"numerics.processes": [1, 2]}, seeds=1, fixed={"numerics.processes": 2})
    with pytest.raises(UserInputError, match="numerics.processes"):
        plan(scene_file, {"piston.speed_m_s": [0.1]}, seeds=1, fixed={"numerics.processes": 999})


def read_csv(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_sweep_runs_resumes_and_writes_one_row_per_run(scene_file, fake, tmp_path):
    pts = plan(scene_file, {"piston.speed_m_s": [0.1, 0.2, 0.3]}, seeds=2)
    out = tmp_path / "sweep"
    Sweep(pts, out, command=fake).run(jobs=2)
    rows = read_csv(out / "sweep.csv")
    assert len(rows) == 6
    by = {(float(r["piston.speed_m_s"]), int(r["seed"])): r for r in rows}
    assert by[(0.1, 15485863)]["status"] == "done"
    assert float(by[(0.2, 15486863)]["wave_speed_m_s"]) == pytest.approx(300 + 1.4 * 0.2)
    assert by[(0.3, 15485863)]["status"] == "failed" and by[(0.3, 15485863)]["error"] == "tubedem: boom"
    assert all((out / r["run_dir"]).is_dir() for r in rows)
    # seeds.csv: one row per value, the mean over its finished seeds (the fake's Us is seed-independent)
    seeds = {float(r["piston.speed_m_s"]): r for r in read_csv(out / "seeds.csv")}
    assert [int(seeds[u]["runs"]) for u in (0.1, 0.2, 0.3)] == [2, 2, 0]
    assert float(seeds[0.2]["wave_speed_m_s_mean"]) == pytest.approx(300.28)
    assert float(seeds[0.2]["wave_speed_m_s_sd"]) == 0.0 and seeds[0.3]["wave_speed_m_s_mean"] == ""
    # again: the finished runs are not run again, the failed ones are
    pts = plan(scene_file, {"piston.speed_m_s": [0.1, 0.2, 0.3]}, seeds=2)
    Sweep(pts, out, command=fake).run(jobs=2)
    status = [r["status"] for r in read_csv(out / "sweep.csv")]
    assert status.count("skipped") == 4 and status.count("failed") == 2
    # a finished run the instruments flagged stays unstable on a resumed sweep, out of seeds.csv
    flagged = out / by[(0.1, 15485863)]["run_dir"] / "summary.json"
    flagged.write_text(json.dumps({**json.loads(flagged.read_text()), "stable": False}))
    Sweep(plan(scene_file, {"piston.speed_m_s": [0.1, 0.2, 0.3]}, seeds=2), out, command=fake).run(jobs=2)
    rows = {(float(r["piston.speed_m_s"]), int(r["seed"])): r["status"] for r in read_csv(out / "sweep.csv")}
    assert rows[(0.1, 15485863)] == "unstable" and rows[(0.1, 15486863)] == "skipped"
    assert int({float(r["piston.speed_m_s"]): r for r in read_csv(out / "seeds.csv")}[0.1]["runs"]) == 1


def test_a_point_that_cannot_pack_is_not_run_again(scene_file, fake, tmp_path):
    """A point whose FAILED says PackingError, with the same scene, fails again at once with that line (the same
    scene and seed cannot pack on a second try); with another scene, or another failure, it runs again."""
    out = tmp_path / "sweep"
    pts = plan(scene_file, {"piston.speed_m_s": [0.3]}, seeds=1)
    Sweep(pts, out, command=fake).run(jobs=1)
    (out / "runs" / pts[0].label / "FAILED").write_text("PackingError: scene key bed.solid_fraction = 0.585: out of reach\n")
    done = Sweep(plan(scene_file, {"piston.speed_m_s": [0.3]}, seeds=1), out, command=fake).run(jobs=1)
    assert done[0].status == "failed" and done[0].error.startswith("PackingError: scene key bed.solid_fraction")
    other = plan(scene_file, {"piston.speed_m_s": [0.3]}, seeds=1, fixed={"numerics.processes": 1})
    assert other[0].label == pts[0].label and other[0].scene_text != pts[0].scene_text
    done = Sweep(other, out, command=fake).run(jobs=1)
    assert done[0].error == "tubedem: boom"          # another scene at the same point: run again
    (out / "runs" / pts[0].label / "FAILED").write_text("PackingError: scene key bed.solid_fraction = 0.585: out of reach\n")
    Path(str(out / "runs" / pts[0].label) + ".toml").write_text(pts[0].scene_text)
    (out / "runs" / pts[0].label / "FAILED").write_text("Interrupted: SIGTERM\n")
    done = Sweep(plan(scene_file, {"piston.speed_m_s": [0.3]}, seeds=1), out, command=fake).run(jobs=1)
    assert done[0].error == "tubedem: boom"          # run again: the stand-in's own failure


def test_the_same_sweep_on_a_dask_cluster(scene_file, fake, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    pts = plan(scene_file, {"piston.speed_m_s": [0.1, 0.2]}, seeds=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        done = Sweep(pts, tmp_path / "sweep", command=fake).run(executor=client)
    assert [p.status for p in done] == ["done", "done"]
    assert [p.summary["wave_speed_m_s"] for p in done] == pytest.approx([300.14, 300.28])


def test_ctrl_c_stops_the_sweep_and_its_runs(scene_file, fake, tmp_path):
    """A slow stand-in run (``pour.rest_speed_m_s`` sets its sleep): SIGINT to the sweep alone ends it
    with status 130, sweep.csv written, and no run left behind."""
    slow = tmp_path / "slow.toml"
    slow.write_text(SMALL_SCENE + "\n[pour]\nrest_speed_m_s = 0.03\n")        # sleeps 28 s
    # the sweep as a terminal starts it: a shell's background job (a CI script run with &) starts
    # with SIGINT ignored, which Python then leaves ignored
    code = textwrap.dedent(f"""
        import signal, sys
        signal.signal(signal.SIGINT, signal.default_int_handler)
        from tubedem.cli.common import report_errors
        from tubedem.study.sweep import Sweep, plan
        pts = plan({str(slow)!r}, {{"piston.speed_m_s": [0.1, 0.2, 0.15]}}, seeds=1)
        sys.exit(report_errors(lambda: Sweep(pts, __import__("pathlib").Path({str(tmp_path / 'sweep')!r}),
                                             command={fake!r}).run(jobs=2)))
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and len(_children(proc.pid)) < 2:
        time.sleep(0.1)
    kids = _children(proc.pid)
    assert len(kids) == 2
    os.kill(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=30) == 130
    assert (tmp_path / "sweep" / "sweep.csv").is_file()
    time.sleep(0.2)
    assert not [k for k in kids if os.path.exists(f"/proc/{k}") and _state(k) != "Z"]


def _children(pid: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    if int(fh.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(d))
            except (OSError, ValueError, IndexError):
                pass
    return out


def _state(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


SHARING = textwrap.dedent("""
    import json, sys, pathlib
    args = sys.argv[1:]
    out = pathlib.Path(args[args.index("--out") + 1])
    for d in ("logs", "packing", "inputs"):
        (out / d).mkdir(parents=True, exist_ok=True)
    (out / "inputs" / "scene.toml").write_text(pathlib.Path(args[1]).read_text())
    packing = args[args.index("--packing") + 1] if "--packing" in args else None
    (out / "packing" / "state.json").write_text("{}")
    (out / "logs" / "log.piston").write_text("")
    (out / "summary.json").write_text(json.dumps({"stable": True, "packing_from": packing}))
""")


def test_a_shared_packing_sweep_packs_each_seed_once(scene_file, tmp_path):
    """Sweep(share_packing=True): a point presses the bed of an earlier point of its seed (its piston stage begun),
    so three speeds at two seeds pack twice; without it, every point packs."""
    f = tmp_path / "sharing.py"
    f.write_text(SHARING)
    pts = plan(scene_file, {"piston.speed_m_s": [0.1, 0.2, 0.3]}, seeds=2)
    done = Sweep(pts, tmp_path / "shared", command=[sys.executable, str(f)], share_packing=True).run(jobs=1)
    donors = {p.label: p.summary["packing_from"] for p in done}
    packed = [k for k, v in donors.items() if v is None]
    assert len(packed) == 2
    assert {k.split("seed=")[1] for k in packed} == {str(p.seed) for p in pts}
    for p in done:
        if donors[p.label] is not None:
            assert Path(donors[p.label]).name.split("seed=")[1] == str(p.seed)      # its own seed's bed
    plain = Sweep(plan(scene_file, {"piston.speed_m_s": [0.1, 0.2]}, seeds=1), tmp_path / "plain",
                  command=[sys.executable, str(f)]).run(jobs=1)
    assert all(p.summary["packing_from"] is None for p in plain)
