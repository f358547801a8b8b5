"""Bad scenes: each exits with status 2 and one line naming the key, before anything runs."""
from __future__ import annotations

import pytest

from helpers import SMALL_SCENE, run_cli
from tubedem import scene as scene_mod


def _edit(text: str, section: str, key: str, value: str | None) -> str:
    out, current = [], None
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("["):
            current = s.strip("[]")
        elif current == section and s.split("=")[0].strip() == key:
            if value is None:
                continue
            line = f"{key} = {value}"
        out.append(line)
    return "\n".join(out) + "\n"


CASES = [
    ("missing key", _edit(SMALL_SCENE, "tube", "diameter_m", None), "tube.diameter_m"),
    ("negative diameter", _edit(SMALL_SCENE, "bed", "particle_diameter_m", "-0.001"), "bed.particle_diameter_m"),
    ("negative wall friction", _edit(SMALL_SCENE, "friction", "tube_wall", "-0.1"), "friction.tube_wall"),
    ("zero piston speed", _edit(SMALL_SCENE, "piston", "speed_m_s", "0.0"), "piston.speed_m_s"),
    ("narrow tube", _edit(SMALL_SCENE, "tube", "diameter_m", "0.0015"), "tube.diameter_m"),
    ("typo", SMALL_SCENE.replace("tube_wall = 0.3", "tube_wal = 0.3"), "friction.tube_wal"),
    ("wrong type", _edit(SMALL_SCENE, "bed", "length_m", '"long"'), "bed.length_m"),
    ("not TOML", "this is [not toml\n", "not valid TOML"),
]


@pytest.mark.parametrize("name,text,needle", CASES, ids=[c[0] for c in CASES])
def test_bad_scene_exits_2_with_one_line(tmp_path, name, text, needle):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "run"
    proc = run_cli("run", path, "--out", out)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert needle in lines[0]
    assert "Traceback" not in proc.stderr
    assert not (out / "summary.json").exists()


def test_error_names_allowed_values():
    with pytest.raises(scene_mod.SceneError, match=r"friction.tube_wall = -0.1: must be a number >= 0"):
        scene_mod.from_dict({"friction": {"tube_wall": -0.1}})


def test_typo_suggests_the_key():
    text = _edit(SMALL_SCENE, "friction", "tube_wall", None) + ""
    import tomllib
    data = tomllib.loads(SMALL_SCENE)
    data["friction"]["tube_wal"] = data["friction"].pop("tube_wall")
    with pytest.raises(scene_mod.SceneError, match="did you mean 'tube_wall'"):
        scene_mod.from_dict(data)


def test_missing_scene_file(tmp_path):
    proc = run_cli("run", tmp_path / "nope.toml")
    assert proc.returncode == 2 and "not found" in proc.stderr


def test_defaults_filled_and_units_in_schema():
    import tomllib
    s = scene_mod.from_dict(tomllib.loads(SMALL_SCENE))
    assert s["friction.piston"] == 0.0 and s["numerics.dt_fraction_rayleigh"] == 0.15
    assert s.slice_width_m == pytest.approx(1e-3)
    table = scene_mod.schema_markdown()
    assert "| `bed.particle_diameter_m` | float | m | required |" in table
    assert "| `tube.section` | str | - | 'circle' | one of 'circle', 'rectangle' |" in table


def test_the_scene_keys_page_lists_every_scene_key():
    from helpers import ROOT
    assert scene_mod.schema_markdown() in (ROOT / "docs" / "scene.md").read_text(), \
        "docs/scene.md is stale: regenerate its table from `tubedem schema`"


def test_np_sets_the_processes_and_the_run_directory_records_them(tmp_path):
    """--np N is numerics.processes = N in the scene the run directory keeps; out of range it is one
    line and exit 2 before anything is written."""
    import tomllib

    from tubedem.cli.common import with_engine_options as _with_processes

    path = tmp_path / "small.toml"
    path.write_text(SMALL_SCENE)
    base = scene_mod.load(path)
    s = _with_processes(base, 3)
    assert s.numerics.processes == 3 and base.numerics.processes == 0
    again = tomllib.loads(s.text)
    assert again["numerics"]["processes"] == 3
    assert {k: v for k, v in again.items() if k != "numerics"} == \
        {k: v for k, v in tomllib.loads(SMALL_SCENE).items() if k != "numerics"}
    assert _with_processes(base, None) is base
    for bad in ("0", "300"):
        proc = run_cli("pack", path, "--out", tmp_path / "run", "--np", bad)
        assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert "--np" in proc.stderr and "must be an integer >= 1 and <= 256" in proc.stderr
        assert not (tmp_path / "run").exists()
