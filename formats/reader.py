"""The one interface of a file format: a :class:`Format` is what ``formats.File`` asks of one.

In the spirit of imageio v3's ``PluginV3``: each format module defines one
subclass, and ``formats.registry`` names it in one line of ``FORMATS``. An
instance reads (or writes) one file: ``Format(source, name=None, **options)``,
``source`` a path or a binary file object, ``name`` what messages call it,
``options`` the reader options the registry checked. What a format defines:

* ``read()``: the whole take (a ``Motion`` or ``MarkerTake``); every format has it;
* ``read_header()``: the take's :class:`~formats.model.Header`, reading as little as the
  format can (default: the whole take's, read once, :meth:`Format.whole`); what ``File``
  asks is :meth:`Format.header`, that header made once, or the one a read of the chunks
  parsed on its way (a format's ``chunks`` keeps it, :meth:`Format._heard`: BVH, AOA, a
  stream), so a header is never read twice;
* ``chunks(size)``: the take as takes of up to ``size`` frames, in order, each with the
  metadata ``read`` gives (its notes on the first only); in bounded memory where the
  format can (default: read whole and cut, :func:`cut`);
* ``first_pass()``: what the chunks need learnt from every frame before the first one
  (a :class:`formats._source.Scan`: the frame count, the rate a Time column shows, the
  up axis a C3D's markers vote for), or None (the default); :meth:`Format.scanned`
  makes it once;
* ``one_pass(size)``: the chunks in one read, the first pass made on the way (its findings
  settled on each chunk, ``Scan.settle``, and kept once the last has come); default
  :meth:`chunks`; ``scans()`` whether :meth:`chunks` would make a pass first;
  ``declared_frames()`` the frame count the file's header declares, read without that pass
  (TRC's NumFrames, a C3D's header; None: it declares none, as a CSV), for a reader that
  must size something before its one pass (render's survey);
* ``companion_files(read=True)``: the other files reading takes (an ASF's AMC, a glTF's
  buffers; ``read``: the take may be read, and kept, to learn them); default none;
* ``write(take, target, precision=None)``: the take written whole (None: the format is
  not written); ``Writer``: the class that writes it a chunk at a time
  (``Writer(fp, like, frames, name=..., **kwargs)``, ``write(chunk)``, ``finish()``), or
  None.

A file read ``partial=yes`` (a file cut short gives the frames it holds) is read whole:
what a cut file holds is known only at its end (:attr:`Format.partial`).
"""

from __future__ import annotations

from dataclasses import replace

from formats._source import source_name


class Format:
    """A file format's reader (and writer), for one file; see the module doc."""

    #: writes the take a chunk at a time (``formats._source.ChunkWriter``), or None
    Writer = None
    #: ``write(take, target, precision=None)``, a method of the formats that write; None
    #: for those mocapctl reads only
    write = None

    def __init__(self, source, name: str | None = None, **options):
        self.source = source
        self.name = source_name(source, name)
        self.options = options
        self._whole = None
        self._scan = None
        self._header = None  # header(), once made, or the one a chunked read parsed on its way

    @property
    def partial(self) -> bool:
        """Read with ``partial=yes``: a file cut short gives the whole frames it holds (so it
        is read whole: its header and chunks are the whole take's)."""
        return self.options.get("partial", "no") == "yes"

    def read(self):
        """The whole take."""
        raise NotImplementedError

    def header(self):
        """The take's Header: the one a read of the chunks parsed on its way, else
        :meth:`read_header`'s, made once."""
        if self._header is None:
            self._header = self.read_header()
        return self._header

    def read_header(self):
        """The take's Header, reading as little as the format can; the whole take's by default."""
        return self.whole().header()

    def _heard(self, header) -> None:
        """Keep ``header``, the one a chunked read parsed: :meth:`header` gives it, unread again."""
        self._header = header

    def chunks(self, size: int):
        """The take as takes of up to ``size`` frames, in order; the whole take cut by default."""
        return cut(self.whole(), size)

    def first_pass(self):
        """What a pass over every frame learns before the first chunk; None: no such pass."""
        return None

    def one_pass(self, size: int):
        """:meth:`chunks` in one read: a format with a first pass makes it on the way and keeps
        it (:meth:`learnt`) once the last chunk has come; the others' chunks as they are."""
        return self.chunks(size)

    def scans(self) -> bool:
        """Whether :meth:`chunks` makes a first pass (not made yet) before its first chunk."""
        return False

    def declared_frames(self) -> int | None:
        """The frame count the header of a format with a first pass declares, read without
        that pass (the header only); None: it declares none, or the format has no such pass
        (the default: its :meth:`header` is read without one)."""
        return None

    def learnt(self):
        """The first pass, if it was made (by :meth:`scanned` or :meth:`one_pass`); else None."""
        return self._scan

    def _keeping(self, parts):
        """The chunks of ``parts``, a generator that returns the first pass it made on the way
        (``read_once``), kept (:meth:`learnt`) once it has."""
        self._scan = yield from parts

    def companion_files(self, read: bool = True) -> list[str]:
        """The files besides this one that reading it takes (``read``: the take may be read,
        and kept, to learn them; False: read as little as can be, for a file another
        reader reads)."""
        return []

    @property
    def kept(self):
        """The take, if it was read whole (:meth:`whole`); else None."""
        return self._whole

    def whole(self):
        """:meth:`read`, once: the take read whole is kept."""
        if self._whole is None:
            self._whole = self.read()
        return self._whole

    def scanned(self):
        """:meth:`first_pass`, once."""
        if self._scan is None:
            self._scan = self.first_pass()
        return self._scan



class ScannedFormat(Format):
    """A format whose chunks need a first pass over every row before the first one (TRC, CSV:
    the frame count, the rate the time column shows), made by its module's functions:
    ``scan(source, name, **options)`` (the pass, a :class:`formats._source.Scan`),
    ``read_chunks(source, size, name, scanned=, **options)`` (the chunks after it) and
    ``read_once(source, size, name, **options)`` (the chunks with the pass made on the way),
    which a subclass names as static methods ``scan``, ``read_chunks`` and ``read_once``."""

    def first_pass(self):
        return self.scan(self.source, self.name, **self.options)

    def read_header(self):
        """The file's Header: its rate and frame count are those the rows say (the first pass)."""
        return self.scanned().header()

    def chunks(self, size: int):
        return self.read_chunks(self.source, size, self.name, scanned=self.scanned(), **self.options)

    def one_pass(self, size: int):
        """The chunks in one read, the first pass made on the way (``read_once``)."""
        if not self.scans():
            return self.chunks(size)
        return self._keeping(self.read_once(self.source, size, self.name, **self.options))

    def scans(self) -> bool:
        return self._scan is None


def cut(take, size: int):
    """``take`` as takes of up to ``size`` frames, in order (one without frames when it has
    none), each with its metadata; its notes on the first only."""
    from formats.model import Motion

    later = {k: v for k, v in take.metadata.items() if k != "notes"}  # notes: the first chunk's
    for lo in range(0, max(take.frame_count, 1), size):
        meta = take.metadata if lo == 0 else dict(later)
        if isinstance(take, Motion):
            yield replace(take, channels=take.channels[lo:lo + size], metadata=meta,
                          positions=None if take.positions is None else take.positions[lo:lo + size])
        else:
            yield replace(take, positions=take.positions[lo:lo + size], metadata=meta,
                          times=None if take.times is None else take.times[lo:lo + size])
