"""C3D: the binary biomechanics format (header, parameter section, point + analog data).

The header and the parameter section are parsed by the ``c3d`` library (pure
Python, MIT; why this one and not ezc3d: docs/formats.md#c3d). The data
section is then decoded here in bulk with numpy: one ``frombuffer`` over all
frames instead of the library's frame-by-frame loop.

What ``read`` returns (a :class:`formats.model.MarkerTake`):

* ``names``: ``POINT:LABELS`` (+ ``LABELS2``…), stripped; ``frame_rate``: ``POINT:RATE``;
* ``units``: ``POINT:UNITS`` (one string, or one per point that all agree) as
  ``"mm"``/``"cm"``/``"m"``/``"in"`` (None if absent or unknown, the raw text then in
  ``metadata["units_declared"]``);
* where the header's words disagree with the parameters (the frame count, the point count,
  the analog samples per frame), the parameters' word, as ezc3d takes it, and a note in
  ``metadata["notes"]``; a file of rotations and no points is refused;
* ``positions``: NaN where the point's residual word is negative (not seen) or a
  coordinate is not finite; integer files are multiplied by ``POINT:SCALE``;
* ``metadata``: ``first_frame`` (the file's first frame number, e.g. 1166),
  ``processor`` (INTEL/DEC/MIPS), ``analog_channels`` / ``analog_rate`` and a
  note that analog data is not read.

Errors: FormatError ``file@offset: ...`` with the byte offset where reading
stopped (the library's position for header/parameter problems).
"""

from __future__ import annotations

import io
import struct
import warnings

import numpy as np

from formats._source import ChunkWriter, marker_table, open_target, writable_rate, read_bytes, source_name
from formats._source import target_name as _target_name
from formats.errors import FormatError, MissingLibraryError, TruncatedFileError
from formats.model import MarkerTake
from formats.reader import Format
from formats.units import normalise

# What the c3d library raises on malformed headers and parameter sections.
_LIBRARY_ERRORS = (ValueError, KeyError, IndexError, TypeError, AttributeError, AssertionError,
                   struct.error, UnicodeDecodeError, OverflowError, ZeroDivisionError,
                   UnboundLocalError)


_PROCESSORS = (84, 85, 86)


#: frames a file without points or analog channels may declare (nothing checks the count
#: against the file's size then): over 2 hours at 120 Hz
MAX_EMPTY_FRAMES = 1_000_000


def _library():
    try:
        import c3d  # the PyPI "c3d" package, not this module
    except ImportError:
        raise MissingLibraryError("C3D files need the Python package 'c3d': pip install c3d") from None
    return c3d


_READERS: dict = {}


def _reader_class(lib):
    """The library's Reader without its header-against-parameters asserts: where the two
    disagree, :func:`_describe` takes the parameters' word with a note (as ezc3d does)."""
    if lib not in _READERS:
        class Reader(lib.Reader):
            def _check_metadata(self):
                pass

        _READERS[lib] = Reader
    return _READERS[lib]


def read(source, name: str | None = None, partial: str = "no") -> MarkerTake:
    """Read a C3D file (path or binary file object) into a MarkerTake; FormatError on bad input.

    ``partial="yes"``: a file cut short (fewer frames than its header promises) gives the
    whole frames it holds, with a note in ``metadata["notes"]`` ("29 of 1149 frames"),
    instead of the error."""
    path = source_name(source, name)
    data = read_bytes(source)
    info = _info(data, io.BytesIO(data), path)
    return _decode_points(data, info, path, partial=partial == "yes")


def scan(source, name: str | None = None):
    """A first pass over a C3D file (a path) for :func:`read_chunks`, a block at a time
    (bounded memory): the layout checked as ``read`` checks it and, where ``POINT:Y_SCREEN``
    names an axis, the markers' side of the floor counted over every frame (the up axis
    ``read`` finds from all of them). A :class:`formats._source.Scan`; ``File.scanned()``
    makes it once per file."""
    with open(source, "rb") as fp:
        info, (start, total, frame_bytes) = _opened(fp, source_name(source, name))
        votes = np.zeros(2, dtype=np.int64)  # no axis: no votes, and none needed
        if _screen_axis(info["y_screen"]) is not None:
            for take in _blocks(fp, info, source_name(source, name), start, total, frame_bytes, 4096, votes):
                votes += _up_votes(info["y_screen"], take.positions)
    return _scanned(info, source_name(source, name), start, total, frame_bytes, votes)


def declared_frames(source, name: str | None = None) -> int:
    """The frame count of the C3D file ``source`` (a path) its header and parameters give
    (the layout checked), its frames not read: what a reader sizes its one pass with."""
    with open(source, "rb") as fp:
        return _opened(fp, source_name(source, name))[1][1]


def _opened(fp, path: str) -> tuple:
    """``(info, (start, frames, frame_bytes))`` of the C3D file ``fp``: its header and
    parameters (the first block, then what the library reads), the layout checked."""
    info = _info(fp.read(512), fp, path, whole=False)
    start, total, frame_bytes, _ = _layout(info, path, fp.seek(0, 2), partial=False)
    return info, (start, total, frame_bytes)


def _scanned(info: dict, path: str, start: int, total: int, frame_bytes: int, votes):
    from formats._source import Scan

    like = _decode_points(b"", {**info, "frames": 0}, path, start=0, votes=votes)
    return Scan(total, like, info=info, layout=(start, frame_bytes), votes=votes)


def read_chunks(source, size: int = 4096, name: str | None = None, scanned=None):
    """The take of a C3D file (a path) as MarkerTakes of up to ``size`` frames, in order,
    read a block at a time (bounded memory), after :func:`scan`'s pass (``scanned``: one
    made already). Together they are the take ``read`` gives, each with its metadata (the
    up axis voted over the whole file; its notes on the first chunk only)."""
    path = source_name(source, name)
    scanned = scanned if scanned is not None else scan(source, name)
    info, votes = scanned.extra["info"], scanned.extra["votes"]
    start, frame_bytes = scanned.extra["layout"]
    with open(source, "rb") as fp:
        for i, take in enumerate(_blocks(fp, info, path, start, scanned.frames, frame_bytes, size, votes)):
            if i:
                take.metadata.pop("notes", None)
            yield take


def read_once(source, size: int = 4096, name: str | None = None):
    """:func:`read_chunks` and :func:`scan` in one read of the file: the chunks, whose up
    axis is the one ``POINT:Y_SCREEN`` declares (no vote yet, no note), then :func:`scan`'s
    :class:`formats._source.Scan` as the generator's return value (the up axis the markers
    of every frame vote for, the note when it overrules the file: ``Scan.settle``)."""
    path = source_name(source, name)
    with open(source, "rb") as fp:
        info, (start, total, frame_bytes) = _opened(fp, path)
        votes = np.zeros(2, dtype=np.int64)
        for take in _blocks(fp, info, path, start, total, frame_bytes, size, np.zeros(2, dtype=np.int64)):
            votes += _up_votes(info["y_screen"], take.positions)
            yield take
    return _scanned(info, path, start, total, frame_bytes, votes)


def _blocks(fp, info: dict, path: str, start: int, total: int, frame_bytes: int, size: int, votes):
    """The MarkerTakes of ``total`` frames from byte ``start`` of ``fp``, ``size`` at a time
    (one without frames when there are none), the up axis from ``votes``."""
    for lo in range(0, max(total, 1), size):
        n = min(size, total - lo)
        fp.seek(start + lo * frame_bytes)
        yield _decode_points(fp.read(n * frame_bytes), {**info, "frames": n}, path, start=0, votes=votes)


def _info(data: bytes, fp, path: str, whole: bool = True) -> dict:
    """The numbers to decode the data with, from the header and parameters (``data``: the
    file's first bytes at least; ``fp``: the file, read by the library from its start)."""
    if len(data) < 512:
        raise FormatError(f"only {len(data)} bytes: a C3D file starts with a 512-byte header",
                          path, offset=len(data))
    if data[1] != 0x50:
        raise FormatError(f"byte 1 is {data[1]:#04x}, not 0x50: not a C3D file", path, offset=1)
    block = data[0]
    proc_at = (block - 1) * 512 + 3
    if block < 2 or proc_at >= (len(data) if whole else max(len(data), fp.seek(0, 2))):
        raise FormatError(f"byte 0 points the parameter section to block {block}, "
                          "outside the file", path, offset=0)
    if proc_at >= len(data):
        fp.seek(proc_at)
        proc = fp.read(1)[0]
    else:
        proc = data[proc_at]
    if proc not in _PROCESSORS:
        raise FormatError(f"processor type {proc} is none of 84 (Intel), 85 (DEC), "
                          "86 (MIPS)", path, offset=proc_at)
    lib = _library()
    fp.seek(0)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        try:
            reader = _reader_class(lib)(fp)
            info = _describe(reader)
        except _LIBRARY_ERRORS as err:
            detail = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise FormatError(f"bad header or parameter section ({detail})", path,
                              offset=fp.tell()) from None
    rotations = info.pop("rotations")
    if not info["point_used"] and rotations:
        raise FormatError(f"no points (POINT:USED 0), only rotations (ROTATION:USED {rotations}): "
                          "mocapctl reads a C3D file's points", path, offset=512)
    return info


def _frame_bytes(info: dict) -> int:
    word = 4 if info["is_float"] else 2
    return 4 * info["point_used"] * word + info["analog_used"] * info["analog_per_frame"] * word


def _layout(info: dict, path: str, length: int, partial: bool) -> tuple:
    """``(start, frames, frame_bytes, notes)`` of the data section in a file of ``length``
    bytes: the header's frame count, checked against the bytes there are (``partial``: the
    whole frames the file holds, with a note)."""
    frames = info["frames"]
    if info["rate"] <= 0 or not np.isfinite(info["rate"]):
        raise FormatError(f"POINT:RATE is {info['rate']}, not a positive rate", path, offset=512)
    if frames < 0:
        raise FormatError(f"last frame comes before the first ({info['first_frame']})", path,
                          offset=512)
    frame_bytes = _frame_bytes(info)
    start = info["data_start"]
    if start < 512:
        raise FormatError("the data section starts inside the header", path, offset=16)
    if frame_bytes == 0 and frames > MAX_EMPTY_FRAMES:
        # no points and no analog samples: nothing in the file holds the frames, so the count
        # is only a claim (a 3 KB file said 4,294,967,295: ~100 hours of empty frames)
        raise FormatError(f"the header claims {frames} frames, but with no points and no analog "
                          f"channels the file holds none of them (at most {MAX_EMPTY_FRAMES} "
                          "such frames are taken)", path, offset=512)
    need = start + frames * frame_bytes
    notes = []
    if frames and need > length:
        held = max(0, length - start) // max(frame_bytes, 1)
        if not partial:
            raise TruncatedFileError(f"{frames} frames of {frame_bytes} bytes from byte {start} need "
                                     f"{need} bytes, the file has {length}", path, offset=length,
                                     held=held, promised=frames)
        promised, frames = frames, held
        notes.append(f"{path}: the file holds {frames} of the {promised} frames its header "
                     f"promises (read with --partial)")
    return start, frames, frame_bytes, notes


def _describe(reader) -> dict:
    """The numbers needed to decode the data section, from the library's reader: the
    parameters' word where the header's disagrees (as ezc3d takes it), a note in
    ``info["notes"]`` for each such word."""
    notes: list[str] = []
    header = reader.header
    scale = float(reader.point_scale)
    point_used = int(reader.point_used)
    analog_used = int(reader.analog_used)
    point_rate = float(reader.point_rate)
    if point_rate == 0 and point_used and float(header.frame_rate) > 0:  # ezc3d's rule too
        point_rate = float(header.frame_rate)
        notes.append(f"POINT:RATE is 0: taking the header's {point_rate:g} Hz")
    first, frames = _frame_range(reader, notes)
    analog_per_frame = _analog_per_frame(reader, point_rate, analog_used, notes)
    if int(header.point_count) != point_used:
        notes.append(f"the header says {int(header.point_count)} points, POINT:USED {point_used}: "
                     "taking POINT:USED")
    labels = []
    for key in ["POINT:LABELS"] + [f"POINT:LABELS{i}" for i in range(2, 100)]:
        param = reader.get(key)
        if param is None:
            if key != "POINT:LABELS":
                break
            continue
        labels.extend(s.strip() for s in np.ravel(param.string_array))
    screen = {}
    for key in ("X_SCREEN", "Y_SCREEN"):
        param = reader.get(f"POINT:{key}")
        try:
            screen[key] = param.string_value.strip() if param is not None else ""
        except _LIBRARY_ERRORS:
            screen[key] = ""
    rotations = reader.get("ROTATION:USED")
    dtypes = reader._dtypes  # noqa: SLF001 - the library exposes byte orders only here
    return {
        "scale": scale,
        "is_float": scale < 0,
        "point_used": point_used,
        "analog_used": analog_used,
        "analog_per_frame": analog_per_frame,
        "analog_rate": float(reader.analog_rate) if analog_used else 0.0,
        "analog_unsigned": bool(reader.analog_format_unsigned) if analog_used else False,
        "rate": point_rate,
        "first_frame": first,
        "frames": frames,
        "data_start": (int(header.data_block) - 1) * 512,
        "labels": labels,
        "units": _units(reader.get("POINT:UNITS")),
        "y_screen": screen["Y_SCREEN"],
        "processor": str(reader.proc_type),
        "float32": dtypes.float32,
        "int16": dtypes.int16,
        "is_dec": bool(dtypes.is_dec),
        "notes": notes,
        "rotations": int(rotations.uint16_value) if rotations is not None and rotations.bytes else 0,
    }


def _words(param) -> list[int]:
    """A parameter's 16-bit words, whatever its dimensions (TRIAL:ACTUAL_START_FIELD is two
    words, written as a 2 or a 2 x 1 array)."""
    return [int(w) for w in np.ravel(param.uint16_array)] if param is not None and param.bytes else []


def _frame_range(reader, notes: list) -> tuple[int, int]:
    """``(first frame number, frame count)``: the header's words, or TRIAL:ACTUAL_START_FIELD
    and ACTUAL_END_FIELD (two words each: files of more than 65535 frames); then POINT:FRAMES,
    a count (ezc3d's rule: it wins where it disagrees, a note says so) unless it is
    65535, a count too large for its word."""
    header = reader.header
    first, last = int(header.first_frame), int(header.last_frame)
    start, end = _words(reader.get("TRIAL:ACTUAL_START_FIELD")), _words(reader.get("TRIAL:ACTUAL_END_FIELD"))
    if len(start) >= 2:
        first = start[0] + start[1] * 65536
    if len(end) >= 2 and end[0] + end[1] * 65536 >= last:
        last = end[0] + end[1] * 65536
    frames = last - first + 1
    param = reader.get("POINT:FRAMES")
    if param is not None and param.bytes:
        count = int(param.float_value) if param.bytes_per_element == 4 else int(param.uint16_value)
        if 0 < count < 65535 and count != frames:
            notes.append(f"the header says frames {first} to {last} ({frames} frames), POINT:FRAMES "
                         f"{count}: taking POINT:FRAMES")
            frames = count
    return first, frames


def _analog_per_frame(reader, point_rate: float, analog_used: int, notes: list) -> int:
    """Analog samples a frame: ANALOG:RATE / POINT:RATE where the parameters give both (the
    header's word otherwise), a note where the header's word says another number (Vicon wrote
    1 for 600 Hz / 120 Hz in every file of the CMU database)."""
    word = int(reader.header.analog_per_frame)
    param = reader.get("ANALOG:RATE")
    if param is None or not param.bytes or not point_rate > 0:
        return word if analog_used else 0
    ratio = float(param.float_value) / point_rate
    per_frame = int(ratio) if np.isfinite(ratio) and ratio >= 0 else word
    if per_frame != word:
        notes.append(f"the header's analog samples per frame ({word}) disagree with ANALOG:RATE / "
                     f"POINT:RATE ({float(param.float_value):g} / {point_rate:g} = {per_frame}): "
                     "taking the parameters' word")
    return per_frame if analog_used else 0


def _units(param) -> str:
    """POINT:UNITS as text: one string, or an array of them (Optotrak writes one per point,
    4 x 54 of "mm") that all say the same; their texts joined by commas when they differ."""
    if param is None:
        return ""
    if len(param.dimensions) <= 1:
        return param.string_value.strip()
    found = dict.fromkeys(u.strip() for u in np.ravel(param.string_array) if u.strip())
    return ",".join(found)


def _decode_points(data: bytes, info: dict, path: str, start: int | None = None,
                   partial: bool = False, votes=None) -> MarkerTake:
    """The take in ``data`` (the file, or ``info["frames"]`` frames from byte ``start``);
    ``votes``: the up axis's (:func:`_up_votes` of the whole file), None: of these frames."""
    points = info["point_used"]
    frames = info["frames"]
    word = 4 if info["is_float"] else 2
    point_bytes = 4 * points * word
    if start is None:
        start, frames, frame_bytes, notes = _layout(info, path, len(data), partial)
    else:  # frames from a block read by read_chunks, which checked the layout
        frame_bytes, notes = _frame_bytes(info), []
    positions = np.full((frames, points, 3), np.nan) if not (frames and points) else None
    if positions is None:
        # One record per frame: the points, then the analog samples we skip (a view, no copy).
        word_type = np.dtype(info["int16"] if not info["is_float"] else
                             (np.uint8 if info["is_dec"] else info["float32"]))
        per_point = 4 * (4 if info["is_dec"] and info["is_float"] else 1)
        record = np.dtype([("p", word_type, (points, per_point)),
                           ("a", np.void, frame_bytes - point_bytes)]) if frame_bytes > point_bytes \
            else np.dtype([("p", word_type, (points, per_point))])
        words = np.frombuffer(data, dtype=record, count=frames, offset=start)["p"]
        with np.errstate(all="ignore"):
            if info["is_float"]:
                if info["is_dec"]:
                    words = _library().DEC_to_IEEE_BYTES(words.tobytes()).reshape(frames, points, 4)
                positions = words[..., :3].astype(np.float64)
                fourth = words[..., 3]
                seen = np.isfinite(fourth) & (fourth > -1.0)  # the word as an integer is >= 0
            else:
                positions = words[..., :3] * abs(info["scale"])  # int16 * float -> float64
                seen = words[..., 3] >= 0
            seen &= np.isfinite(positions).all(axis=-1)
        positions[~seen] = np.nan
    labels = list(info["labels"][:points])
    labels += [f"M{i + 1}" for i in range(len(labels), points)]
    units = None
    metadata = {"first_frame": info["first_frame"], "processor": info["processor"]}
    notes = list(info.get("notes", ())) + notes
    if notes:
        metadata["notes"] = notes
    if info["units"]:
        try:
            units = normalise(info["units"])
        except ValueError:
            metadata["units_declared"] = info["units"]
    if votes is None:
        votes = _up_votes(info["y_screen"], positions)
    up = _up_from_votes(info["y_screen"], votes, metadata)
    if info["analog_used"]:
        metadata["analog_channels"] = info["analog_used"]
        metadata["analog_rate"] = info["analog_rate"]
        metadata["note"] = "analog channels (force plates, EMG) are not read"
    return MarkerTake(positions=positions, frame_rate=info["rate"], names=labels, units=units,
                      metadata=metadata, up=up)


def _screen_axis(y_screen: str) -> str | None:
    """``POINT:Y_SCREEN`` as ``"+Z"``-style text, None when it is not an axis."""
    text = y_screen.strip().upper()
    if len(text) == 1:
        text = "+" + text
    if len(text) != 2 or text[0] not in "+-" or text[1] not in "XYZ":
        return None
    return text


def _up_votes(y_screen: str, positions: np.ndarray) -> np.ndarray:
    """``[above, below]``: how many seen coordinates on the screen axis are >= 0 and < 0."""
    text = _screen_axis(y_screen)
    if text is None:
        return np.zeros(2, dtype=np.int64)
    with np.errstate(invalid="ignore"):
        heights = positions[..., "XYZ".index(text[1])]
        heights = heights[np.isfinite(heights)]
    below = int(np.count_nonzero(heights < 0))
    return np.array([heights.size - below, below], dtype=np.int64)


def _up_from_votes(y_screen: str, votes, metadata: dict) -> str | None:
    """The take's up axis from ``POINT:Y_SCREEN`` (the axis a viewer shows pointing up:
    ``+Z`` in most labs), None when absent or not an axis.

    Its letter is trusted, its sign only where the markers agree: exporters differ
    (ezc3d's FP_Type3.c3d says ``-Z`` of markers 19 to 1180 mm above the floor). Lab
    markers stand on the floor, so the sign is the side of 0 most of them are on (a vote,
    :func:`_up_votes`, that :func:`scan` adds up over blocks); a note says when that
    overrules the file.
    """
    text = _screen_axis(y_screen)
    if text is None:
        return None
    axis = text[1].lower()
    declared = axis if text[0] == "+" else "-" + axis
    above, below = int(votes[0]), int(votes[1])
    if not above + below:
        return declared
    data_up = axis if above >= below else "-" + axis
    if data_up != declared:
        metadata.setdefault("notes", []).append(
            f"POINT:Y_SCREEN says {y_screen.strip()}, but the markers stand on the other side of "
            f"the floor: taking {data_up} as up")
    return data_up


def write(take: MarkerTake, target) -> None:
    """Write ``take`` as a float (Intel) C3D, its header and parameters through the ``c3d``
    library's Writer.

    NaN positions are written as "not seen" (residual -1); seen ones with
    residual 0. Units go to ``POINT:UNITS``: a take whose units are not known is
    refused (FormatError naming ``--from-units``), never labelled with a guess; the
    first frame number is ``take.metadata["first_frame"]`` (default 1).
    """
    with open_target(target) as fp:
        w = Writer(fp, take, take.frame_count, name=_target_name(target))
        w.write(take)
        w.finish()


def screen_axes(up: str | None) -> tuple[str, str] | None:
    """``(X_SCREEN, Y_SCREEN)`` for a take whose up axis is ``up`` (``"z"``, ``"-y"``): up on
    the screen's Y, and the first other axis, positive, across it (a Z-up lab's ``+X``,
    ``+Z``, as Vicon writes); None when the take does not say its up axis."""
    if not up:
        return None
    letter = up.lstrip("+-").upper()
    if letter not in ("X", "Y", "Z"):
        return None
    across = next(a for a in "XYZ" if a != letter)
    return "+" + across, ("-" if up.startswith("-") else "+") + letter


class Writer(ChunkWriter):
    """C3D frames a chunk at a time, in bounded memory: the ``c3d`` library writes the
    header and parameter section for ``frames`` frames (which must be known: the parameter
    section's size depends on it), then the frames are written here, as the library would.

    The library keeps one point record for all frames and updates only the seen points:
    an unseen point keeps the coordinates it last had (its residual is -1). So do we.
    """

    def __init__(self, fp, take: MarkerTake, frames: int | None, name: str | None = None):
        super().__init__(fp, frames, name or _target_name(fp))
        if frames is None:
            raise FormatError("a C3D writer needs the frame count first (its parameters hold it)", self.name)
        lib = _library()
        pos, names = marker_table(take, self.name)
        markers = pos.shape[1]
        if frames == 0 or markers == 0:
            raise FormatError("C3D cannot hold a take without frames or markers", self.name)
        if take.units is None:
            raise FormatError("C3D files state their units (POINT:UNITS) and this take does not say "
                              "its own: give them with --from-units UNIT (mm, cm, m, in)", self.name)
        rate = writable_rate(take.frame_rate, self.name, "POINT:RATE")
        self.markers = markers
        units = take.units.ljust(4)

        class Header(lib.Writer):
            def _write_frames(self, handle):  # the frames: Writer.write
                pass

        class Count:  # what the library asks of its frame list: how many, and the first's shape
            def __len__(self):
                return frames

            def __getitem__(self, i):
                return np.zeros((markers, 5), np.float32), np.zeros((0, 0), np.float32)

        writer = Header(point_rate=rate, point_scale=-1.0, point_units=units)
        writer.set_point_labels(names)
        screen = screen_axes(take.up)
        if screen is not None:
            writer.set_screen_axis(*screen)
        first = int((take.metadata or {}).get("first_frame", 1))
        writer.set_start_frame(max(first, 1))
        writer._frames = Count()  # noqa: SLF001 - the library reads the count only from here
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "No analog data found in file." is what we mean
            if hasattr(fp, "seek") and fp.seekable() and fp.tell() == 0:
                writer.write(fp)
            else:  # the library pads by fp.tell(): a file that does not start here goes by memory
                buf = io.BytesIO()
                writer.write(buf)
                fp.write(buf.getvalue())
        self.raw = np.zeros((markers, 4), np.float32)  # the library's point record
        self.raw[:, 3] = 0.0

    def write(self, take: MarkerTake) -> None:
        pos = self.positions(take, "a C3D")
        n = pos.shape[0]
        if not n:
            return
        seen = np.all(np.isfinite(pos), axis=-1)  # (n, M)
        value = np.where(seen[..., None], pos, 0.0).astype(np.float32)
        # each point's coordinates as last seen, at or before each frame (else as before the chunk)
        last = np.where(seen, np.arange(n)[:, None], -1)
        np.maximum.accumulate(last, axis=0, out=last)
        raw = np.empty((n, self.markers, 4), np.float32)
        picked = value[np.maximum(last, 0), np.arange(self.markers)[None, :]]
        raw[..., :3] = np.where((last >= 0)[..., None], picked, self.raw[None, :, :3])
        raw[..., 3] = np.where(seen, 0.0, -1.0)
        self.fp.write(raw.tobytes())
        self.raw[:] = raw[-1]
        self.done += n

    def finish(self) -> None:
        if self.done != self.frames:
            raise FormatError(f"the input declared {self.frames} frames but {self.done} came", self.name)
        extra = (self.done * self.markers * 16) % 512  # the data starts on a block boundary
        if extra:
            self.fp.write(b"\x00" * (512 - extra))


class C3d(Format):
    """A C3D file as ``formats.File`` reads it: ``read()`` (:func:`read`), ``first_pass()``
    (:func:`scan`: its layout checked, the up axis its markers vote for), ``header()``
    (that pass's), ``chunks(size)`` (:func:`read_chunks`, after it); ``partial=yes``: read
    whole."""

    def read(self) -> MarkerTake:
        return read(self.source, self.name, **self.options)

    def first_pass(self):
        return None if self.partial else scan(self.source, self.name)

    def read_header(self):
        if self.partial:
            return super().read_header()
        return self.scanned().header()

    def chunks(self, size: int):
        if self.partial:
            return super().chunks(size)
        return read_chunks(self.source, size, self.name, scanned=self.scanned())

    def one_pass(self, size: int):
        """The chunks in one read, :func:`scan`'s pass made on the way (:func:`read_once`)."""
        if not self.scans():
            return self.chunks(size)
        return self._keeping(read_once(self.source, size, self.name))

    def scans(self) -> bool:
        return self._scan is None and not self.partial

    def declared_frames(self) -> int | None:
        return None if self.partial else declared_frames(self.source, self.name)

    write = staticmethod(write)
    Writer = Writer
