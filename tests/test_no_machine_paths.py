"""Nothing the repository holds points at this machine or at the sources that do not travel with it: no
absolute path of the machine the benches ran on (their files name paths relative to the repository,
bench/harness.py ``portable``), no user home, and not the sources' folder beside the repository."""
import subprocess

import pytest

from helpers import ROOT

# spelled from parts, so that this file does not hold what it looks for
FORBIDDEN = tuple(f"/{top}/" for top in ("work", "home", "root")) + ("/".join(("..", "sha" + "red")),)


def tracked_text_files():
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "ls-files"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return []
    if out.returncode != 0:
        return []
    return [ROOT / p for p in out.stdout.splitlines() if not p.endswith((".png", ".stl", ".bin"))]


def test_no_tracked_file_names_a_machine_path():
    files = tracked_text_files()
    if not files:
        pytest.skip("not a git checkout")
    bad = []
    for f in files:
        if not f.is_file():
            continue
        try:
            text = f.read_text()
        except UnicodeDecodeError:
            continue
        bad += [f"{f.relative_to(ROOT)}: {w}" for w in FORBIDDEN if w in text]
    assert not bad, f"machine paths in the repository: {bad[:10]}"
