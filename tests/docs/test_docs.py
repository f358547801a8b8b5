"""The documentation site (docs/build_site.py, MkDocs --strict) builds without a warning, holds every
page of its nav, names every subcommand of the parser and every scene key, shows every image, and
a broken link or anchor fails the build (so that this test can fail)."""
from __future__ import annotations

import argparse
import importlib.util
import re
import shutil

import pytest
import yaml

from helpers import ROOT

from tubedem.cli.main import build_parser
from tubedem.scene import SCHEMA


def _load_build_site():
    spec = importlib.util.spec_from_file_location("build_site", ROOT / "docs" / "build_site.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


bs = _load_build_site()
IMAGE_LINK = re.compile(r"!\[[^\]]*\]\(")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The staged pages and the strict build of them: (staging docs dir, site dir, status, log)."""
    tmp = tmp_path_factory.mktemp("docs")
    config = bs.stage(tmp / "staging")
    status, log = bs.mkdocs_build(config, tmp / "site", strict=True)
    return config, tmp / "site", status, log


def _nav_pages(items) -> list[str]:
    pages = []
    for item in items:
        (value,) = item.values()
        pages += _nav_pages(value) if isinstance(value, list) else [value]
    return pages


def _subcommands(parser, words=()):
    """Every command path below ``parser``, walked here independently of tubedem.cli.reference."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield words + (name,)
                yield from _subcommands(sub, words + (name,))


def test_the_site_builds_strict_without_a_warning(built):
    _, _, status, log = built
    assert bs.warnings(log) == [], "the strict build warns:\n" + "\n".join(bs.warnings(log))
    assert status == 0, log


def test_every_page_of_the_nav_is_in_the_site(built):
    config, site, _, _ = built
    nav = _nav_pages(yaml.load(config.read_text(), Loader=yaml.Loader)["nav"])
    assert nav[0] == "index.md" and {"cli.md", "scene.md", "summary.md", "theory.md"} <= set(nav)
    staged = {p.relative_to(config.parent / "docs").as_posix() for p in (config.parent / "docs").rglob("*.md")}
    assert staged == set(nav), "staged pages missing from the nav, or nav pages not staged"
    missing = [p for p in nav if not (site / p.removesuffix(".md")).with_suffix(".html").is_file()]
    assert missing == []


def test_the_cli_page_names_every_subcommand(built):
    config, site, _, _ = built
    headings = set(re.findall(r"^## (tubedem.*)$", (config.parent / "docs" / "cli.md").read_text(), re.M))
    commands = {" ".join(("tubedem",) + words) for words in _subcommands(build_parser())}
    assert len(commands) > 10
    assert commands - headings == set()
    assert (site / "cli.html").is_file()


def test_the_scene_page_holds_every_scene_key(built):
    config, _, _, _ = built
    page = (config.parent / "docs" / "scene.md").read_text()
    assert [k.path for k in SCHEMA if f"`{k.path}`" not in page] == []


def test_every_image_of_the_sources_is_shown(built):
    config, site, _, _ = built
    docs = config.parent / "docs"
    for src in [ROOT / "README.md", *(ROOT / "docs").glob("*.md"), *(ROOT / "bench").glob("*.md")]:
        dst = "index.md" if src.name == "README.md" else src.relative_to(ROOT).as_posix().removeprefix("docs/")
        if (docs / dst).is_file():
            assert len(IMAGE_LINK.findall((docs / dst).read_text())) == len(IMAGE_LINK.findall(src.read_text())), dst
    for page in site.rglob("*.html"):
        for src in re.findall(r'<img[^>]* src="([^"]+)"', page.read_text()):
            assert src.startswith("http") or (page.parent / src).is_file(), f"{page.name}: {src}"


def test_links_are_rewritten_for_the_site():
    readme, guide = bs.Page("README.md", "index.md"), bs.Page("docs/guide.md", "guide.md")
    bench = bs.Page("bench/ACCURACY.md", "bench/ACCURACY.md")
    assert bs.rewrite_target(readme, "docs/theory.md#part-2") == "theory.md#part-2"
    assert bs.rewrite_target(readme, "bench/SEEDS.md") == "bench/SEEDS.md"
    assert bs.rewrite_target(readme, "pyproject.toml") is None          # a repository file: a code span
    assert bs.rewrite_target(readme, "https://example.org/x.md") == "https://example.org/x.md"
    assert bs.rewrite_target(guide, "../bench/SEEDS.md") == "bench/SEEDS.md"
    assert bs.rewrite_target(guide, "../README.md#two-commands") == "index.md#two-commands"
    assert bs.rewrite_target(guide, "no-such-page.md") == "no-such-page.md"   # left for MkDocs to report
    assert bs.rewrite_target(bench, "SEEDS.md") == "SEEDS.md"
    assert bs.rewrite_target(bench, "../docs/theory.md") == "../theory.md"
    text = "see [the script](../pyproject.toml), `[code](x.md)` and [theory](../docs/theory.md)\n"
    assert bs.rewrite_markdown(bench, text) == "see `the script`, `[code](x.md)` and [theory](../theory.md)\n"


def test_a_broken_link_or_anchor_fails_the_strict_build(built, tmp_path):
    config, _, _, _ = built
    shutil.copytree(config.parent, tmp_path / "staging")
    index = tmp_path / "staging" / "docs" / "index.md"
    index.write_text(index.read_text() + "\n[nowhere](no-such-page.md) and [no heading](theory.md#no-such-anchor)\n")
    status, log = bs.mkdocs_build(tmp_path / "staging" / "mkdocs.yml", tmp_path / "site", strict=True)
    said = "\n".join(bs.warnings(log))
    assert status != 0
    assert "no-such-page.md" in said and "no-such-anchor" in said, log
