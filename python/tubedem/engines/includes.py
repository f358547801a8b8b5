"""The include files of the stage scripts (``inc.*``: what each effect or step of a stage adds), package data of tubedem.

They live in ``tubedem/data/inputs/`` and are read through :mod:`importlib.resources`, so that an
installed wheel finds them as the source tree does. The rendered scripts read them as ``include
inputs/inc.<name>``, relative to the directory LIGGGHTS runs in, so a run directory holds a copy in
its inputs/ (:meth:`~tubedem.engines.liggghts.Liggghts.write_input`) and ``tubedem render`` writes
one beside the scripts it renders; the repository's inputs/inc.* are that copy, which a test keeps
equal to these files. The uniaxial-strain cell's script ``in.cell`` (``tubedem.run.cell``) is one
fixed file beside them, every value an ``index`` variable, copied the same way.
"""
from __future__ import annotations

from importlib.resources import files
from importlib.resources.abc import Traversable
from pathlib import Path

PACKAGE_DIR = ("data", "inputs")          # under the tubedem package


def include_dir() -> Traversable:
    return files("tubedem").joinpath(*PACKAGE_DIR)


def include_files() -> list[Traversable]:
    """Every include file ``inc.*``, by name."""
    return sorted((f for f in include_dir().iterdir() if f.name.startswith("inc.")), key=lambda f: f.name)


def include_text(name: str) -> str:
    """The text of include file ``name`` (e.g. ``inc.stress``)."""
    return include_dir().joinpath(name).read_text()


def write_includes(dest: str | Path) -> list[Path]:
    """Copy every include file into folder ``dest`` (which must exist); returns the files written."""
    out = []
    for f in include_files():
        p = Path(dest) / f.name
        p.write_bytes(f.read_bytes())
        out.append(p)
    return out


CELL_SCRIPT = "in.cell"


def cell_script_text() -> str:
    return include_dir().joinpath(CELL_SCRIPT).read_text()


def write_cell_script(dest: str | Path) -> Path:
    """Copy the cell's script into folder ``dest`` (which must exist); returns the file written."""
    p = Path(dest) / CELL_SCRIPT
    p.write_text(cell_script_text())
    return p
