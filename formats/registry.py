"""Which module reads and writes which format, and ``open(path)``: one interface for all.

``formats.open(path, format=None, **options)`` is the one way into a file, in
the spirit of imageio v3's ``imopen``. The format is chosen in a fixed order:
the ``format`` argument (a name), a ``format=`` in the path's ``?query``, the
extension, then the first bytes of the file. ``-`` is the frame stream on
stdin (reading) or stdout (writing), and so is a ``.ndjson``/``.jsonl`` file:
"stream" is a format like the others. The rest of a ``?query`` are the
format's options (``subject.asf?motion=take.amc``)::

    f = formats.open("walk.bvh")
    f.properties.holds           # "motion"
    header = f.read_header()     # formats.model.Header: the header only
    motion = f.read()            # formats.model.Motion
    formats.open("walk.aoa").write(take, precision=3)

Every format is one class with one small interface, :class:`formats.reader.Format`
(as imageio v3's ``PluginV3``): ``read()`` the whole take, ``header()``, ``chunks(size)``
(the take as takes of a few frames: in bounded memory for BVH, C3D, TRC, AOA and CSV),
an optional ``first_pass()`` (C3D, TRC and CSV), ``companion_files()`` (ASF/AMC, glTF),
``write`` and a ``Writer`` (a chunk at a time) or None. :class:`File` derives the rest
from it: it asks the format, never what it can do. :class:`FileFormat` (the
``properties``) describes a format: its extensions, what it holds, its options, the
library it needs, whether its writer takes decimals, and where its class is (imported
when first used). A new format is one module (a ``Format`` subclass) and one line of
:data:`FORMATS` (and ``sniff()``, if its first bytes tell it).
"""

from __future__ import annotations

import builtins
import importlib
import os
import sys
from dataclasses import dataclass, field

from formats.errors import FormatError, MissingLibraryError

STREAM = "stream"
READER_CHUNK = 4096  # frames a file's reader() reads at a time
#: files that hold a frame stream (``docs/stream.md``)
STREAM_EXTENSIONS = (".ndjson", ".jsonl")


@dataclass(frozen=True)
class FormatOption:
    """An option a format's reader takes (in a ``?query`` or as a keyword of ``open``)."""

    name: str
    type: type  # str, float
    help: str
    choices: tuple[str, ...] | None = None
    default: object = None  # what the reader uses when the option is not given

    def parse(self, value, where: str):
        if self.type is float and isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                raise FormatError(f"option {self.name!r} expects a number, got {value!r}", where) from None
            if not value > 0 or value == float("inf"):
                raise FormatError(f"option {self.name!r} expects a positive number, got {value!r}", where)
        if self.choices is not None and value not in self.choices:
            raise FormatError(f"option {self.name!r} is one of {', '.join(self.choices)}, got {value!r}", where)
        return value


@dataclass(frozen=True)
class FileFormat:
    """What a format is: the ``properties`` of an opened file; ``reader`` names its
    :class:`formats.reader.Format` (``"module:Class"``), imported when first used."""

    name: str
    extensions: tuple[str, ...]
    reader: str
    holds: str  # "motion" | "markers" | "stream" (either, or both)
    precision: bool = False  # the writer takes a number of decimals
    description: str = ""
    options: tuple[FormatOption, ...] = ()
    library: str | None = None  # a PyPI package the module needs
    extra: str | None = None  # the mocapctl extra that installs it (``pip install 'mocapctl[gltf]'``)

    def load(self, writing: bool = False):
        """The format's :class:`~formats.reader.Format` subclass."""
        module, _, cls = self.reader.partition(":")
        try:
            return getattr(importlib.import_module(module), cls)
        except ImportError as e:
            if self.library and getattr(e, "name", None) == self.library:
                install = f"'mocapctl[{self.extra}]'" if self.extra else self.library
                raise MissingLibraryError(f"{'writing' if writing else 'reading'} {self.name} files needs "
                                          f"the Python package {self.library!r}: pip install {install}") from None
            raise


#: what the readers of files that can be cut short take: ``convert --partial`` sets it
_PARTIAL = FormatOption("partial", str, "yes: a file cut short gives the whole frames it holds (a note "
                                        "says how many of how many)", choices=("no", "yes"), default="no")

_ASF_OPTIONS = (
    FormatOption("motion", str, "the .amc motion to play on the skeleton (relative: to the current "
                                "folder, else the ASF's folder)"),
    FormatOption("units", str, "length unit of the result; 'file' keeps the file's numbers",
                 choices=("in", "mm", "cm", "m", "file"), default="in"),
    FormatOption("rate", float, "frames per second (AMC files do not say)", default=120.0),
)

FORMATS: dict[str, FileFormat] = {
    "bvh": FileFormat("bvh", (".bvh",), "formats.bvh:Bvh", "motion", precision=True,
                      description="Biovision hierarchy: skeleton + joint angles", options=(_PARTIAL,)),
    "aoa": FileFormat("aoa", (".aoa",), "formats.aoa:Aoa", "markers", precision=True,
                      description="Adaptive Optics marker positions", options=(_PARTIAL,)),
    "trc": FileFormat("trc", (".trc",), "formats.trc:Trc", "markers", precision=True,
                      description="OpenSim / Motion Analysis marker table (tab-separated)",
                      options=(FormatOption("zeros", str, "a '0 0 0' triple: a marker not seen (the "
                                                          "placeholder many exporters write) or a "
                                                          "marker at the origin",
                                            choices=("missing", "keep"), default="missing"),)),
    "c3d": FileFormat("c3d", (".c3d",), "formats.c3d:C3d", "markers", library="c3d",
                      description="C3D biomechanics binary (points; analog not read)",
                      options=(_PARTIAL,)),
    "csv": FileFormat("csv", (".csv",), "formats.csv:Csv", "markers", precision=True,
                      description="positions table: time, <name>_x, <name>_y, <name>_z",
                      options=(FormatOption("rate", float, "frames per second (default: from the time column)"),
                               FormatOption("units", str, "the unit of the numbers (CSV does not say)",
                                            choices=("mm", "cm", "m", "in")))),
    "asf": FileFormat("asf", (".asf",), "formats.asf_amc:AsfAmc", "motion", options=_ASF_OPTIONS,
                      description="Acclaim skeleton (CMU); 'subject.asf?motion=take.amc' adds a motion"),
    "amc": FileFormat("amc", (".amc",), "formats.asf_amc:AsfAmc", "motion", options=_ASF_OPTIONS,
                      description="Acclaim motion; its .asf is found beside it or given as "
                                  "'subject.asf?motion=take.amc'"),
    "gltf": FileFormat("gltf", (".gltf",), "formats.gltf:Gltf", "motion", library="pygltflib", extra="gltf",
                       description="glTF 2.0 JSON (buffer embedded): skinned skeleton + animation"),
    "glb": FileFormat("glb", (".glb",), "formats.glb:Glb", "motion", library="pygltflib", extra="gltf",
                      description="binary glTF 2.0: skinned skeleton + animation"),
    STREAM: FileFormat(STREAM, STREAM_EXTENSIONS, "formats.stream:Stream", STREAM,
                       description="the mocapctl frame stream (NDJSON); '-' is stdin/stdout"),
}


def is_std(path) -> bool:
    """``-`` (or None): standard input or output."""
    return path is None or str(path) == "-"


def is_stream_path(path) -> bool:
    """``-`` (stdin/stdout) or a file named as a stream (``.ndjson``, ``.jsonl``)."""
    return is_std(path) or os.path.splitext(str(path))[1].lower() in STREAM_EXTENSIONS


def display_name(path, writing: bool = False) -> str:
    """What messages call ``path``: itself, or ``<stdin>``/``<stdout>`` for ``-``."""
    return ("<stdout>" if writing else "<stdin>") if is_std(path) else os.fspath(path)


def by_name(name: str, where: str | None = None) -> FileFormat:
    try:
        return FORMATS[name.lower()]
    except KeyError:
        raise FormatError(f"unknown format {name!r} (known: {', '.join(sorted(FORMATS))})", where) from None


def by_extension(path) -> FileFormat | None:
    ext = os.path.splitext(str(path))[1].lower()
    for fmt in FORMATS.values():
        if ext in fmt.extensions:
            return fmt
    return None


def sniff(head: bytes) -> FileFormat | None:
    """The format whose files start like ``head`` (the first KB of a file), or None."""
    text = head.lstrip(b"\xef\xbb\xbf").lstrip()
    if head[:4] == b"glTF":
        return FORMATS["glb"]
    if len(head) >= 512 and head[1:2] == b"\x50" and head[0] >= 2:
        return FORMATS["c3d"]
    if text.startswith(b"{"):
        return FORMATS[STREAM]
    upper = text[:64].upper()
    if upper.startswith(b"HIERARCHY"):
        return FORMATS["bvh"]
    if text.startswith(b"PathFileType"):
        return FORMATS["trc"]
    if text.lower().startswith(b"time,"):
        return FORMATS["csv"]
    if b":bonedata" in text or (text.startswith(b"#") and b":root" in text):
        return FORMATS["asf"]
    if upper.startswith(b":FULLY-SPECIFIED") or b"\n:DEGREES" in head.upper():
        return FORMATS["amc"]
    for line in text.split(b"\n")[:10]:
        low = line.lower()
        if b"frames" in low and b"=" in low and b"hz" in low:
            return FORMATS["aoa"]
    return None


def _split_query(path: str) -> tuple[str, dict[str, str]]:
    """``"subject.asf?motion=take.amc"`` -> ``("subject.asf", {"motion": "take.amc"})``;
    a path that names an existing file is taken whole."""
    from urllib.parse import parse_qsl

    if "?" not in path or os.path.exists(path):
        return path, {}
    base, _, query = path.partition("?")
    pairs = parse_qsl(query, keep_blank_values=True)
    if not pairs:
        raise FormatError(f"cannot read the options {query!r} (expected key=value&...)", base)
    options: dict[str, str] = {}
    for key, value in pairs:
        if key in options:
            raise FormatError(f"option {key!r} given twice", base)
        options[key] = value
    return base, options


def open(path, format: str | None = None, writing: bool = False, **options) -> "File":  # noqa: A001
    """The file (or ``-``) at ``path`` as a :class:`File` of its format; see the module doc.

    ``writing``: the file is to be written (it need not exist; its format must
    come from ``format`` or the extension). Raises :class:`FormatError` for a file
    to read that is not there ("no such file", exit 2), an unknown format, an option
    the format does not take, or a format that cannot be read (written) at all.
    """
    text = "-" if is_std(path) else os.fspath(path)
    text, query = _split_query(text)
    where = display_name(text, writing)
    missing = not writing and not is_std(text) and not os.path.exists(text)
    format = format or query.pop("format", None)
    if format:
        fmt = by_name(format, where)
    elif is_stream_path(text):
        fmt = FORMATS[STREAM]
    else:
        fmt = by_extension(text)
        if fmt is None and not writing and os.path.isfile(text):
            with builtins.open(text, "rb") as fp:
                fmt = sniff(fp.read(1024))
        if fmt is None and missing:
            raise FormatError("no such file", where)
        if fmt is None:
            known = ", ".join(e for f in FORMATS.values() for e in f.extensions)
            raise FormatError(f"cannot tell the format from the extension or the contents (known: "
                              f"{known}; '-' is a stream); name it: FILE?format=NAME (convert: --from/--to)", where)
    if is_std(text) and fmt.name != STREAM:
        raise FormatError(f"{fmt.name} files cannot be {'written to stdout' if writing else 'read from stdin'}"
                          "; '-' is a mocapctl stream", where)
    if writing and fmt.load(writing).write is None:
        raise FormatError(f"mocapctl cannot write {fmt.name} files", where)
    options = {**query, **options}
    known = {o.name: o for o in fmt.options}
    for key in options:
        if key not in known:
            valid = ", ".join(known) or "none"
            raise FormatError(f"{fmt.name} files take no option {key!r} (options: {valid})", where)
    parsed = {k: known[k].parse(v, where) for k, v in options.items()}
    if missing:  # bad input (exit 2), as a device's missing file is; after the options' errors
        raise FormatError("no such file", where)
    return File(text, fmt, parsed, writing)



@dataclass
class File:
    """A path (or ``-``) and its format: ``read()``, ``read_header()``, ``chunks()``,
    ``reader()``, ``write()``, ``writer()``, all from the format's one interface
    (:class:`formats.reader.Format`).

    ``properties`` is the :class:`FileFormat`; ``options`` the reader options
    given (``motion=`` for ASF). Use it as a context manager when you take a
    :meth:`reader`: the file it opened is closed on exit.
    """

    path: str
    properties: FileFormat
    options: dict = field(default_factory=dict)
    writing: bool = False
    _open: list = field(default_factory=list, repr=False)
    _format: object = field(default=None, repr=False)  # the format's reader of this file (formats.reader.Format)

    @property
    def name(self) -> str:
        """What messages call the file: its path, or ``<stdin>``/``<stdout>``."""
        return display_name(self.path, self.writing)

    @property
    def source(self) -> str:
        """The header's ``source`` of a take read from here: ``bvh:walk.bvh``,
        ``asf:subject.asf?motion=take.amc`` (the options given), ``stdin``."""
        if is_std(self.path):
            return "stdin"
        query = "&".join(f"{k}={v}" for k, v in self.options.items())
        return f"{self.properties.name}:{self.path}" + (f"?{query}" if query else "")

    @property
    def paths(self) -> list[str]:
        """Every file reading this takes: the path and, for ASF/AMC, the other of the pair, for
        glTF its external buffers (``companion_files``; a glTF's from the take :meth:`read`
        gives, kept: the file is read once): what an output must never replace."""
        return self.companion_paths(read=True)

    def companion_paths(self, read: bool) -> list[str]:
        """:attr:`paths`; ``read`` false: without reading the take (a glTF's JSON alone is
        read, for a file another File reads: ``input_paths``)."""
        if is_std(self.path):
            return []
        return [self.path] + self.format.companion_files(read)

    @property
    def is_stream(self) -> bool:
        return self.properties.name == STREAM

    @property
    def format(self):
        """The format's :class:`~formats.reader.Format` of this file, made once."""
        if self._format is None:
            source = (sys.stdout.buffer if self.writing else sys.stdin.buffer) if is_std(self.path) else self.path
            self._format = self.properties.load(self.writing)(source, name=self.name, **self.options)
        return self._format

    def read(self):
        """The whole take: a :class:`~formats.model.Motion` or :class:`~formats.model.MarkerTake`
        (its ``metadata["source"]`` says where it came from, as a stream header's ``source``),
        read once."""
        take = self.format.whole()
        take.metadata.setdefault("source", self.source)
        return take

    def read_header(self):
        """The take's :class:`~formats.model.Header`, reading as little as the format allows
        (``Format.header``): the header alone (BVH, AOA, a stream: the one :meth:`chunks`
        read, once it started), the first pass (C3D, TRC, CSV: :meth:`scanned`), else the
        whole file (kept, so a ``read()`` after it costs nothing)."""
        header = self.format.header()
        return header if header.source else header.replace(source=self.source)

    def frame_count(self) -> int | None:
        """How many frames the take's header declares (None: it does not say)."""
        return self.read_header().frame_count

    def scanned(self):
        """The first pass of a format that needs one before its chunks (TRC, CSV: the frame
        count, the rate the Time column gives; C3D: the up axis its markers show;
        ``formats._source.Scan``; None for the others), made once."""
        return self.format.scanned()

    def chunks(self, size: int = 4096, first_pass: bool = True):
        """The take as takes of up to ``size`` frames, in order (Motions or MarkerTakes,
        each with the metadata ``read()`` gives, its notes on the first only): a stream as
        its frames arrive, BVH, C3D, TRC, AOA and CSV a block at a time (bounded memory;
        C3D, TRC and CSV after a first pass, :meth:`scanned`), any other file (and a file
        read with ``partial=yes``) read whole and cut.

        ``first_pass=False``: no pass before the chunks (``Format.one_pass``): the file is
        read once, the chunks say what its header declares (rate, up axis, metadata), and
        once the last has come :meth:`learnt` has what the pass finds (``Scan.settle``
        makes a chunk what it would have been): for a reader that can wait for the end."""
        parts = self.format.chunks(size) if first_pass else self.format.one_pass(size)
        for take in parts:
            take.metadata.setdefault("source", self.source)
            yield take

    def scans(self) -> bool:
        """Whether :meth:`chunks` makes a first pass before its chunks (C3D, TRC, CSV read in
        chunks, the pass not made yet): a reader that can wait for the file's end reads it
        once with ``first_pass=False``."""
        return self.format.scans()

    def declared_frames(self) -> int | None:
        """The frame count the file's header declares, read without the first pass
        (:meth:`scans`): TRC's NumFrames, a C3D header's count; None when it declares none (a
        CSV). The pass may find another (:meth:`frame_count` is the rows there are)."""
        return self.format.declared_frames()

    def learnt(self):
        """The first pass (``formats._source.Scan``) if it was made, by :meth:`scanned` or on
        the way by :meth:`chunks` ``first_pass=False`` read to its last chunk; else None."""
        return self.format.learnt()

    def reader(self, live: bool = False):
        """The take as a stream of frames: a :class:`~formats.stream.StreamReader` for a
        stream (``live``: able to tell when the next frame has not arrived yet, for
        ``batches``), else a :class:`~formats.stream.TakeReader` over the file's
        :meth:`chunks` (BVH, C3D, TRC, AOA, CSV: read a block at a time, in bounded memory),
        or over the one take of a file read whole (its ``rest`` then a tuple: nothing more
        to read)."""
        from formats import stream

        if not self.is_stream:
            parts = self.chunks(READER_CHUNK)
            first = next(parts)
            if self.format.kept is not None:  # the chunks cut the take read whole
                parts.close()
                return stream.TakeReader(self.read(), self.name, self.source)
            return stream.TakeReader(first, self.name, self.source, rest=parts,
                                     header=first.header(self.source).replace(frame_count=self.frame_count()))
        fp = sys.stdin.buffer if is_std(self.path) else builtins.open(self.path, "rb")
        if not is_std(self.path):
            self._open.append(fp)
        return stream.StreamReader(stream.LineSource.wrap(fp) if live else fp, self.name)

    def writer(self, like, frames: int | None, precision: int | None = None, target=None, **kwargs):
        """A writer of this format taking the frames a chunk at a time (``write(take)``, then
        ``finish()``): ``like`` (a take, e.g. the first chunk) gives the header, ``frames``
        the count (None: a placeholder, patched when the writer finishes; C3D needs it).
        ``target``: a binary file object, seekable when ``frames`` is None; ``kwargs``: the
        module Writer's own (``size=``: the whole take's figure size, for ``AUTO`` precision)."""
        fmt = self.properties
        if self.format.Writer is None:
            raise FormatError(f"{fmt.name} files are written whole, not a chunk at a time", self.name)
        self.check_precision(precision)
        if precision is not None:
            kwargs["precision"] = precision
        return self.format.Writer(target, like, frames, name=self.name, **kwargs)

    def write(self, take, precision: int | None = None, target=None) -> None:
        """Write ``take`` (a Motion or MarkerTake) in this format to the path (or ``target``,
        a binary file object or another path, e.g. a temporary one); ``precision``:
        decimals, for formats that take them (a FormatError for the others)."""
        if self.format.write is None:
            raise FormatError(f"mocapctl cannot write {self.properties.name} files", self.name)
        self.check_precision(precision)
        kwargs = {} if precision is None else {"precision": precision}
        if target is None:
            target = sys.stdout.buffer if is_std(self.path) else self.path
        try:
            self.format.write(take, target, **kwargs)
        except FormatError as e:  # about a temporary name the caller gave: say the output's
            if not isinstance(target, (str, os.PathLike)) or e.path != os.fspath(target) or target == self.path:
                raise
            raise FormatError(e.message, self.name, e.line, e.offset) from None

    def check_precision(self, precision: int | None) -> None:
        """A FormatError if ``precision`` is given and this format's writer takes none (what
        :meth:`write` checks; asked first, it spares the work of making the take)."""
        fmt = self.properties
        if precision is not None and not fmt.precision:
            why = "a stream is written exactly" if fmt.name == STREAM else f"{fmt.name} files take none"
            raise FormatError(f"--precision is for text files; {why}", self.name)

    def close(self) -> None:
        while self._open:
            self._open.pop().close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def read_hierarchy(path) -> object:
    """The skeleton of any file or stream that has one (``--hierarchy`` everywhere), from its
    header (``File.read_header``: a BVH's or a stream's header alone, an ASF (with its AMC,
    if it names one) read whole); FormatError when there is none."""
    f = open(path)
    skeleton = f.read_header().skeleton
    if skeleton is None:
        raise FormatError(f"a hierarchy must have a skeleton, and this {f.properties.name} "
                          f"{'stream' if f.is_stream else 'file'} has none", f.name)
    return skeleton


def input_paths(path) -> list[str]:
    """Every file reading ``path`` takes (``File.paths``: a glTF's buffers, the other of an
    ASF/AMC pair), for a file an option names (``--hierarchy``): what no output may replace.
    Just ``[path]`` when it cannot be opened (its reader says why when it reads it)."""
    try:
        return open(path).companion_paths(read=False)  # its reader (read_hierarchy) reads it
    except (ValueError, OSError):  # FormatError is a ValueError
        return [os.fspath(path)]
