"""The summary contract: one entry per key, SI units, and the command that prints it."""
import json

from helpers import run_cli
from tubedem.run.summary_schema import SUMMARY, summary_markdown, undocumented_keys

SUFFIXES = {"_m": "m", "_pa": "Pa", "_s": "s", "_m_s": "m/s", "_per_s": "1/s", "_per_m": "1/m", "_n": "N",
            "_k": "K", "_w": "W", "_w_m2": "W/m^2", "_kg_m3": "kg/m^3"}
UNITS = {"", "-", "m", "s", "Pa", "N", "K", "W", "W/m^2", "m/s", "1/s", "1/m", "kg/m^3"}


def test_every_key_once_with_an_si_unit_and_a_meaning():
    names = [f.name for f in SUMMARY]
    assert len(names) == len(set(names)) and len(names) >= 100
    for f in SUMMARY:
        assert f.unit in UNITS, f.name
        assert f.meaning and f.writer, f.name
        # a key whose name ends in a unit carries that unit (the longest suffix that matches)
        suffix = max((x for x in SUFFIXES if f.name.endswith(x)), key=len, default=None)
        if suffix is not None and f.name not in ("mu_w",):      # Hill & Kapila's wall friction, not watts
            assert f.unit == SUFFIXES[suffix], (f.name, f.unit)


def test_undocumented_keys_are_named():
    assert undocumented_keys({"K": 0.4, "phi0": 0.55}) == []
    assert undocumented_keys({"K": 0.4, "K_typo": 1, "new_thing": 2}) == ["K_typo", "new_thing"]


def test_schema_command_prints_the_summary_table():
    proc = run_cli("schema", "--summary")
    assert proc.returncode == 0
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("| key | unit | meaning |") and len(lines) == len(SUMMARY) + 2
    assert "`wave_speed_m_s` | m/s |" in proc.stdout
    assert summary_markdown() == proc.stdout.strip()


def test_the_docs_hold_the_current_table():
    from helpers import ROOT

    text = (ROOT / "docs" / "summary.md").read_text()
    assert summary_markdown() in text, "docs/summary.md is stale: regenerate it from `tubedem schema --summary`"
