"""Converting motion between files and streams: the library behind ``mocapctl convert``.

Formats come from ``formats.registry`` (by extension or by name), plus the
mocapctl stream (``-`` on stdin/stdout, or a ``.ndjson``/``.jsonl`` file).
Each format holds either ``motion`` (a skeleton with joint angles, e.g. BVH)
or ``markers`` (positions, e.g. AOA); converting between the two kinds goes
through the HAL:

* motion → markers: forward kinematics, one marker per joint (End Sites
  included unless ``markers="joints"``), in hierarchy order;
* markers → motion: inverse kinematics (``hal.ik``) against a hierarchy,
  marker i belonging to joint i, or as a marker map says.

Everything here raises typed errors (``FormatError``, ``StreamError``,
``KinematicsError``, ``OSError``); the CLI edge reports them.
"""

from __future__ import annotations

import contextlib
import gc
import inspect
import os
from dataclasses import dataclass, field, replace

import numpy as np

from formats import registry
from formats.errors import FormatError
from formats.model import MarkerTake, Motion, Skeleton
from mocapctl import files

STREAM = "stream"


class ConvertError(FormatError):
    """The inputs do not hold what the conversion needs (one line, names the file)."""


# --------------------------------------------------------------------------- endpoints

@dataclass(frozen=True)
class Endpoint:
    """An input or output: a path (``-`` for stdin/stdout) and what it holds."""

    path: str
    format: str  # a registry name, or "stream"
    holds: str  # "motion" | "markers" | "stream"
    module: object | None = None  # the format module (None for a stream)
    writing: bool = False

    @property
    def is_std(self) -> bool:
        return files.is_std(self.path)

    @property
    def name(self) -> str:
        """For messages: the path, or ``<stdin>``/``<stdout>``."""
        return ("<stdout>" if self.writing else "<stdin>") if self.is_std else self.path


def endpoint(path, format_name: str | None = None, writing: bool = False) -> Endpoint:
    """Where ``path`` reads from or writes to, its format named or told by its extension."""
    path = os.fspath(path) if not files.is_std(path) else "-"
    name = format_name.lower() if format_name else None
    if name is None:
        if files.is_stream_path(path):
            name = STREAM
    if name == STREAM:
        return Endpoint(path, STREAM, STREAM, None, writing)
    try:
        fmt = registry.by_name(name) if name else registry.by_extension(path)
    except KeyError:
        if name:
            known = ", ".join(sorted([*registry.FORMATS, STREAM]))
            raise ConvertError(f"unknown format {name!r} (known: {known})", path) from None
        known = ", ".join([e for f in registry.FORMATS.values() for e in f.extensions] + list(files.STREAM_EXTENSIONS))
        raise ConvertError(f"cannot tell the format from the extension (known: {known}; '-' is a stream); "
                           "name it with --from/--to", path) from None
    where = files.display_name(path) if not writing or path != "-" else "<stdout>"
    if path == "-":
        raise ConvertError(f"{fmt.name} files cannot be {'written to stdout' if writing else 'read from stdin'}"
                           "; '-' is a mocapctl stream", where)
    if writing and not fmt.can_write:
        raise ConvertError(f"mocapctl cannot write {fmt.name} files", path)
    if not writing and not fmt.can_read:
        raise ConvertError(f"mocapctl cannot read {fmt.name} files", path)
    return Endpoint(path, fmt.name, fmt.holds, fmt.load(), writing)


# --------------------------------------------------------------------------- options

@dataclass
class Options:
    """What ``mocapctl convert`` can be asked to do besides changing the format."""

    hierarchy: str | None = None  # a motion file (or stream) whose skeleton the markers belong to
    marker_map: str | None = None  # a file of "marker joint" lines
    markers: str = "all"  # "all" (joints and End Sites) | "joints", for motion → markers
    rotation_order: str | None = None  # re-express every rotation in this order
    scale: float | None = None  # multiply lengths (offsets, positions) by this
    units: str | None = None  # the output's unit of length
    from_units: str | None = None  # the input's unit, when it does not say
    fps: float | None = None  # resample to this frame rate (mocapctl.filters.resample)
    precision: int | None = None  # decimals, for writers that take them
    position_channels: str = "replace"
    force: bool = False
    partial: bool = False  # a truncated input stream: convert the frames that arrived (else an error)
    notes: list[str] = field(default_factory=list)  # filled in: one line each, for stderr


# --------------------------------------------------------------------------- reading

@dataclass
class StreamData:
    """A stream read whole: its header and whatever arrays its frames carry."""

    header: object  # formats.stream.Header
    channels: np.ndarray | None
    positions: np.ndarray | None


@contextlib.contextmanager
def _no_cyclic_gc():
    """Parsed records are trees of dicts and lists, freed by reference counting; without this,
    holding a batch of thousands alive makes the cyclic collector re-scan them over and over
    (measured: the stream parse 4x slower)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def read_stream(fp, name: str, partial: bool = False, notes: list | None = None) -> StreamData:
    """The whole stream. A truncated one raises TruncatedStreamError, unless ``partial``:
    then the frames that arrived are kept and a note says how many (into ``notes``)."""
    with _no_cyclic_gc():
        return _read_stream(fp, name, partial, notes)


def _read_stream(fp, name: str, partial: bool = False, notes: list | None = None) -> StreamData:
    from formats.stream import StreamReader, TruncatedStreamError

    reader = StreamReader(fp, name)
    try:
        return _read_frames(reader)
    except TruncatedStreamError as e:
        if not partial:
            raise
        if notes is not None:
            notes.append(f"{e} (--partial: converted the {e.frames} frames that arrived)")
        return e.partial


def _read_frames(reader) -> StreamData:
    from formats.stream import TruncatedStreamError, channels_array, positions_array

    name = reader.name
    h = reader.header
    chan_parts, pos_parts = [], []
    has_channels = has_positions = False
    count = h.position_count or None
    try:
        for batch in reader.chunks(4096):
            has_channels = has_channels or "channels" in batch[0]
            has_positions = has_positions or "positions" in batch[0]
            if h.skeleton is not None and has_channels:
                chan_parts.append(channels_array(batch, h.channel_count, name))
            if has_positions:
                if count is None:
                    count = len(batch[0]["positions"])
                pos_parts.append(positions_array(batch, count, name))
    except TruncatedStreamError as e:  # what arrived, for --partial
        e.partial = _stream_data(h, chan_parts, pos_parts, has_channels, has_positions)
        raise
    return _stream_data(h, chan_parts, pos_parts, has_channels, has_positions)


def _stream_data(h, chan_parts, pos_parts, has_channels, has_positions) -> StreamData:
    channels = np.concatenate(chan_parts) if chan_parts else None
    positions = np.concatenate(pos_parts) if pos_parts else None
    if channels is None and h.skeleton is not None and not has_positions:
        channels = np.zeros((0, h.channel_count))  # no frames: an empty motion
    if positions is None and not has_channels and h.markers is not None:
        positions = np.zeros((0, len(h.markers), 3))  # no frames: an empty take
    if positions is not None and channels is not None and len(positions) != len(channels):
        positions = None  # some frames had no positions: use the channels
    return StreamData(h, channels, positions)


def read(ep: Endpoint, opts: Options | None = None):
    """What ``ep`` holds: a Motion, a MarkerTake or (for a stream) StreamData."""
    if ep.format == STREAM:
        with files.open_input(ep.path) as fp:
            return read_stream(fp, files.display_name(ep.path), opts is not None and opts.partial,
                               None if opts is None else opts.notes)
    return ep.module.read(ep.path)


def stream_motion(data: StreamData) -> Motion | None:
    h = data.header
    if h.skeleton is None or data.channels is None:
        return None
    return Motion(h.skeleton, data.channels, 1.0 / h.frame_rate, h.units,
                  {"source": h.source} if h.source else {})


def stream_markers(data: StreamData) -> MarkerTake | None:
    h = data.header
    if data.positions is None:
        return None
    names = list(h.markers) if h.markers is not None else (
        list(h.skeleton.names) if h.skeleton is not None else None)
    meta = {"source": h.source} if h.source else {}
    if h.skeleton is not None and data.positions.shape[1] == len(h.skeleton):
        meta["skeleton"] = h.skeleton  # marker i belongs to joint i
    return MarkerTake(data.positions, h.frame_rate, names, h.units, meta)


def read_hierarchy(path: str, format_name: str | None = None) -> Skeleton:
    """The skeleton of a motion file (BVH, ...) or of a stream's header."""
    ep = endpoint(path, format_name)
    if ep.format == STREAM:
        from formats.stream import StreamReader

        with files.open_input(ep.path) as fp:
            skel = StreamReader(fp, files.display_name(ep.path)).header.skeleton
        if skel is None:
            raise ConvertError("the stream's header has no skeleton to use as a hierarchy", path)
        return skel
    if ep.holds != "motion":
        raise ConvertError(f"a hierarchy must be a file with a skeleton, not {ep.format} markers", path)
    header_only = getattr(ep.module, "read_skeleton", None)  # BVH: the header, no frames read
    if header_only is not None:
        got = header_only(ep.path)
        return got[0] if isinstance(got, tuple) else got
    return ep.module.read(ep.path).skeleton


# --------------------------------------------------------------------------- markers <-> joints

def read_marker_map(path: str) -> list[tuple[str, str, int]]:
    """``(marker, joint, line)`` from a map file: one ``MARKER JOINT`` per line.

    MARKER is a 0-based marker index or a marker name, JOINT a joint name of
    the hierarchy (the rest of the line); ``#`` starts a comment, blank lines
    are skipped.
    """
    out = []
    with open(path, encoding="utf-8-sig") as fp:
        for n, raw in enumerate(fp, 1):
            text = raw.split("#", 1)[0].strip()
            if not text:
                continue
            parts = text.split(None, 1)
            if len(parts) != 2:
                raise FormatError("expected 'MARKER JOINT' (a marker index or name, then a joint name)",
                                  path, n)
            out.append((parts[0], parts[1].strip(), n))
    if not out:
        raise FormatError("the marker map is empty", path)
    return out


def joint_positions(skeleton: Skeleton, take: MarkerTake, marker_map=None, map_path: str | None = None,
                    take_path: str | None = None) -> np.ndarray:
    """``(F, J, 3)`` marker positions in joint order (NaN for a joint without a marker).

    Without a map: by name when the take names every joint (End Sites
    aside); else marker i is joint i, either over all joints or over the
    joints without End Sites when that is how many markers there are.
    """
    n = len(skeleton)
    frames, m = take.positions.shape[:2]
    out = np.full((frames, n, 3), np.nan)
    joints = [j for j in range(n) if not skeleton.joints[j].end_site]
    if marker_map is not None:
        names = list(take.names or [])
        for marker, joint, line in marker_map:
            try:
                j = skeleton.index(joint)
            except KeyError:
                raise FormatError(f"the hierarchy has no joint named {joint!r}", map_path, line) from None
            if marker.isdigit():
                i = int(marker)
                if i >= m:
                    raise FormatError(f"marker {i} does not exist (the take has {m} markers)", map_path, line)
            elif marker in names:
                i = names.index(marker)
            else:
                raise FormatError(f"no marker named {marker!r} in the take", map_path, line)
            out[:, j] = take.positions[:, i]
        return out
    if take.names and all(skeleton.names[j] in take.names for j in joints):
        for j in range(n):
            if skeleton.names[j] in take.names:
                out[:, j] = take.positions[:, take.names.index(skeleton.names[j])]
        return out
    if m == n:
        return take.positions.astype(np.float64, copy=True)
    if m == len(joints):
        out[:, joints] = take.positions
        return out
    raise ConvertError(f"{m} markers do not match the hierarchy's {n} joints ({len(joints)} without "
                       "End Sites); give --map FILE with one 'MARKER JOINT' per line", take_path)


# --------------------------------------------------------------------------- the conversions

def fk_markers(motion: Motion, markers: str = "all", position_channels: str = "replace") -> MarkerTake:
    """Marker positions from joint angles: one marker per joint, in hierarchy order."""
    from hal.kinematics import forward

    skel = motion.skeleton
    pos = forward(skel, motion.channels, position_channels)
    keep = list(range(len(skel))) if markers == "all" else [
        j for j in range(len(skel)) if not skel.joints[j].end_site]
    meta = dict(motion.metadata)
    if len(keep) == len(skel):
        meta["skeleton"] = skel
    else:
        pos = pos[:, keep]
    return MarkerTake(pos, motion.frame_rate, [skel.names[j] for j in keep], motion.units, meta)


def ik_motion(skeleton: Skeleton, positions: np.ndarray, frame_rate: float, units, opts: Options,
              metadata=None) -> Motion:
    from hal import ik

    result = ik.solve(skeleton, positions, rotation_order=opts.rotation_order,
                      position_channels=opts.position_channels)
    opts.notes.extend(result.report.notes())
    return Motion(result.skeleton, result.channels, 1.0 / frame_rate, units, dict(metadata or {}))


def scale_motion(motion: Motion, factor: float) -> Motion:
    """Offsets and position channels times ``factor`` (rotations unchanged)."""
    from formats.model import Joint

    skel = motion.skeleton
    joints = tuple(Joint(j.name, j.parent, tuple(float(v) * factor for v in j.offset), j.channels, j.end_site)
                   for j in skel.joints)
    cols = [k for k, name in enumerate(skel.channel_names) if name.endswith("position")]
    channels = np.array(motion.channels, dtype=np.float64, copy=True)
    channels[:, cols] *= factor
    return replace(motion, skeleton=Skeleton(joints), channels=channels)


def scale_markers(take: MarkerTake, factor: float) -> MarkerTake:
    meta = dict(take.metadata)
    if isinstance(meta.get("skeleton"), Skeleton):
        meta["skeleton"] = scale_motion(Motion(meta["skeleton"], np.zeros((0, meta["skeleton"].channel_count)),
                                               1.0), factor).skeleton
    return replace(take, positions=take.positions * factor, metadata=meta)


def unit_factor(source_units: str | None, target_units: str, path=None) -> float:
    """How much to scale lengths in ``source_units`` to get ``target_units``.

    An input that does not say its units cannot be converted: the output would
    be labelled with a unit its numbers are not in.
    """
    from formats import units

    if source_units is None:
        raise ConvertError(f"the input does not declare its units, so it cannot be converted to "
                           f"{target_units}: give --from-units UNIT (or --scale F to scale and label)",
                           path)
    try:
        return units.scale(source_units, target_units)
    except ValueError as e:
        raise ConvertError(str(e), path) from None


def _want_motion(data, src: Endpoint, opts: Options) -> Motion:
    if isinstance(data, Motion):
        return data
    if isinstance(data, StreamData):
        motion = stream_motion(data)
        if motion is not None:
            return motion
        take = stream_markers(data)
    else:
        take = data
    if take is None:
        raise ConvertError("the stream has neither joint channels nor positions", src.name)
    if opts.hierarchy is not None:
        skel = read_hierarchy(opts.hierarchy)
    elif isinstance(take.metadata.get("skeleton"), Skeleton):
        skel = take.metadata["skeleton"]
    else:
        raise ConvertError(f"{src.format} markers have no hierarchy to solve joint angles for; "
                           "give --hierarchy skeleton.bvh (marker i belongs to joint i, "
                           "or --map FILE says which)", src.name)
    marker_map = read_marker_map(opts.marker_map) if opts.marker_map else None
    pos = joint_positions(skel, take, marker_map, opts.marker_map, src.name)
    return ik_motion(skel, pos, take.frame_rate, take.units, opts, take.metadata.get("source") and
                     {"source": take.metadata["source"]})


def _want_markers(data, src: Endpoint, opts: Options) -> MarkerTake:
    if isinstance(data, MarkerTake):
        return data
    if isinstance(data, StreamData):
        take = stream_markers(data)
        if take is not None:
            if opts.markers == "joints" and isinstance(take.metadata.get("skeleton"), Skeleton):
                skel = take.metadata["skeleton"]
                keep = [j for j in range(len(skel)) if not skel.joints[j].end_site]
                meta = {k: v for k, v in take.metadata.items() if k != "skeleton"}
                take = replace(take, positions=take.positions[:, keep],
                               names=[take.names[j] for j in keep] if take.names else None, metadata=meta)
            return take
        data = stream_motion(data)
        if data is None:
            raise ConvertError("the stream has neither joint channels nor positions", src.name)
    if opts.fps is not None:  # resample the joint angles (slerp), not the markers FK gives
        data = _resample(data, opts.fps)
    return fk_markers(data, opts.markers, opts.position_channels)


def _resample(obj, fps: float):
    if abs(fps - obj.frame_rate) <= 1e-9 * fps:
        return obj
    from mocapctl.filters.resample import resample_markers, resample_motion

    return resample_motion(obj, fps) if isinstance(obj, Motion) else resample_markers(obj, fps)


def transform(data, src: Endpoint, dst: Endpoint, opts: Options):
    """The object to write to ``dst``: a Motion or a MarkerTake."""
    if dst.holds == "motion":
        obj = _want_motion(data, src, opts)
    elif dst.holds == "markers":
        obj = _want_markers(data, src, opts)
    elif opts.hierarchy is not None and not isinstance(data, Motion) and (
            not isinstance(data, StreamData) or stream_motion(data) is None):
        obj = _want_motion(data, src, opts)  # markers to a stream, with a hierarchy: solve
    elif isinstance(data, StreamData):  # stream to stream: channels if there are any
        obj = stream_motion(data) or stream_markers(data)
        if obj is None:
            raise ConvertError("the stream has neither joint channels nor positions", src.name)
    else:
        obj = data
    if isinstance(obj, Motion) and opts.rotation_order and not _solved_by_ik(data):  # IK took the order
        from hal.ik import reorder_rotations

        skel, channels = reorder_rotations(obj.skeleton, obj.channels, opts.rotation_order)
        obj = replace(obj, skeleton=skel, channels=channels)
    factor = opts.scale if opts.scale is not None else 1.0
    units = opts.from_units or obj.units
    if opts.units:
        if opts.scale is None:  # --scale F --units U: the user gave the factor, U labels it
            factor = unit_factor(units, opts.units, src.name)
        units = opts.units
    if factor != 1.0:
        obj = scale_motion(obj, factor) if isinstance(obj, Motion) else scale_markers(obj, factor)
    if units != obj.units:
        obj = replace(obj, units=units)
    if opts.fps is not None:  # a no-op when FK above resampled already
        obj = _resample(obj, opts.fps)
    return obj


def _solved_by_ik(data) -> bool:
    """IK writes the requested order itself; only motion read as motion is re-expressed."""
    if isinstance(data, Motion):
        return False
    if isinstance(data, StreamData):
        return stream_motion(data) is None
    return True


# --------------------------------------------------------------------------- writing

def write_stream(obj, fp, source: str = "") -> None:
    from formats.stream import Header, StreamWriter

    if isinstance(obj, Motion):
        header = Header(kind="mechanical", frame_rate=obj.frame_rate, source=source,
                        frame_count=obj.frame_count, units=obj.units, skeleton=obj.skeleton)
        writer = StreamWriter(fp, header)
        dt = obj.frame_time
        for i, row in enumerate(obj.channels):
            writer.write({"time": i * dt, "channels": row})
    else:
        skel = obj.metadata.get("skeleton")
        header = Header(kind="optical", frame_rate=obj.frame_rate, source=source,
                        frame_count=obj.frame_count, units=obj.units,
                        skeleton=skel if isinstance(skel, Skeleton) else None,
                        markers=list(obj.names) if obj.names is not None else None)
        writer = StreamWriter(fp, header)
        for i, frame in enumerate(obj.positions):
            writer.write({"time": i / obj.frame_rate, "positions": frame})
    writer.end("complete")


def _writer_options(opts: Options, dst: Endpoint) -> dict:
    if opts.precision is None:
        return {}
    if dst.format == STREAM:
        raise ConvertError("a stream is written exactly; --precision is for files", dst.name)
    if "precision" not in inspect.signature(dst.module.write).parameters:
        raise ConvertError(f"{dst.format} files take no --precision", dst.path)
    return {"precision": opts.precision}


def convert(input_path, output_path, opts: Options | None = None, from_format: str | None = None,
            to_format: str | None = None) -> Options:
    """Read ``input_path``, convert, write ``output_path`` (atomically); returns ``opts`` with notes."""
    opts = opts or Options()
    src = endpoint(input_path, from_format)
    dst = endpoint(output_path, to_format, writing=True)
    if opts.markers not in ("all", "joints"):
        raise ValueError("markers must be 'all' or 'joints'")
    inputs = [p for p in (src.path, opts.hierarchy, opts.marker_map) if p is not None]
    write_options = _writer_options(opts, dst)
    if dst.is_std:
        obj = transform(read(src, opts), src, dst, opts)
        write_stream(obj, files.stdout_binary(), source=_source(src))
        return opts
    # The temporary output exists from here on, and is removed if anything fails.
    with files.atomic_path(dst.path, opts.force, inputs=inputs) as tmp:
        obj = transform(read(src, opts), src, dst, opts)
        if dst.format == STREAM:
            with open(tmp, "wb") as fp:
                write_stream(obj, fp, source=_source(src))
        else:
            dst.module.write(obj, tmp, **write_options)
    return opts


def _source(src: Endpoint) -> str:
    return "stdin" if src.is_std else f"{src.format}:{src.path}"
