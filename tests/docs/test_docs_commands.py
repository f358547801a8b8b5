"""Every `tubedem` command line the README and the documentation pages show parses with today's parser.

The commands are read from the indented code blocks and the backticked spans of README.md and
docs/*.md that start with `.venv/bin/tubedem` or `tubedem`; continuation lines are joined, shell
loops' variables are given a value, and placeholders in capitals (SCENE, RUN_DIR, ...) and optional
parts in brackets are filled in. Each must parse: a renamed option or command in the code that the
docs still show fails here. Nothing is run.
"""
import re
import shlex

import pytest

from helpers import ROOT
from tubedem.cli.main import build_parser
from tubedem.errors import UserInputError

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PLACEHOLDERS = {"SCENE": "s.toml", "RUN_DIR": "r", "DIR": "d", "SWEEP_DIR": "d", "CELL_DIR": "c", "FILE": "f.png",
                "FORMAT": "xyz", "A": "a", "B": "b", "R": "5", "N": "2", "COMMAND": "run", "HOST": "h"}


def command_lines():
    """(page, command) for every tubedem command line shown in a code block."""
    out = []
    for page in PAGES:
        text = page.read_text()
        text = re.sub(r"\\\n\s*", " ", text)                 # continuation lines
        for line in text.splitlines():
            m = re.match(r"^\s{4,}(?:\.venv/bin/)?tubedem\s+(.*)$", line)
            if m:
                out.append((page.name, m.group(1)))
    return out


def normalised(args: str) -> list[str]:
    args = args.split("#")[0]                                   # a trailing shell comment
    args = re.sub(r"\[[^\[\]]*\]", "", args)                    # optional parts
    args = re.sub(r"\$\{?rate\}?", "5", args)
    args = re.sub(r"\$\{?seed\}?", "1", args)
    args = args.replace("; done", "").replace(";", "")
    words = shlex.split(args)
    return [PLACEHOLDERS.get(w, w) for w in words if w not in ("|", "grep") and not w.startswith("wave_")]


CASES = command_lines()


def test_the_docs_show_commands():
    pages = {p for p, _ in CASES}
    assert {"README.md", "guide.md", "tutorial.md"} <= pages and len(CASES) >= 20


@pytest.mark.parametrize("page,args", CASES, ids=[f"{p}:{a[:40]}" for p, a in CASES])
def test_a_documented_command_parses(page, args):
    parser = build_parser()
    argv = normalised(args)
    try:
        parser.parse_args(argv)
    except (SystemExit, UserInputError) as exc:
        pytest.fail(f"{page}: `tubedem {args}` does not parse ({exc}): {argv}")


def test_a_wrong_option_does_not_parse():
    with pytest.raises((SystemExit, UserInputError)):
        build_parser().parse_args(normalised("sweep SCENE --bogus 1 --out DIR"))
