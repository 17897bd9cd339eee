"""The streaming driver every filter runs under, and the base classes of filters.

A :class:`Filter` gets frames in batches (``push``) and returns the frames it
can already emit; ``finish`` returns the rest. Its output header
(``out_header``) may be known at once or only after some frames were seen
(``normalise --floor`` looks ahead); the driver writes the header as soon as
it is known. :func:`run` drives a filter from a reader to a binary file;
:func:`filter_file` from any input ``formats.open`` knows (a stream, or a
whole file offered as one) to a stream on stdout or in a file written
atomically. :class:`Windowed` is the base of filters that need a bounded
history and look-ahead around each output frame (``smooth``, ``gapfill``).
"""

from __future__ import annotations

import contextlib
import gc
from typing import IO

import numpy as np

from formats.stream import Header, StreamError, StreamReader, StreamWriter, TruncatedStreamError

DEFAULT_BATCH = 256


class FilterError(StreamError):
    """A stream this filter cannot apply to (``name: message``; the CLI exits 2)."""

    def __init__(self, message: str, name: str = "<stream>"):
        super().__init__(message, name, None)


class Filter:
    """Base class: pass-through. Subclasses override ``push`` (and ``finish``)."""

    #: frames of delay the method itself adds at most (batching comes on top; None: the whole take)
    latency: int = 0
    #: files the filter read besides its input (retarget's --to and --map): no output replaces them
    input_files: tuple[str, ...] = ()

    def __init__(self, header: Header):
        self.in_header = header
        self.out_header: Header | None = header

    def push(self, frames: list[dict]) -> list[dict]:
        return frames

    def finish(self) -> list[dict]:
        return []

    def done(self) -> bool:
        """True when no further input can change the output (``trim --end``): the
        driver then stops reading and ends the stream as ``stopped``."""
        return False


@contextlib.contextmanager
def few_collections(gen0: int = 200_000):
    """Run the cyclic garbage collector less often for a while.

    A batch of parsed frames is tens of thousands of small lists alive at
    once, none in a reference cycle; at Python's default threshold (700) the
    collector walks them over and over (half the time of ``smooth`` in the
    benchmark). Reference counting still frees every frame at once.
    """
    old = gc.get_threshold()
    gc.set_threshold(max(gen0, old[0]), *old[1:])
    try:
        yield
    finally:
        gc.set_threshold(*old)


def run(filt: Filter, reader: StreamReader, fp: IO[bytes], batch: int = DEFAULT_BATCH,
        stop=None) -> int:
    """``stop``: a ``mocapctl.signals.Stop`` (from ``signals.deferred()``): a signal ends
    the output stream between batches with reason ``interrupted``."""
    with few_collections():
        try:
            return _run(filt, reader, fp, batch, stop)
        except StreamError as e:
            if e.name == "<stream>":  # raised where the input's name is not known (frame arrays)
                e.name = reader.name
                e.args = (f"{e.name}{'' if e.line is None else f':{e.line}'}: {e.message}",)
            raise


def _run(filt: Filter, reader: StreamReader, fp: IO[bytes], batch: int, stop=None) -> int:
    """Push every frame of ``reader`` through ``filt`` and write the result to ``fp``.

    Batches are up to ``batch`` frames, fewer when the next frame has not
    arrived yet (``StreamReader.batches`` over a ``LineSource``), so a
    realtime source is passed on frame by frame and a file goes in big
    batches. The output is flushed after every batch so a pipeline keeps
    moving. A
    truncated input is passed on truncated: what the filter still holds is
    written, then the :class:`TruncatedStreamError` propagates with no end
    record written. Returns the number of frames written.
    """
    writer: StreamWriter | None = None

    def emit(frames):
        nonlocal writer
        if writer is None:
            if filt.out_header is None:
                if frames:
                    raise AssertionError("filter emitted frames before its header was known")
                return
            writer = StreamWriter(fp, filt.out_header)
        for f in frames:
            writer.write(f)
        fp.flush()

    from mocapctl.signals import Stop

    stop = stop or Stop()
    reason = None
    try:
        emit([])
        for chunk in stop.pull(reader.batches(max(1, batch))):
            emit(filt.push(chunk))
            if filt.done():
                reason = None if reader.end is not None else "stopped"
                break
            if stop.signum:
                break
        if stop.signum and reason is None:
            reason = "interrupted"
    except TruncatedStreamError:  # the frames before the cut came first; then report it
        if not filt.done():
            emit(filt.finish())
            raise
        reason = "stopped"
    emit(filt.finish())
    if writer is None:  # no frames and the header waited for them: it must be known now
        raise AssertionError("filter gave no header")
    if reason is None and reader.end is not None:  # the input's own end: its counts go on
        writer.end(reader.end_reason, **{k: reader.end[k] for k in PASSED_ON if k in reader.end})
    else:
        writer.end(reason or reader.end_reason)
    return writer.frames_written


#: what an input's end record says that a filter's end record repeats, when the filter ran
#: to the input's end: the frames a realtime capture or a server dropped (the filter did
#: not see them either), and why the input stopped
PASSED_ON = ("dropped", "detail")


def filter_file(input, output, make, force: bool = False, batch: int = DEFAULT_BATCH, stop=None) -> Filter:
    """Read ``input``, ``make(header)`` a filter, write the filtered stream to ``output``.

    ``input`` is a stream (``-`` for stdin, ``.ndjson``, ``.jsonl``) or any file
    ``formats.open`` reads (``walk.bvh``, ``take.c3d``, ``subject.asf?motion=take.amc``),
    whose take is then offered frame by frame. ``output`` is ``-`` (stdout) or a file
    written atomically (``mocapctl.files.output``: ``force`` replaces one that exists;
    never the input). ``stop``: as for :func:`run`; a signal while the input is opened
    (before the header came) raises ``mocapctl.signals.Interrupted`` and nothing is
    written. Returns the filter (its report, for ``gapfill``).
    """
    import formats
    from mocapctl import files
    from mocapctl.signals import Stop

    stop = stop or Stop()
    with formats.open(input) as source:
        with stop.waiting():
            reader = source.reader(live=True)
        filt = make(reader.header)
        with files.output(output, force, inputs=source.paths + list(filt.input_files)) as out:
            run(filt, reader, out, batch, stop)
    return filt


# --------------------------------------------------------------------------- windows

class Windowed(Filter):
    """A filter whose output frame n depends on input frames n-history .. n+lookahead.

    Subclasses set ``history``, ``lookahead`` and ``step`` (output frames per
    window, at least) and implement ``encode`` (frames -> feature rows),
    ``process`` (a window of features -> output rows) and ``decode`` (output
    rows back into the frame dicts). ``process`` is told whether the window
    starts at the take's first frame and ends at its last; everything else
    is a cut made by the windowing, which the method must treat as such.
    Memory holds at most ``history + step + 2 * lookahead + batch`` frames.
    """

    history = 0
    lookahead = 0
    step = 256

    def __init__(self, header: Header):
        super().__init__(header)
        self._frames: list[dict] = []  # frames not yet emitted: indices [o, b)
        self._feat: list[np.ndarray] = []  # feature rows [a, b)
        self._aux: list[np.ndarray] = []
        self._a = 0  # take index of the first kept feature row
        self._o = 0  # take index of the next frame to emit
        self._b = 0  # take index one past the last frame seen

    @property
    def latency(self) -> int:
        return self.step + self.lookahead

    def encode(self, frames: list[dict]) -> tuple[np.ndarray, np.ndarray | None]:
        raise NotImplementedError

    def process(self, feat: np.ndarray, first: bool, last: bool, lo: int, hi: int) -> np.ndarray:
        raise NotImplementedError

    def decode(self, frames: list[dict], rows: np.ndarray, aux: np.ndarray | None) -> list[dict]:
        raise NotImplementedError

    def push(self, frames):
        if not frames:
            return []
        feat, aux = self.encode(frames)
        self._frames.extend(frames)
        self._feat.append(feat)
        if aux is not None:
            self._aux.append(aux)
        self._b += len(frames)
        out = []
        while self._b - self._o >= self.step + self.lookahead:
            out.extend(self._window(last=False))
        return out

    def finish(self):
        if self._b == self._o:
            return []
        return self._window(last=True)

    def _window(self, last: bool) -> list[dict]:
        feat = np.concatenate(self._feat) if len(self._feat) > 1 else self._feat[0]
        aux = None
        if self._aux:
            aux = np.concatenate(self._aux) if len(self._aux) > 1 else self._aux[0]
        lo = self._o - self._a
        end = self._b if last else self._b - self.lookahead
        hi = end - self._a
        rows = self.process(feat, self._a == 0, last, lo, hi)
        n_out = end - self._o
        out = self.decode(self._frames[:n_out], rows, None if aux is None else aux[lo:hi])
        del self._frames[:n_out]
        self._o = end
        keep_from = max(self._a, self._o - self.history) - self._a
        self._feat = [feat[keep_from:]]
        if aux is not None:
            self._aux = [aux[keep_from:]]
        self._a += keep_from
        return out
