#!/usr/bin/env python3
"""What the Python side costs per frame on big beds: reading a dump (text against binary), the slice
averages and the contact search, and the peak memory of one streaming analysis pass.

Synthetic frames (a jittered simple-cubic bed of N grains in a circular tube, spacing 0.99 d, so
every grain overlaps its neighbours by about 1% of d, with the default dump columns) are written once
as a %.17g text dump and as a LAMMPS binary dump; each step is timed over --repeats reads of the same
frame (median). The memory of a pass is the peak resident size of a fresh process that streams
--frames binary frames through the slice averager and the contact search, one frame at a time (VmHWM of that process:
its ru_maxrss would inherit the peak of this bench, which holds the frames, over fork and exec).

Usage: .venv/bin/python bench/scale_bench.py [--sizes 100000,1000000] [--frames 3] [--repeats 3]
"""
from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from tubedem.analysis.slices import SliceAverager  # noqa: E402
from tubedem.analysis.stability import contact_overlaps  # noqa: E402
from tubedem.geometry import CircularSection  # noqa: E402
from tubedem.io.dumps import COLUMNS_FILE, read_dump  # noqa: E402
from tubedem.io.atomic import json_text, write_json_atomic  # noqa: E402

COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius", *(f"c_stress[{k}]" for k in range(1, 7)),
           *(f"f_force_tube[{k}]" for k in range(1, 4))]
D = 1e-3


def bed(n: int, seed: int = 1):
    """Centres of a jittered simple-cubic bed of about n grains in a tube of 20 d, and the section."""
    sec = CircularSection(20 * D)
    a = 0.99 * D
    xs = np.arange(-sec.radius_m + D / 2, sec.radius_m - D / 2, a)
    gx, gy = np.meshgrid(xs, xs)
    keep = np.hypot(gx, gy) <= sec.radius_m - D / 2
    layer = np.column_stack([gx[keep], gy[keep]])
    layers = int(np.ceil(n / len(layer)))
    z = D / 2 + a * np.arange(layers)
    pos = np.column_stack([np.tile(layer, (layers, 1)), np.repeat(z, len(layer))])[:n]
    pos += np.random.default_rng(seed).normal(0.0, 0.002 * D, pos.shape)
    return pos, sec, float(z[-1] + D / 2)


def write_frames(n: int, work: Path) -> tuple[Path, Path, CircularSection, float]:
    pos, sec, top = bed(n)
    rng = np.random.default_rng(2)
    data = np.column_stack([np.arange(1, n + 1), np.ones(n), pos, rng.normal(0, 0.01, (n, 3)), np.full(n, D / 2),
                            -rng.random((n, 6)) * 1e-6, rng.normal(0, 1e-3, (n, 3))])
    box = np.array([[-sec.radius_m, sec.radius_m], [-sec.radius_m, sec.radius_m], [0.0, top]])
    text = work / f"dump.{n}.txt"
    with open(text, "w") as fh:
        fh.write(f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n")
        fh.write("".join(f"{float(lo)!r} {float(hi)!r}\n" for lo, hi in box))
        fh.write("ITEM: ATOMS " + " ".join(COLUMNS) + "\n")
        np.savetxt(fh, data, fmt=["%d", "%d"] + ["%.17g"] * (len(COLUMNS) - 2))
    binary = work / f"dump.{n}.bin"
    head = np.array([0, n], "<i8").tobytes() + np.array([0, 1, 1, 1, 1, 1, 1], "<i4").tobytes()
    head += box.astype("<f8").ravel().tobytes() + np.array([len(COLUMNS), 1], "<i4").tobytes()
    binary.write_bytes(head + np.array([data.size], "<i4").tobytes() + data.astype("<f8").tobytes())
    (work / COLUMNS_FILE).write_text(" ".join(COLUMNS) + "\n")
    return text, binary, sec, top


def timed(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


PASS = """
import sys
sys.path.insert(0, {python!r})
import numpy as np
from tubedem.analysis.base import FrameAnalysis, run_analyses
from tubedem.analysis.slices import SliceAverager
from tubedem.analysis.stability import contact_overlaps
from tubedem.geometry import CircularSection
from tubedem.io.dumps import iter_dumps
sec, top = CircularSection({diameter!r}), {top!r}
class Contacts(FrameAnalysis):
    def _prepare(self): self.results.n = 0
    def _single_frame(self, f): self.results.n += len(contact_overlaps(f, sec, top)[0])
sl = SliceAverager(sec, np.linspace(0.0, top, int(top / {d!r}) + 1))
run_analyses(iter_dumps({files!r}), sl, Contacts())
# VmHWM: the peak of this process image; ru_maxrss would carry the parent's peak over fork and exec
print(int(next(l for l in open("/proc/self/status") if l.startswith("VmHWM:")).split()[1]) * 1024)
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="100000,1000000")
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    out = {}
    with tempfile.TemporaryDirectory(prefix="tubedem-scale-") as tmp:
        for n in (int(s) for s in args.sizes.split(",")):
            work = Path(tmp) / str(n)
            work.mkdir()
            text, binary, sec, top = write_frames(n, work)
            t_text, _ = timed(lambda: read_dump(text), args.repeats)
            t_bin, frames = timed(lambda: read_dump(binary), args.repeats)
            f = frames[0]
            edges = np.linspace(0.0, top, int(top / D) + 1)
            t_slices, _ = timed(lambda: SliceAverager(sec, edges).run(f), args.repeats)
            t_contacts, c = timed(lambda: contact_overlaps(f, sec, top), args.repeats)
            files = []
            for k in range(args.frames):
                p = work / f"dump.{k * 1000}.bin"
                raw = bytearray(binary.read_bytes())
                raw[0:8] = np.array([k * 1000], "<i8").tobytes()
                p.write_bytes(bytes(raw))
                files.append(str(p))
            code = PASS.format(python=str(ROOT / "python"), diameter=sec.diameter_m, top=top, d=D, files=files)
            rss = int(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
            out[n] = {"text_read_s": t_text, "binary_read_s": t_bin, "text_mb": text.stat().st_size / 1e6,
                      "binary_mb": binary.stat().st_size / 1e6, "slice_averaging_s": t_slices,
                      "contact_search_s": t_contacts, "contacts": int(len(c[0])),
                      "pass_frames": args.frames, "pass_peak_rss_mb": rss / 1e6}
            print(json_text({n: out[n]}), file=sys.stderr)
            text.unlink()
    write_json_atomic(ROOT / "bench" / "scale.json",
                      {"self_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3, "sizes": out}, indent=1)
    print(json_text(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
