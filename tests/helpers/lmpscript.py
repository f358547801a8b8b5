"""A small LIGGGHTS input-script reader for the tests: commands as token lists.

Joins '&' continuation lines, drops comments, expands ``include`` files, and substitutes
``${name}`` from the script's own ``variable NAME index VALUE`` lines, so that tests assert on
the commands that LIGGGHTS would run, not on substrings that might sit in a comment.
"""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _logical_lines(text: str):
    buf = ""
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].rstrip()
        if line.endswith("&"):
            buf += line[:-1] + " "
            continue
        buf += line
        if buf.strip():
            yield buf.strip()
        buf = ""


def commands(text: str, include_root: Path = ROOT) -> list[list[str]]:
    """Every command of the script (includes expanded), variables substituted where known."""
    out: list[list[str]] = []
    vars_: dict[str, str] = {}

    def walk(t: str):
        for line in _logical_lines(t):
            line = re.sub(r"\$\{(\w+)\}", lambda m: vars_.get(m.group(1), m.group(0)), line)
            tok = line.split()
            if tok[0] == "include":
                walk((include_root / tok[1]).read_text())
                continue
            if tok[0] == "variable" and len(tok) >= 4 and tok[2] == "index" and tok[1] not in vars_:
                vars_[tok[1]] = tok[3]
            out.append(tok)

    walk(text)
    return out


class Script:
    def __init__(self, text: str):
        self.cmds = commands(text)

    def named(self, command: str) -> list[list[str]]:
        return [c for c in self.cmds if c[0] == command]

    def fix(self, fix_id: str) -> list[str] | None:
        for c in self.named("fix"):
            if c[1] == fix_id:
                return c
        return None

    def fix_styles(self) -> set[str]:
        return {c[3] for c in self.named("fix")}

    def property_globals(self) -> set[str]:
        return {c[4] for c in self.named("fix") if c[3] == "property/global"}

    def compute_styles(self) -> set[str]:
        return {c[3] for c in self.named("compute")}

    def pair_style(self) -> list[str]:
        (p,) = self.named("pair_style")
        return p

    def dump(self, dump_id: str) -> list[str] | None:
        for c in self.named("dump"):
            if c[1] == dump_id:
                return c
        return None

    def dump_columns(self, dump_id: str = "frames") -> list[str]:
        d = self.dump(dump_id)
        return d[6:] if d else []

    def variable(self, name: str) -> str:
        for c in self.named("variable"):
            if c[1] == name:
                return c[3]
        raise KeyError(name)
