"""Binary LAMMPS dumps (``dump custom`` into a ``.bin`` file): read without a text parse, bit for bit
the values of a full-precision text dump."""
from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from tubedem.io.dumps import COLUMNS_FILE, DumpError, iter_dumps, read_dump


def _chunks(values, chunks: int) -> bytes:
    """The per-atom values as ``chunks`` chunks (one per writing process), each its size then its doubles."""
    return b"".join(np.array([part.size], "<i4").tobytes() + part.astype("<f8").tobytes()
                    for part in np.array_split(values, chunks))


def _binary_frame(step, ids, values, box=((0, 1), (0, 2), (-1, 3)), chunks=2) -> bytes:
    n, size_one = values.shape
    head = np.array([step, n], "<i8").tobytes() + np.array([0, 1, 1, 1, 1, 0, 0], "<i4").tobytes()
    head += np.asarray(box, "<f8").ravel().tobytes() + np.array([size_one, chunks], "<i4").tobytes()
    return head + _chunks(values, chunks)


def test_synthetic_binary_frames_sorted_by_id(tmp_path):
    rng = np.random.default_rng(5)
    ids = rng.permutation(np.arange(1, 41)).astype(float)
    vals = np.column_stack([ids, rng.random((40, 3))])
    path = tmp_path / "dump.100.bin"
    path.write_bytes(_binary_frame(100, ids, vals) + _binary_frame(200, ids, vals[::-1]))
    (tmp_path / COLUMNS_FILE).write_text("id x y z\n")
    frames = read_dump(path)
    assert [f.timestep for f in frames] == [100, 200]
    order = np.argsort(ids)
    for f in frames:
        assert np.array_equal(f["id"], np.arange(1, 41))
        assert np.array_equal(f["x"], vals[order, 1]) and np.array_equal(f["z"], vals[order, 3])
    assert frames[0].boundary == ("ff", "ff", "pp") and np.array_equal(frames[0].box, [[0, 1], [0, 2], [-1, 3]])
    assert [f.timestep for f in iter_dumps(str(tmp_path / "dump.*.bin"))] == [100, 200]


def test_truncated_or_mislabelled_binary_is_one_line(tmp_path):
    vals = np.column_stack([np.arange(1.0, 6.0), np.zeros(5)])
    path = tmp_path / "dump.0.bin"
    path.write_bytes(_binary_frame(0, None, vals)[:-12])
    with pytest.raises(DumpError, match="file ends inside"):
        read_dump(path, ["id", "x"])
    path.write_bytes(_binary_frame(0, None, vals))
    with pytest.raises(DumpError, match="2 values per atom, 3 column names"):
        read_dump(path, ["id", "x", "y"])
    with pytest.raises(DumpError, match="carries no column names"):
        read_dump(path)


SCRIPT = """atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
region box block 0 0.01 0 0.01 0 0.01 units box
create_box 1 box
neighbor 0.0002 bin
fix m all property/global youngsModulus peratomtype 5e6
fix p all property/global poissonsRatio peratomtype 0.3
fix c all property/global coefficientRestitution peratomtypepair 1 0.5
fix f all property/global coefficientFriction peratomtypepair 1 0.5
pair_style gran model hertz tangential history
pair_coeff * *
lattice sc 0.00095
create_atoms 1 box
set group all diameter 0.001 density 2500
fix integr all nve/sphere
compute st all stress/atom
dump b all custom 10 dump.*.bin {cols}
dump_modify b sort id
dump t all custom 10 dump.*.txt {cols}
dump_modify t sort id format "{fmt}"
run 20
"""


@pytest.mark.liggghts
def test_liggghts_binary_dump_equals_its_full_precision_text_dump(tmp_path):
    cols = "id type x y z vx vy vz radius c_st[1] c_st[2] c_st[3]".split()
    fmt = " ".join("%d" if c in ("id", "type") else "%.17g" for c in cols)
    (tmp_path / "in.test").write_text(SCRIPT.format(cols=" ".join(cols), fmt=fmt))
    subprocess.run([shutil.which("liggghts"), "-in", "in.test"], cwd=tmp_path, check=True, capture_output=True)
    binary = list(iter_dumps(str(tmp_path / "dump.*.bin"), columns=cols))
    text = list(iter_dumps(str(tmp_path / "dump.*.txt")))
    assert [f.timestep for f in binary] == [f.timestep for f in text] == [0, 10, 20]
    for b, t in zip(binary, text):
        assert b.n_atoms == t.n_atoms > 1000
        assert np.array_equal(b.box, t.box)
        for c in cols:
            assert np.array_equal(b[c], t[c]), c
    assert np.ptp(binary[-1]["vx"]) > 0 and np.ptp(binary[-1]["c_st[1]"]) > 0   # overlapping grains move


def _lammps_frame(step, values, names, time=None, units="si", chunks=2) -> bytes:
    """A frame in today's LAMMPS format (revision 2): magic string, byte order, revision, the header, the unit
    style, the time flag (and time), the column names, then the chunks (tools/binary2txt.cpp reads it so)."""
    n, size_one = values.shape
    magic = b"DUMPCUSTOM"
    head = np.array([-len(magic)], "<i8").tobytes() + magic + np.array([1, 2], "<i4").tobytes()
    head += np.array([step, n], "<i8").tobytes() + np.array([0, 1, 1, 1, 1, 2, 2], "<i4").tobytes()
    head += np.asarray([0, 1, 0, 1, 0, 1], "<f8").tobytes() + np.array([size_one, len(units)], "<i4").tobytes() + units.encode()
    head += (b"\x01" + np.array([time], "<f8").tobytes()) if time is not None else b"\x00"
    cols = " ".join(names).encode()
    head += np.array([len(cols)], "<i4").tobytes() + cols + np.array([chunks], "<i4").tobytes()
    return head + _chunks(values, chunks)


def test_todays_lammps_frames_name_their_own_columns(tmp_path):
    """Today's LAMMPS binary dump needs no columns.txt: its frames carry their column names and the time."""
    rng = np.random.default_rng(7)
    ids = rng.permutation(np.arange(1, 31)).astype(float)
    vals = np.column_stack([ids, rng.random((30, 2))])
    path = tmp_path / "dump.5.bin"
    path.write_bytes(_lammps_frame(5, vals, ["id", "x", "f_force_tube[1]"], time=2.5e-6) +
                     _lammps_frame(6, vals[::-1], ["id", "x", "f_force_tube[1]"], units=""))
    a, b = read_dump(path)
    assert (a.timestep, b.timestep) == (5, 6) and a.time_s == 2.5e-6 and b.time_s is None
    order = np.argsort(ids)
    assert a.names == ("id", "x", "f_force_tube[1]") and np.array_equal(a["f_force_tube[1]"], vals[order, 2])
    assert np.array_equal(b["x"], a["x"]) and a.boundary == ("ff", "ff", "ss")
    bad = bytearray(_lammps_frame(5, vals, ["id", "x", "y"]))
    bad[8:18] = b"DUMPATOMS!"
    path.write_bytes(bytes(bad))
    with pytest.raises(DumpError, match="not a little-endian LAMMPS dump custom"):
        read_dump(path)
