"""Safe by construction: the run directory is tubedem's own, the engine dies with tubedem, and every
failure ends in its documented exit status with FAILED saying why.

Each test asserts the outcome, not that something ran: files kept byte for byte, the status and the
one line, what FAILED says, and that no process of the run is left (a scan of /proc for working
directories inside the run directory).
"""
from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

from helpers import ROOT, SMALL_SCENE, run_cli
from helpers.runprocs import engine_pid, read_only_bind, run_processes, start_cli, tmpfs, tree, wait_until
from tubedem.cli.main import main
from tubedem.errors import EXIT_STATUS

# a shorter bed and stroke than the shared small run: a whole run in a few seconds
TINY = (SMALL_SCENE.replace("length_m = 0.020", "length_m = 0.012").replace("solid_fraction = 0.55", "solid_fraction = 0.52")
        .replace("stroke_m = 0.0024", "stroke_m = 0.0012").replace("frames = 60", "frames = 20"))
UNSETTLED = TINY + "\n[pour]\nmax_time_s = 0.001\n"          # the pour cannot come to rest: exit 2 after it ran
# built in Python and used as built: straight to the piston stage
RELAXED = TINY.replace("[piston]", "[packing]\nmethod = \"relaxation\"\n\n[piston]")
# the whole stroke (no stop at a target load): a piston stage of a few seconds to interrupt
LONG = RELAXED.replace("target_stress_pa = 1.0e6", "target_stress_pa = 0.0")
RESTARTABLE = LONG.replace("frames = 20", "frames = 20\nrestart_every_frames = 2")


def _scene(dir_: Path, text: str = TINY, name: str = "tiny.toml") -> Path:
    p = dir_ / name
    p.write_text(text)
    return p


def _last_line(stderr: str) -> str:
    assert "Traceback" not in stderr, stderr[-2000:]
    return stderr.strip().splitlines()[-1]


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def _main(capsys, *argv) -> tuple[int, str]:
    """``tubedem ARGV`` in this process: (status, the one line it printed on stderr)."""
    status = main([str(a) for a in argv])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return status, lines[0]


# -------------------------------------------------------------------------- the output location
def test_out_dot_in_a_clone_is_refused_and_the_clone_is_intact(tmp_path):
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    inputs = tree(clone / "inputs")
    for argv in (["run", "--out", "."], ["pack", "--out", "."], ["run", "--out", ".", "--overwrite"],
                 ["run", "--out", "inputs"], ["run", "--out", ".", "--resume"]):
        proc = run_cli(argv[0], "inputs/scenes/default.toml", *argv[1:], cwd=clone)
        assert proc.returncode == 2, (argv, proc.stderr[-1500:])
        assert proc.stderr.count("\n") == 1 and "not a tubedem run directory" in _last_line(proc.stderr), argv
    assert tree(clone / "inputs") == inputs
    status = subprocess.run(["git", "status", "--porcelain"], cwd=clone, capture_output=True, text=True, check=True)
    assert status.stdout == ""


def test_out_at_a_file_a_read_only_place_or_proc_is_refused(tmp_path, capsys, monkeypatch):
    scene = _scene(tmp_path)
    a_file = tmp_path / "a_file"
    a_file.write_text("the user's\n")
    for argv, needle in ((["run", scene, "--out", a_file], "is a file"),
                         (["pack", scene, "--out", a_file], "is a file"),
                         (["run", scene, "--out", "/proc/tubedem-safety"], "cannot be created"),
                         (["render", scene, "--out", a_file], "render --out"),
                         (["render", scene, "--out", "/proc/tubedem-safety"], "render --out")):
        status, line = _main(capsys, *argv)
        assert status == 2 and needle in line, (argv, line)
    assert a_file.read_text() == "the user's\n"
    assert not Path("/proc/tubedem-safety").exists()

    ro = tmp_path / "ro"
    ro.mkdir()
    with read_only_bind(ro) as bound:
        if bound:
            how = "a read-only bind mount"
        elif os.geteuid() != 0:
            how = "chmod 0o500"
            ro.chmod(0o500)
        else:                           # root bypasses permission bits and cannot mount here
            how = "a monkeypatched os.mkdir"

            def denied(*args, **kwargs):
                raise PermissionError(errno.EACCES, "Permission denied")
            monkeypatch.setattr(os, "mkdir", denied)
        with capsys.disabled():
            print(f"read-only --out by {how}")
        for argv in (["run", scene, "--out", ro / "run"], ["pack", scene, "--out", ro / "run"],
                     ["render", scene, "--out", ro / "inputs"]):
            status, line = _main(capsys, *argv)
            assert status == 2 and ("cannot be created" in line or "cannot be written" in line), (how, line)
        if how != "a monkeypatched os.mkdir":
            status, line = _main(capsys, "run", scene, "--out", ro)
            assert status == 2 and "not writable" in line, (how, line)
        monkeypatch.undo()
        assert os.listdir(ro) == []
    ro.chmod(0o700)


def test_tubedem_deletes_only_what_it_wrote(tmp_path):
    from tubedem.run.rundir import MARKER, foreign_file, remove_own

    run, outside = tmp_path / "run", tmp_path / "outside"
    outside.mkdir()
    (outside / "precious.txt").write_text("the user's\n")
    own = [MARKER, "FAILED", "summary.json", "axial_stress_map.png", "inputs/in.piston", "logs/log.pour",
           "packing/state.json", "dumps/dump.100.txt", "restart/piston.100.restart", "piston_replay/dumps/dump.5.txt"]
    for name in own:
        (run / name).parent.mkdir(parents=True, exist_ok=True)
        (run / name).write_text("tubedem's\n")
    assert foreign_file(run) is None
    for theirs, named in (("notes.txt", "notes.txt"), ("dumps/notes.txt", "dumps/notes.txt"),
                          ("analysis/fit.py", "analysis"), ("packing/link", "packing/link")):
        (run / theirs).parent.mkdir(parents=True, exist_ok=True)
        if theirs.endswith("link"):
            (run / theirs).symlink_to(outside)
        else:
            (run / theirs).write_text("the user's\n")
        assert foreign_file(run) == run / named
        remove_own(run)
        left = [os.path.relpath(os.path.join(d, f), run) for d, dirs, files in os.walk(run) for f in files + dirs
                if not os.path.isdir(os.path.join(d, f)) or os.path.islink(os.path.join(d, f))]
        assert left == [theirs]
        (run / theirs).unlink()
        shutil.rmtree(run / "analysis", ignore_errors=True)
        for name in own:
            (run / name).parent.mkdir(parents=True, exist_ok=True)
            (run / name).write_text("tubedem's\n")
    assert (outside / "precious.txt").read_text() == "the user's\n"


def test_default_out_is_results_scene_name(tmp_path, monkeypatch, capsys):
    from tubedem.run import pipeline

    seen = []
    monkeypatch.setattr(pipeline.Run, "execute", lambda self, packing_only=False: seen.append(self.out) or {})
    monkeypatch.chdir(tmp_path)
    main(["pack", str(_scene(tmp_path))])
    assert seen == [Path("results/small")]


def test_exit_statuses_are_in_the_help(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for code, what in EXIT_STATUS.items():
        assert f"{code:>3}  {what}" in text
    assert {0, 2, 3, 4, 5, 129, 130, 143} <= set(EXIT_STATUS)


def test_processes_depend_on_the_bed_not_the_machine(monkeypatch):
    import tomllib

    from tubedem.run.context import MPI_MIN_GRAINS, processes_for
    from tubedem.scene import from_dict

    scene = from_dict(tomllib.loads(TINY))
    counts = set()
    for cores in (1, 2, 64):
        monkeypatch.setattr(os, "cpu_count", lambda: cores)
        counts.add((processes_for(scene, MPI_MIN_GRAINS - 1), processes_for(scene, MPI_MIN_GRAINS)))
    assert counts == {(1, 2)}


# -------------------------------------------------------------------------- LIGGGHTS runs
@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A tiny run, while a second run into the same directory is tried: (out, first, its stderr,
    FAILED while it ran, the second's CompletedProcess)."""
    d = tmp_path_factory.mktemp("safety")
    scene, out = _scene(d), d / "run"
    first = start_cli("run", scene, "--out", out, "--no-progress")
    wait_until(lambda: (out / "logs" / "log.pour").exists(), 120, "the first run's pour", first)
    in_progress = (out / "FAILED").read_text()
    second = run_cli("run", scene, "--out", out, "--no-progress")
    _, stderr = first.communicate(timeout=600)
    return out, first, stderr, in_progress, second


@pytest.mark.liggghts
def test_a_second_run_into_a_directory_in_use_exits_2_and_the_first_completes(finished):
    out, first, stderr, in_progress, second = finished
    assert second.returncode == 2 and second.stderr.count("\n") == 1
    assert "in use by another tubedem run" in _last_line(second.stderr)
    assert first.returncode == 0, stderr[-1500:]
    assert in_progress.startswith("in progress")
    assert (out / "summary.json").is_file() and not (out / "FAILED").exists()
    marker = json.loads((out / ".tubedem-run").read_text())
    assert marker["scene"] == "small" and {"version", "created"} <= set(marker)


@pytest.mark.liggghts
def test_a_failing_rerun_never_destroys_a_finished_run(finished, tmp_path):
    out = tmp_path / "r1"
    shutil.copytree(finished[0], out)
    before = tree(out)
    unsettled = _scene(tmp_path, UNSETTLED, "unsettled.toml")
    for command in ("run", "pack"):
        refused = run_cli(command, unsettled, "--out", out)
        assert refused.returncode == 2 and refused.stderr.count("\n") == 1
        assert "holds a finished run" in _last_line(refused.stderr)
        failing = run_cli(command, unsettled, "--out", out, "--overwrite")
        assert failing.returncode == 2
        line = _last_line(failing.stderr)
        assert "pour.max_time_s" in line and "still holds the finished run" in line and "r1.failed" in line
        assert tree(out) == before
        attempt = tmp_path / "r1.failed"
        assert (attempt / "FAILED").read_text().startswith("PackingError: scene key pour.max_time_s")
        assert (attempt / "logs" / "log.pour").is_file() and not (tmp_path / "r1.partial").exists()
    (out / "notes.txt").write_text("the user's\n")
    proc = run_cli("run", _scene(tmp_path), "--out", out, "--overwrite")
    assert proc.returncode == 2 and "holds notes.txt, which tubedem did not write" in _last_line(proc.stderr)
    assert (out / "notes.txt").read_text() == "the user's\n"


@pytest.mark.liggghts
def test_overwrite_replaces_a_finished_run_once_the_new_one_completed(finished, tmp_path):
    out = tmp_path / "r1"
    shutil.copytree(finished[0], out)
    proc = run_cli("pack", _scene(tmp_path, RELAXED), "--out", out, "--overwrite")
    assert proc.returncode == 0, proc.stderr[-1500:]
    assert json.loads(proc.stdout)["packing_dir"] == f"{out}/packing"
    assert (out / "packing" / "packing.json").is_file() and not (out / "summary.json").exists()
    assert not (out / "FAILED").exists() and sorted(p.name for p in tmp_path.iterdir()) == ["r1", "tiny.toml"]


@pytest.mark.liggghts
@pytest.mark.parametrize("sig,status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)], ids=["SIGTERM", "SIGINT"])
def test_a_signal_mid_piston_ends_the_engine_and_leaves_failed(tmp_path, sig, status):
    out = tmp_path / "run"
    proc = start_cli("run", _scene(tmp_path, LONG), "--out", out, "--no-progress")
    engine = wait_until(lambda: (out / "logs" / "log.piston").exists() and engine_pid(out), 120, "the piston stage", proc)
    wait_until(lambda: any((out / "dumps").iterdir()), 120, "a frame of the piston stage", proc)
    os.kill(proc.pid, sig)               # tubedem alone, as kill, timeout or a batch scheduler do
    _, stderr = proc.communicate(timeout=120)
    name = signal.Signals(sig).name
    assert proc.returncode == status and name in _last_line(stderr)
    failed = (out / "FAILED").read_text()
    assert failed.startswith("Interrupted: stopped by") and name in failed
    assert not (out / "summary.json").exists()
    assert run_processes(out) == [] and not _alive(engine)


@pytest.fixture(scope="module")
def engine_killed(tmp_path_factory):
    """A run whose LIGGGHTS process got SIGKILL mid-piston, after two restart files:
    (out, scene, status, stderr)."""
    d = tmp_path_factory.mktemp("killed")
    scene, out = _scene(d, RESTARTABLE), d / "run"
    proc = start_cli("run", scene, "--out", out, "--no-progress")
    wait_until(lambda: len(list((out / "restart").glob("piston.*.restart"))) >= 2 if (out / "restart").is_dir() else 0,
               120, "two restart files", proc)
    os.kill(engine_pid(out), signal.SIGKILL)
    _, stderr = proc.communicate(timeout=120)
    return out, scene, proc.returncode, stderr


@pytest.mark.liggghts
def test_kill_9_of_the_engine_is_an_engine_failure(engine_killed):
    out, _, status, stderr = engine_killed
    assert status == 4 and "killed by SIGKILL" in _last_line(stderr)
    assert (out / "FAILED").read_text().startswith("EngineError: LIGGGHTS stage piston failed: killed by SIGKILL")
    assert not (out / "summary.json").exists() and run_processes(out) == []


@pytest.mark.liggghts
def test_resume_from_a_truncated_restart_file_is_an_engine_failure(engine_killed, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(engine_killed[0], out)
    newest = max((out / "restart").glob("piston.*.restart"), key=lambda p: int(p.name.split(".")[1]))
    newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])
    proc = run_cli("run", engine_killed[1], "--out", out, "--resume")
    assert proc.returncode == 4
    assert f"restart file restart/{newest.name} is corrupt or truncated" in _last_line(proc.stderr)
    assert (out / "FAILED").read_text().startswith("EngineError: restart file")
    assert not (out / "summary.json").exists() and run_processes(out) == []


@pytest.mark.liggghts
def test_resume_with_a_corrupt_state_or_another_process_count_exits_2(engine_killed, tmp_path, capsys):
    out = tmp_path / "run"
    shutil.copytree(engine_killed[0], out)
    state = out / "packing" / "state.json"
    good = json.loads(state.read_text())
    state.write_text('{"bed": ')
    status, line = _main(capsys, "run", engine_killed[1], "--out", out, "--resume")
    assert status == 2 and f"{state}: not the state of a run" in line
    good["bed"]["processes"] = 2
    state.write_text(json.dumps(good))
    status, line = _main(capsys, "run", engine_killed[1], "--out", out, "--resume")
    assert status == 2 and "the run used 2 MPI process(es), this scene gives 1" in line


@pytest.mark.liggghts
def test_a_full_disk_leaves_failed_and_one_line(tmp_path, capsys, monkeypatch):
    scene = _scene(tmp_path)
    disk = tmp_path / "disk"
    with tmpfs(disk, "1m") as mounted:
        if mounted:
            print("full disk: a 1 MiB tmpfs")
            proc = run_cli("run", scene, "--out", disk / "run", "--no-progress")
            status, line = proc.returncode, _last_line(proc.stderr)
        else:                            # no mount here: ENOSPC simulated in the first stage
            with capsys.disabled():
                print("full disk: a simulated ENOSPC")
            from tubedem.run import pipeline

            def full(ctx):
                raise OSError(errno.ENOSPC, "No space left on device", str(ctx.dir.path / "logs" / "log.pour"))
            monkeypatch.setattr(pipeline, "pour", full)
            status = main(["run", str(scene), "--out", str(disk / "run"), "--no-progress"])
            line = _last_line(capsys.readouterr().err)
        assert status == 5 and "the disk is full" in line, line
        failed = (disk / "run" / "FAILED").read_text()
        assert failed.startswith("OutputFailed: ") and "the disk is full" in failed
        assert not (disk / "run" / "summary.json").exists() and run_processes(disk) == []


@pytest.mark.liggghts
@pytest.mark.parametrize("breakage,needle", [
    ("no summary", "no summary.json (not a finished run)"),
    ("invalid summary", "summary.json: not valid JSON"),
    ("summary without a key", "summary.json: lacks phi0"),
    ("no profiles", "profiles.csv: not found"),
    ("truncated profiles", "profiles.csv: not the profiles of a run"),
])
def test_report_on_a_broken_run_directory_exits_2_naming_the_file(finished, tmp_path, capsys, breakage, needle):
    d = tmp_path / "run"
    shutil.copytree(finished[0], d)
    summary = json.loads((d / "summary.json").read_text())
    if breakage == "no summary":
        (d / "summary.json").unlink()
    elif breakage == "invalid summary":
        (d / "summary.json").write_text('{"phi0": ')
    elif breakage == "summary without a key":
        del summary["phi0"]
        (d / "summary.json").write_text(json.dumps(summary))
    elif breakage == "no profiles":
        (d / "profiles.csv").unlink()
    else:                                # cut in the middle of a row
        lines = (d / "profiles.csv").read_text().splitlines()
        (d / "profiles.csv").write_text("\n".join(lines[: len(lines) // 2] + [lines[len(lines) // 2][:5]]))
    status, line = _main(capsys, "report", d)
    assert status == 2 and needle in line, line
