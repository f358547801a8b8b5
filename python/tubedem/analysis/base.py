"""The frame-analysis base of every tubedem analysis, in the shape of MDAnalysis' ``AnalysisBase``.

A :class:`FrameAnalysis` is fed one frame at a time: ``_prepare()``, ``_single_frame(frame)`` for
each frame, ``_conclude()``, with the outcome in a :class:`Results`. A frame is whatever the
analysis reads per snapshot: a :class:`~tubedem.io.dumps.Frame` of the dumps for the per-slice
averages and the stability instruments, one frame's slice profile for the wave tracker.
:func:`run_analyses` feeds every frame of one stream to several analyses, so the dumps of a run
are read once and only one frame is held in memory at a time.
"""
from __future__ import annotations

import os
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor

from tubedem.io.dumps import Frame, iter_dumps

__all__ = ["FrameAnalysis", "Results", "run_analyses"]


class Results(dict):
    """dict with attribute access, as MDAnalysis' ``Results``."""

    def __getattr__(self, key):
        try:
            return self[key]
        except KeyError:
            raise AttributeError(key) from None

    def __setattr__(self, key, value):
        self[key] = value

    def __delattr__(self, key):
        try:
            del self[key]
        except KeyError:
            raise AttributeError(key) from None

    def __dir__(self):
        return list(super().__dir__()) + [str(k) for k in self]


class FrameAnalysis:
    """Base class of per-frame analyses.

    Subclasses implement ``_single_frame(frame)`` and usually ``_prepare()`` and ``_conclude()``;
    each run starts with fresh ``results`` (a ``results_class``) and ``n_frames`` = 0, so runs do
    not add up. ``n_frames`` counts the frames fed.
    """

    results_class = Results

    def __init__(self):
        self.results = self.results_class()
        self.n_frames = 0

    def run(self, frames: Iterable | Frame | str | os.PathLike):
        """Analyse ``frames``: an iterable of frames, one frame, or a dump path/glob (read with iter_dumps)."""
        run_analyses(frames, self)
        return self

    def _begin(self):
        self.results = self.results_class()
        self.n_frames = 0
        self._prepare()

    def _feed(self, frame):
        self._single_frame(frame)
        self.n_frames += 1

    def _prepare(self):
        pass

    def _single_frame(self, frame):
        raise NotImplementedError

    def _conclude(self):
        pass


def run_analyses(frames: Iterable | Frame | str | os.PathLike, *analyses: FrameAnalysis,
                 threads: int | None = None, prefetch: bool = False) -> tuple[FrameAnalysis, ...]:
    """One pass over ``frames`` feeding each frame to every analysis; returns the analyses.

    ``frames`` is an iterable (a generator such as :func:`~tubedem.io.dumps.iter_dumps` is consumed
    once, a frame at a time), one :class:`~tubedem.io.dumps.Frame`, or a dump path or glob.
    With several analyses, each frame is fed to them side by side on ``threads`` threads (default:
    the cores this process may use): the heavy work (cKDTree searches, numpy reductions) releases
    the GIL, and every analysis still sees the frames in order, so the results are those of the
    serial pass. Analyses only read the frame. A frame is released before the next is read (one
    frame in memory), unless ``prefetch``: then the next frame is read while this one is analysed,
    two frames in memory, for frames small enough that two cost little (the caller decides).
    """
    if isinstance(frames, Frame):
        frames = [frames]
    elif isinstance(frames, (str, os.PathLike)):
        frames = iter_dumps(frames)
    for a in analyses:
        a._begin()
    workers = min(len(analyses), threads if threads is not None else _usable_cores())
    if workers > 1 or prefetch:
        it = iter(frames)
        with ThreadPoolExecutor(workers + int(prefetch), thread_name_prefix="tubedem-analysis") as pool:
            ahead = pool.submit(next, it, _END) if prefetch else None
            while (frame := ahead.result() if prefetch else next(it, _END)) is not _END:
                if prefetch:
                    ahead = pool.submit(next, it, _END)
                for job in [pool.submit(a._feed, frame) for a in analyses]:
                    job.result()          # in order; the first failure is raised here
                del frame
    else:
        for frame in frames:
            for a in analyses:
                a._feed(frame)
            del frame                   # released before the next frame is read: one frame in memory
    for a in analyses:
        a._conclude()
    return analyses


_END = object()


def _usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:          # not on Linux
        return os.cpu_count() or 1
