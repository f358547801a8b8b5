"""The generated reference pages of the documentation site (``docs/build_site.py``): the command line
from the argparse parser of :func:`tubedem.cli.main.build_parser` (:func:`cli_markdown`), every scene
key from :data:`tubedem.scene.SCHEMA` (:func:`scene_markdown`, where docs/scene.md is missing), and :func:`github_slug`, the heading
anchors spelled as GitHub spells them, so that a ``#anchor`` written for the README on GitHub also
resolves in the site; generated here so that the site's build and its test share one text.
"""
from __future__ import annotations

import argparse
import html
import os
import re
from contextlib import contextmanager

HELP_COLUMNS = "100"          # the width of every usage block, whatever the terminal
_MARKDOWN_SPECIAL = re.compile(r"([\\`*_\[\]])")
_LITERAL = re.compile(r"``(.+?)``")          # a docstring's reStructuredText literal


@contextmanager
def _fixed_width():
    """argparse reads COLUMNS when it formats a help text: fix it (and colours off) for the block."""
    saved = {k: os.environ.get(k) for k in ("COLUMNS", "NO_COLOR")}
    os.environ.update(COLUMNS=HELP_COLUMNS, NO_COLOR="1")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _subcommands(parser: argparse.ArgumentParser) -> list[tuple[str, str, argparse.ArgumentParser]]:
    """(name, one-line help, parser) of each subcommand of ``parser``, in the order they were added."""
    out, seen = [], set()
    for action in parser._actions:
        if not isinstance(action, argparse._SubParsersAction):
            continue
        helps = {a.dest: a.help or "" for a in action._choices_actions}
        for name, sub in action.choices.items():
            if id(sub) not in seen:            # an alias names the same parser again
                seen.add(id(sub))
                out.append((name, helps.get(name, ""), sub))
    return out


def command_tree(parser: argparse.ArgumentParser | None = None, prefix: tuple[str, ...] = ()):
    """Every command below ``parser`` (default: the ``tubedem`` parser), depth first, as
    (words after ``tubedem``, one-line help, parser); the top-level parser itself first, as ()."""
    if parser is None:
        from tubedem.cli.main import build_parser

        parser = build_parser()
        yield (), parser.description or "", parser
    for name, help_, sub in _subcommands(parser):
        words = prefix + (name,)
        yield words, help_, sub
        yield from command_tree(sub, words)


def _prose(text: str) -> str:
    """A help text as one markdown paragraph: its reStructuredText literals as code spans, every
    other markup character taken literally."""
    pieces = _LITERAL.split(" ".join(text.split()))
    return "".join(f"`{p}`" if i % 2 else _MARKDOWN_SPECIAL.sub(r"\\\1", html.escape(p, quote=False))
                   for i, p in enumerate(pieces))


def cli_markdown() -> str:
    """The CLI reference page: per command and subcommand a heading ``## tubedem <cmd> [<sub>]``, its
    one-line help and its ``--help`` text (at :data:`HELP_COLUMNS` columns) in a fenced block."""
    parts = ["# CLI reference", "",
             "Generated from the argparse parser of `tubedem.cli.main.build_parser`: the same text as "
             "`tubedem <command> --help`.", ""]
    with _fixed_width():
        for words, help_, parser in command_tree():
            parts += [f"## {' '.join(('tubedem',) + words)}", ""]
            if help_:
                parts += [_prose(help_), ""]
            parts += ["```text", parser.format_help().rstrip(), "```", ""]
    return "\n".join(parts)


def scene_markdown() -> str:
    """The scene keys page: a title line and the table of ``tubedem schema``."""
    from tubedem.scene import schema_markdown

    return ("# Scene keys\n\nEvery key a scene TOML file may hold, generated from `tubedem.scene.SCHEMA` "
            "(the same table as `tubedem schema`).\n\n" + schema_markdown() + "\n")


def github_slug(value: str, separator: str = "-") -> str:
    """A heading's anchor as GitHub makes it: lower case, every character that is not a letter, a
    digit, a space, ``-`` or ``_`` dropped, each space a ``-`` (the signature of Python-Markdown's toc
    ``slugify``; its tags already stripped by toc)."""
    value = "".join(c for c in value.strip().lower() if c.isalnum() or c in " -_")
    return value.replace(" ", separator)
