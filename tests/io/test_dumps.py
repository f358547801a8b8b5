"""Tests of tubedem.io.dumps on synthetic LIGGGHTS custom dumps written into tmp_path."""
from __future__ import annotations

import gzip

import numpy as np
import pytest

from tubedem.io.dumps import DumpError, Frame, iter_dumps, read_dump

COLUMNS = ("id type x y z vx vy vz radius c_stress[1] c_stress[2] c_stress[3] c_stress[4] "
           "c_stress[5] c_stress[6] f_force_tube[1] f_force_tube[2] f_force_tube[3]").split()
BOX = np.array([[-0.025, 0.025], [-0.025, 0.025], [0.0005, 0.1015]])


def frame_text(step, data, box=BOX, columns=COLUMNS, time_s=None):
    lines = []
    if time_s is not None:
        lines += ["ITEM: TIME", repr(time_s)]
    lines += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", str(len(data)),
              "ITEM: BOX BOUNDS ff ff ff"]
    lines += [f"{float(lo)!r} {float(hi)!r}" for lo, hi in box]
    lines.append("ITEM: ATOMS " + " ".join(columns))
    for row in data:
        lines.append(" ".join(str(int(v)) if k < 2 else repr(float(v)) for k, v in enumerate(row)))
    return "\n".join(lines) + "\n"


def random_atoms(n, seed):
    rng = np.random.default_rng(seed)
    data = rng.normal(size=(n, len(COLUMNS)))
    data[:, 0] = rng.permutation(n) + 1  # ids shuffled, as with several MPI ranks
    data[:, 1] = 1
    data[:, 4] = rng.uniform(0.001, 0.1, n)
    data[:, 8] = rng.uniform(4e-4, 6e-4, n)
    return data


@pytest.fixture
def dump_dir(tmp_path):
    d = tmp_path / "dumps"
    d.mkdir()
    atoms = {}
    for step in (0, 500, 1000, 10000):
        atoms[step] = random_atoms(7, seed=step)
        (d / f"dump.{step}.txt").write_text(frame_text(step, atoms[step]))
    return d, atoms


def test_read_single_frame_values_sorted_by_id_in_float64(dump_dir):
    d, atoms = dump_dir
    (frame,) = read_dump(d / "dump.500.txt")
    assert isinstance(frame, Frame)
    assert frame.timestep == 500 and frame.time_s is None
    assert frame.n_atoms == 7
    assert frame.box.dtype == np.float64 and frame.box.shape == (3, 2)
    np.testing.assert_array_equal(frame.box, BOX)  # origin not shifted (z starts at 0.0005)
    assert frame.boundary == ("ff", "ff", "ff")
    assert list(frame.columns) == COLUMNS
    expected = atoms[500][np.argsort(atoms[500][:, 0])]
    np.testing.assert_array_equal(frame["id"], np.arange(1, 8))
    for k, name in enumerate(COLUMNS):
        assert frame[name].dtype == np.float64
        np.testing.assert_array_equal(frame[name], expected[:, k])  # bit-exact: no float32 round trip
    assert "c_stress[3]" in frame and "c_stress[7]" not in frame
    with pytest.raises(KeyError, match="c_stress\\[7\\]"):
        frame["c_stress[7]"]
    assert not frame.has_nonfinite()


def test_multi_frame_file_and_iter_dumps_order(dump_dir, tmp_path):
    d, atoms = dump_dir
    # One multi-frame file whose frames interleave with the single-frame files.
    multi = d / "dump.multi.txt"
    multi.write_text(frame_text(750, random_atoms(3, 1)) + frame_text(250, random_atoms(4, 2)))
    frames = read_dump(multi)
    assert [f.timestep for f in frames] == [750, 250]
    assert [f.n_atoms for f in frames] == [3, 4]
    assert frames[1].line_no == 9 + 3 + 1  # second frame's ITEM: TIMESTEP follows 9 header + 3 atom lines

    # Frames out of order inside a file: the lazy merge refuses, the eager one sorts.
    with pytest.raises(DumpError, match="lazy=False"):
        list(iter_dumps(str(d / "dump.*.txt")))
    steps = [f.timestep for f in iter_dumps(str(d / "dump.*.txt"), lazy=False)]
    assert steps == [0, 250, 500, 750, 1000, 10000]

    # In-order multi-frame file (as LAMMPS writes it); lexical order of the names
    # (0, 1000, 10000, 500, multi) differs from timestep order.
    multi.write_text(frame_text(250, random_atoms(4, 2)) + frame_text(750, random_atoms(3, 1)))
    frames = list(iter_dumps(str(d / "dump.*.txt")))
    assert [f.timestep for f in frames] == [0, 250, 500, 750, 1000, 10000]
    assert [f.n_atoms for f in frames] == [7, 4, 7, 3, 7, 7]
    steps = [f.timestep for f in iter_dumps([d / "dump.10000.txt", d / "dump.0.txt"])]
    assert steps == [0, 10000]
    with pytest.raises(FileNotFoundError):
        list(iter_dumps(str(tmp_path / "nothing.*.txt")))


def test_time_item_triclinic_box_and_gzip(tmp_path):
    data = random_atoms(2, 3)
    text = frame_text(42, data, time_s=4.2e-5).replace(
        "ITEM: BOX BOUNDS ff ff ff\n-0.025 0.025\n-0.025 0.025\n0.0005 0.1015",
        "ITEM: BOX BOUNDS xy xz yz pp pp ff\n-0.025 0.025 0.001\n-0.025 0.025 0.0\n0.0005 0.1015 -0.002",
    )
    path = tmp_path / "dump.42.txt.gz"
    with gzip.open(path, "wt") as fh:
        fh.write(text)
    (frame,) = read_dump(path)
    assert frame.timestep == 42 and frame.time_s == 4.2e-5
    np.testing.assert_array_equal(frame.box, BOX)
    np.testing.assert_array_equal(frame.tilt, [0.001, 0.0, -0.002])
    assert frame.boundary == ("pp", "pp", "ff")


def test_empty_frame(tmp_path):
    path = tmp_path / "dump.0.txt"
    path.write_text(frame_text(0, np.empty((0, len(COLUMNS)))))
    (frame,) = read_dump(path)
    assert frame.n_atoms == 0 and frame["z"].shape == (0,)


def test_nan_is_read_and_reported(tmp_path):
    data = random_atoms(3, 4)
    text = frame_text(10, data)
    lines = text.splitlines()
    tokens = lines[-2].split()
    tokens[COLUMNS.index("c_stress[3]")] = "-nan"
    tokens[COLUMNS.index("vz")] = "inf"
    lines[-2] = " ".join(tokens)
    path = tmp_path / "dump.10.txt"
    path.write_text("\n".join(lines) + "\n")
    (frame,) = read_dump(path)
    assert frame.has_nonfinite()
    assert frame.nonfinite_columns() == ["vz", "c_stress[3]"]
    assert np.isnan(frame["c_stress[3]"]).sum() == 1 and np.isinf(frame["vz"]).sum() == 1


def _malformed(tmp_path, edit):
    lines = (frame_text(0, random_atoms(5, 5)) + frame_text(100, random_atoms(5, 6))).splitlines()
    lines = edit(lines)
    path = tmp_path / "bad.txt"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("edit, line_no, words", [
    # line numbers are 1-based; each frame is 9 header lines + 5 atom rows.
    (lambda L: L[:2] + L[4:], 3, "NUMBER OF ATOMS"),                    # header pair deleted
    (lambda L: L[:1] + ["10.5"] + L[2:], 2, "timestep"),
    (lambda L: L[:11] + [" ".join(L[11].split()[:-1])] + L[12:], 12, "expected 18 columns, got 17"),
    (lambda L: L[:24] + [L[24] + " 1.0"] + L[25:], 25, "expected 18 columns, got 19"),
    (lambda L: L[:26] + [L[26].replace(" ", " abc ", 1)] + L[27:], 27, "expected 18 columns"),
    (lambda L: L[:20] + [L[20] + " 1.0"] + L[21:], 21, "expected 2 box bound numbers"),
    (lambda L: L[:25] + [L[25].replace("1 ", "x ", 1)] + L[26:], 26, "cannot parse"),
    (lambda L: L[:14] + ["garbage line"] + L[14:], 15, "ITEM: TIMESTEP"),
    (lambda L: L[:-2], 26, "file ends after 3 of 5 atom rows"),
    (lambda L: L[:5] + L[6:], 8, "box bound"),
    (lambda L: L[:8] + ["ITEM: ATOMS"] + L[9:], 9, "column names"),
])
def test_malformed_dump_raises_with_line_number(tmp_path, edit, line_no, words):
    path = _malformed(tmp_path, edit)
    with pytest.raises(DumpError) as info:
        read_dump(path)
    msg = str(info.value)
    assert isinstance(info.value, ValueError)
    assert "\n" not in msg
    assert msg.startswith(f"{path}, line {line_no}:"), msg
    assert words in msg
    assert info.value.line_no == line_no


def test_empty_file_is_an_error(tmp_path):
    path = tmp_path / "empty.txt"
    path.write_text("")
    with pytest.raises(DumpError, match="no 'ITEM: TIMESTEP'"):
        read_dump(path)
    with pytest.raises(DumpError):
        list(iter_dumps(path))
