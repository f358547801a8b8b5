"""Scene text never becomes a LIGGGHTS command: every string key, made hostile behind the
validation's back, renders either to the same commands as the benign scene or to a refusal."""
from __future__ import annotations

import tomllib

import pytest

from helpers import SMALL_SCENE
from tubedem.engines.render import render_stage
from tubedem.engines.stages import nominal_values
from tubedem.errors import UserInputError
from tubedem.scene import SCHEMA, from_dict

HOSTILE = ["x\nshell touch PWNED\n#", "$(touch PWNED)", "${HOME}", "a'b\"c", "a # b", "a &\nrun 1",
           "shell rm -rf /", "v_x\r\nprint boom", "`id`"]
STRING_KEYS = [k.path for k in SCHEMA if k.type is str]


def _commands(script: str) -> list[str]:
    """The command lines LIGGGHTS would execute: `&` continues a line, `#` starts a comment."""
    joined = script.replace("&\n", " ").replace("\r", "\n")
    out = []
    for line in joined.split("\n"):
        line = line.split("#", 1)[0].strip() if not line.lstrip().startswith("#") else ""
        if line:
            out.append(line)
    return out


@pytest.mark.parametrize("key", STRING_KEYS)
@pytest.mark.parametrize("text", HOSTILE, ids=range(len(HOSTILE)))
def test_hostile_string_adds_no_command(key, text):
    benign = from_dict(tomllib.loads(SMALL_SCENE))
    values = nominal_values(benign)
    hostile = from_dict(tomllib.loads(SMALL_SCENE))
    hostile.values[key] = text               # past the validation, as a library caller could
    for stage, vals in values.items():
        try:
            script = render_stage(hostile, stage, vals)
        except (UserInputError, ValueError, KeyError):
            continue                          # refused: nothing rendered
        assert "PWNED" not in "\n".join(_commands(script))
        assert _commands(script) == _commands(render_stage(benign, stage, vals)), (key, stage)


def test_the_validation_refuses_them_first():
    for text in HOSTILE:
        data = tomllib.loads(SMALL_SCENE)
        data["scene"]["name"] = text
        with pytest.raises(UserInputError, match="scene.name"):
            from_dict(data)


def test_a_variable_that_is_not_a_plain_value_is_refused():
    scene = from_dict(tomllib.loads(SMALL_SCENE))
    vals = dict(nominal_values(scene)["piston"], data="packing/x.data\nshell touch PWNED")
    with pytest.raises(UserInputError, match="stage variable data"):
        render_stage(scene, "piston", vals)
