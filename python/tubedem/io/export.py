"""The piston stage of a run written in another trajectory format, through MDAnalysis' writers.

``export(run_dir, out, fmt, length_unit)`` streams the frames of :func:`tubedem.io.universe.universe`
into one MDAnalysis writer (XYZ, PDB, DCD, XTC, TRR, GRO, NCDF: :data:`FORMATS`), a frame at a time.
MDAnalysis labels lengths Angstrom and its text writers keep a few decimals (XYZ 5, PDB and GRO 3,
XTC a precision of 0.001), so positions in metres would lose the grains: they are written in
``length_unit`` (default mm, so 1 um in the worst of them), velocities in the same unit per second,
and in PDB the grain radius (in ``length_unit``) as the B-factor. The positions are MDAnalysis'
float32 (module doc of :mod:`tubedem.io.universe`): for overlaps and energies keep the run's own dumps.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from tubedem.errors import UserInputError

__all__ = ["FORMATS", "LENGTH_UNITS", "export"]

FORMATS = ("xyz", "pdb", "dcd", "xtc", "trr", "gro", "ncdf")
LENGTH_UNITS = {"m": 1.0, "mm": 1.0e3, "um": 1.0e6}


def export(run_dir: str | Path, out: str | Path, fmt: str, length_unit: str = "mm") -> dict:
    """Write every frame of the run's piston stage to ``out`` in ``fmt``; returns what was written."""
    import MDAnalysis as mda

    from tubedem.io.universe import universe

    if fmt not in FORMATS:
        raise UserInputError(f"--to {fmt}: allowed: {', '.join(FORMATS)}")
    if length_unit not in LENGTH_UNITS:
        raise UserInputError(f"--length-unit {length_unit}: allowed: {', '.join(LENGTH_UNITS)}")
    scale = LENGTH_UNITS[length_unit]
    u = universe(run_dir)
    atoms = u.atoms
    if fmt == "pdb":
        u.add_TopologyAttr("tempfactors")
    out = Path(out)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")            # MDAnalysis' notes on the missing unit cell and names
        try:
            with mda.Writer(str(out), n_atoms=atoms.n_atoms, format=fmt.upper()) as w:
                for ts in u.trajectory:
                    ts.positions = ts.positions * scale
                    if ts.has_velocities:
                        ts.velocities = ts.velocities * scale
                    if fmt == "pdb":
                        atoms.tempfactors = np.asarray(ts.data["radius"], float) * scale
                    w.write(atoms)
        except OSError as exc:
            raise UserInputError(f"--out {out}: cannot be written ({exc.strerror or exc})") from None
    return {"out": str(out), "format": fmt, "frames": u.trajectory.n_frames, "grains": atoms.n_atoms,
            "length_unit": length_unit}
