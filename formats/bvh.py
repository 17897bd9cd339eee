"""Biovision hierarchy (BVH): a skeleton and its joint angles, frame by frame.

Reading::

    motion = bvh.read("walk.bvh")                    # formats.model.Motion
    header = bvh.Bvh("walk.bvh").header()            # header only (formats.model.Header)
    for chunk in bvh.Bvh("walk.bvh").chunks(4096):   # Motions of up to 4096 frames,
        ...                                          # in bounded memory

Writing: ``bvh.write(motion, "out.bvh", precision=6)``, ``bvh.dumps(motion)``.

What is accepted (see docs/formats.md): any rotation order per joint,
position channels on any joint, several ROOTs, ``End Site`` in any case,
``Frame Time:`` with or without a space, tabs, CRLF, a UTF-8 BOM, scientific
notation, names with colons or spaces, blank lines anywhere, zero frames,
leaf JOINTs without an End Site. End Sites become joints named
``<parent>_End`` (``_End2``… for a second one under the same joint).
Anything else raises ``FormatError`` naming the file and the line.

The MOTION section is parsed in bulk (``formats._text.parse_table``: a numba
kernel, values bit-identical to ``float()`` of each token); memory is
allocated by the data present, never by the ``Frames:`` a header claims.
"""

from __future__ import annotations

import io
import math
import os
import re
import stat
from collections import deque

import numpy as np

from formats._source import COUNT, ChunkWriter, TextSink, binary_target, open_binary, read_bytes as read_all, \
    source_name
from formats._text import AUTO, BOM, cut_in_a_line, decimals_for, decode, frame_time as exact_frame_time, line_count, number, \
    parse_table, use_kernel, whole_lines, write_rows
from formats.errors import FormatError, TruncatedFileError, quote
from formats.model import CHANNEL_NAMES, Header, Joint, Motion, Skeleton
from formats.reader import Format

__all__ = ["Bvh", "read", "loads", "write", "dumps", "Writer"]

_CHANNELS = {c.lower(): c for c in CHANNEL_NAMES}
_FRAMES = re.compile(r"frames\s*:\s*(.*)", re.IGNORECASE)
_FRAME_TIME = re.compile(r"frame\s*time\s*:\s*(.*)", re.IGNORECASE)
_INT = re.compile(r"[0-9]+")
#: the axes of every BVH file: the format's convention (Biovision), Y up, facing +Z
UP, FORWARD = "y", "z"
MAX_INDENT = 64  # tabs at most: deeper joints are not indented further (the size stays linear)


# -- reading -----------------------------------------------------------------

def read(source, name=None, partial: str = "no") -> Motion:
    """The whole file (path, or binary/text file object) as a ``Motion``; ``partial="yes"``:
    see :func:`loads`."""
    return loads(read_all(source), source_name(source, name), partial == "yes")


def loads(data: bytes | str, name: str = "<string>", partial: bool = False) -> Motion:
    """A BVH file's text or bytes as a ``Motion``.

    ``partial``: a file cut short (fewer frame lines than ``Frames:``, the last one
    perhaps cut in the middle) gives the whole frames it holds, with a note in
    ``metadata["notes"]``, instead of the error; a bad line before the end is still one."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    fp = io.BytesIO(data)
    skel, frame_time, declared, line = _Header(fp, name).parse()
    start = fp.tell()
    body = memoryview(data)[start:]
    jit = use_kernel(len(data))
    try:
        channels = _parse_frames(body, skel, declared, name, line + 1, final=True, done=0, jit=jit)
    except FormatError:
        if not partial:
            raise
        whole = whole_lines(body)  # a last line cut in the middle is no frame
        channels = _parse_frames(whole, skel, declared, name, line + 1, final=False, done=0, jit=jit)
        if len(channels) >= declared:
            raise
        notes = [f"{name}: the file holds {len(channels)} of the {declared} frames its header "
                 "promises (read with --partial)"]
        return Motion(skel, channels, frame_time, metadata={"notes": notes}, up=UP, forward=FORWARD)
    return Motion(skel, channels, frame_time, up=UP, forward=FORWARD)


def _motion(skel, channels, frame_time) -> Motion:
    return Motion(skel, channels, frame_time, up=UP, forward=FORWARD)


def _declared(skel, frame_time, declared) -> Header:
    """The Header of a BVH file's header: its skeleton, rate and the frame count it declares."""
    return _motion(skel, np.zeros((0, skel.channel_count)), frame_time).header().replace(frame_count=declared)


def _size(fp) -> int | None:
    """Bytes in the file behind ``fp``, None when it cannot be known (a pipe)."""
    if isinstance(fp, io.BytesIO):
        return fp.getbuffer().nbytes
    try:
        st = os.fstat(fp.fileno())
    except (AttributeError, OSError, ValueError, io.UnsupportedOperation):
        return None
    return st.st_size if stat.S_ISREG(st.st_mode) else None


def _frame_blocks(fp, close, skel, declared, label, first_line, per_chunk, jit):
    """``(n, channel_count)`` float64 arrays of ``per_chunk`` frames (the last may be shorter)."""
    ncols = skel.channel_count
    # One reusable buffer: whole lines are parsed in place, the partial last
    # line moves to the front, the buffer grows only for a longer line.
    buf = bytearray(max(1 << 16, per_chunk * max(ncols, 1) * 8))
    filled = 0
    pending: list[np.ndarray] = []
    pending_rows = 0
    done = 0
    try:
        while True:
            if filled == len(buf):
                buf.extend(bytes(len(buf)))
            view = memoryview(buf)
            got = _read_into(fp, view[filled:])
            end = filled + got
            final = got == 0
            cut = end if final else buf.rfind(b"\n", 0, end) + 1
            if cut == 0 and not final:
                filled = end
                del view
                continue  # no complete line yet
            # read-only, like bytes: the kernel compiled for loads() serves here too
            rows = _parse_frames(view[:cut].toreadonly(), skel, declared, label, first_line,
                                 final=final, done=done, jit=jit)
            del view
            first_line += buf.count(b"\n", 0, cut)
            buf[:end - cut] = buf[cut:end]
            filled = end - cut
            done += len(rows)
            if len(rows):
                pending.append(rows)
                pending_rows += len(rows)
            while pending_rows >= per_chunk or (final and pending_rows):
                joined = np.concatenate(pending) if len(pending) > 1 else pending[0]
                yield joined[:per_chunk]
                rest = joined[per_chunk:]
                pending = [rest] if len(rest) else []
                pending_rows = len(rest)
            if final:
                return
    finally:
        if close:
            fp.close()


def _read_into(fp, view) -> int:
    """Fill ``view`` from ``fp`` as far as one read goes; 0 at the end of the file."""
    readinto = getattr(fp, "readinto", None)
    if readinto is not None:
        return readinto(view) or 0
    data = fp.read(len(view))
    view[:len(data)] = data
    return len(data)


def _parse_frames(data, skel, declared, label, first_line, final, done, jit):
    """Frame lines of ``data`` (whole lines) as an array; checks against ``Frames:``.

    The end of a file cut short is a :class:`TruncatedFileError` (exit 1), also when the cut
    fell inside a line: a last line without its newline that does not parse, after fewer
    whole frame lines than ``Frames:`` promises."""
    try:
        return _frame_lines(data, skel, declared, label, first_line, final, done, jit)
    except TruncatedFileError:
        raise
    except FormatError:
        if not final or not cut_in_a_line(data):
            raise
        whole = whole_lines(data)  # a bad line before the cut is raised here
        rows = _frame_lines(whole, skel, declared, label, first_line, False, done, jit)
        if done + len(rows) >= declared:
            raise
        raise TruncatedFileError(f"Frames: {declared} but the file has only {done + len(rows)} "
                                 "whole frame lines, the last one cut in the middle", label,
                                 first_line + line_count(whole), held=done + len(rows),
                                 promised=declared) from None


def _frame_lines(data, skel, declared, label, first_line, final, done, jit):
    ncols = skel.channel_count
    remaining = declared - done
    if ncols == 0:
        if bytes(data).strip():
            raise FormatError("frame data present but the skeleton has no channels",
                              label, first_line)
        if declared and final:
            raise FormatError(f"Frames: {declared} but the skeleton has no channels",
                              label, first_line)
        return np.zeros((0, 0))
    rows, excess = parse_table(data, ncols, remaining, label, first_line, what="frame line", jit=jit)
    if excess is not None:
        raise FormatError(f"more frame lines than Frames: {declared} declares", label, excess)
    if final and done + len(rows) < declared:
        last = first_line - 1 + line_count(data)
        raise TruncatedFileError(f"Frames: {declared} but the file has only {done + len(rows)} "
                                 "frame lines", label, last, held=done + len(rows), promised=declared)
    return rows


class _Header:
    """Recursive-descent parser of HIERARCHY and the MOTION header lines."""

    def __init__(self, fp, name: str):
        self.fp = fp
        self.name = name
        self.line = 0
        self.tokens: deque = deque()  # (token, line) of the current line
        self.joints: list[list] = []  # [name, parent, offset, channels, end_site]

    def fail(self, message, line=None):
        raise FormatError(message, self.name, self.line if line is None else line)

    def _read_line(self):
        raw = self.fp.readline()
        if not raw:
            return None
        self.line += 1
        if self.line == 1 and raw.startswith(BOM):
            raw = raw[len(BOM):]
        return decode(raw).strip()

    def _fill(self) -> bool:
        """Tokens of the next non-blank line; False at the end of the file."""
        while not self.tokens:
            text = self._read_line()
            if text is None:
                return False
            if not text:
                continue
            parts = text.split(None, 1)
            key = parts[0]
            if key.upper() in ("ROOT", "JOINT"):
                # The name is the rest of the line (names may hold spaces).
                rest = parts[1].strip() if len(parts) > 1 else ""
                brace = rest.endswith("{")
                if brace:
                    rest = rest[:-1].rstrip()
                self.tokens.append((key, self.line))
                self.tokens.append((rest, self.line))
                if brace:
                    self.tokens.append(("{", self.line))
            else:
                self.tokens.extend((t, self.line) for t in text.split())
        return True

    def next(self, expected: str):
        if not self._fill():
            self.fail(f"file ends early: expected {expected}")
        return self.tokens.popleft()

    def rest_of_line(self, line):
        out = []
        while self.tokens and self.tokens[0][1] == line:
            out.append(self.tokens.popleft()[0])
        return out

    def parse(self):
        tok, line = self.next("HIERARCHY")
        if tok.upper() != "HIERARCHY":
            self.fail("expected HIERARCHY: this is not a BVH file", line)  # quote nothing of it
        if self.rest_of_line(line):
            self.fail("unexpected text after HIERARCHY", line)
        while True:
            tok, line = self.next("ROOT or MOTION")
            up = tok.upper()
            if up == "ROOT":
                self.joint(-1, line)
            elif up == "MOTION":
                if not self.joints:
                    self.fail("expected ROOT before MOTION", line)
                if self.rest_of_line(line):
                    self.fail("unexpected text after MOTION", line)
                break
            elif tok == "}":
                self.fail("unbalanced braces: '}' without a matching '{'", line)
            else:
                self.fail(f"expected ROOT or MOTION, got {quote(tok)}", line)
        declared = self._value_line(_FRAMES, "Frames: <count>")
        if not _INT.fullmatch(declared):
            self.fail(f"expected Frames: <count>, got {declared!r}")
        frame_time_text = self._value_line(_FRAME_TIME, "Frame Time: <seconds>")
        frame_time = number(frame_time_text, self.name, self.line, "Frame Time: <seconds>")
        if frame_time < 0:
            self.fail(f"Frame Time must not be negative, got {frame_time_text!r}")
        frame_time = exact_frame_time(frame_time_text)  # 0.016667 is 1/60 (docs/formats.md#rates)
        joints = tuple(Joint(n, p, o, tuple(c), e) for n, p, o, c, e in self.joints)
        return Skeleton(joints), frame_time, int(declared), self.line

    def _value_line(self, pattern, expected):
        while True:
            text = self._read_line()
            if text is None:
                self.fail(f"file ends early: expected {expected}")
            if text:
                break
        m = pattern.fullmatch(text)
        if not m:
            self.fail(f"expected {expected}, got {quote(text)}")
        return m.group(1).strip()

    def joint(self, parent: int, kw_line: int):
        """A ROOT and everything in it; a loop over a stack, so no depth limit."""
        stack = [self.open_joint(parent, kw_line)]
        while stack:
            frame = stack[-1]  # [index, entry, End Sites so far]
            index, entry = frame[0], frame[1]
            name = entry[0]
            tok, line = self.next(f"'}}' closing joint {name!r}")
            up = tok.upper()
            if up == "OFFSET":
                if entry[2] is not None:
                    self.fail(f"joint {name!r} has a second OFFSET", line)
                entry[2] = self.offset(line)
            elif up == "CHANNELS":
                if entry[3]:
                    self.fail(f"joint {name!r} has a second CHANNELS", line)
                entry[3] = self.channels(line)
            elif up == "JOINT":
                self.need_offset(entry, line)
                stack.append(self.open_joint(index, line))
            elif up == "END":
                site, site_line = self.next("Site")
                if site.upper() != "SITE" or site_line != line:
                    self.fail(f"expected 'End Site', got 'End {site}'", line)
                self.need_offset(entry, line)
                frame[2] += 1
                self.end_site(index, name, frame[2], line)
            elif tok == "}":
                self.need_offset(entry, line)
                stack.pop()
            elif tok == "{":
                self.fail("unbalanced braces: unexpected '{'", line)
            else:
                self.fail(f"expected OFFSET, CHANNELS, JOINT, End Site or '}}' in joint {name!r}, "
                          f"got {tok!r}", line)

    def open_joint(self, parent: int, kw_line: int):
        name, line = self.next("a joint name")
        if not name or line != kw_line:
            self.fail("expected a joint name", kw_line)
        self.open_brace(name)
        entry = [name, parent, None, (), False]
        self.joints.append(entry)
        return [len(self.joints) - 1, entry, 0]

    def need_offset(self, entry, line):
        if entry[2] is None:
            self.fail(f"expected OFFSET in joint {entry[0]!r}", line)

    def open_brace(self, name):
        tok, line = self.next(f"'{{' opening joint {name!r}")
        if tok != "{":
            self.fail(f"expected '{{' after {name!r}, got {tok!r}", line)

    def offset(self, line):
        values = self.rest_of_line(line)
        if len(values) != 3:
            self.fail(f"expected OFFSET with 3 numbers, got {len(values)}", line)
        return tuple(number(v, self.name, line, "an OFFSET number") for v in values)

    def channels(self, line):
        words = self.rest_of_line(line)
        if not words or not _INT.fullmatch(words[0]):
            self.fail("expected CHANNELS <count> <names...>", line)
        count = int(words[0])
        names = words[1:]
        if len(names) != count:
            self.fail(f"CHANNELS {count} lists {len(names)} channel names", line)
        out = []
        for c in names:
            canon = _CHANNELS.get(c.lower())
            if canon is None:
                self.fail(f"unknown channel {c!r} (expected one of {', '.join(CHANNEL_NAMES)})",
                          line)
            if canon in out:
                self.fail(f"channel {canon} listed twice", line)
            out.append(canon)
        return tuple(out)

    def end_site(self, parent, parent_name, nth, line):
        name = f"{parent_name}_End" if nth == 1 else f"{parent_name}_End{nth}"
        self.open_brace("End Site")
        tok, oline = self.next("OFFSET in End Site")
        if tok.upper() != "OFFSET":
            self.fail(f"expected OFFSET in End Site, got {tok!r}", oline)
        offset = self.offset(oline)
        tok, cline = self.next("'}' closing End Site")
        if tok != "}":
            self.fail(f"expected '}}' closing End Site, got {tok!r}", cline)
        self.joints.append([name, parent, offset, (), True])


# -- writing -----------------------------------------------------------------

def dumps(motion: Motion, precision: int | str | None = AUTO) -> str:
    """The BVH text of ``motion``; channel values with ``precision`` decimals
    (default ``AUTO``: enough that a round trip stays within 1e-9 of the figure's size,
    :func:`channel_decimals`; ``None``: shortest exact ``repr``). OFFSETs and Frame Time are written
    exactly (``repr``), so the hierarchy and the rate survive a round trip."""
    buf = io.StringIO()
    write(motion, buf, precision)
    return buf.getvalue()


def write(motion: Motion, target, precision: int | str | None = AUTO) -> None:
    """Write ``motion`` to a path or a text/binary file object."""
    with binary_target(target) as (fp, name):
        w = Writer(fp, motion, motion.frame_count, precision, name)
        w.write(motion)
        w.finish()


def _num(x: float) -> str:
    return repr(float(x))


def _frame_time_text(seconds: float) -> str:
    """The shortest text that reads back as ``seconds``: its repr, unless the reader would
    take that for 1/N (``formats._text.frame_time``: 0.3333 is 1/3 to four digits); then
    17 digits, which do not round any other 1/N."""
    text = repr(float(seconds))
    return text if exact_frame_time(text) == seconds else f"{float(seconds):.17g}"


class Writer(ChunkWriter):
    """BVH frames a chunk at a time (:class:`formats._source.ChunkWriter`): ``motion`` gives
    the hierarchy and Frame Time; ``frames`` the count (None: ``Frames:`` is patched)."""

    def __init__(self, fp, motion: Motion, frames: int | None = None, precision: int | str | None = AUTO,
                 name: str | None = None):
        super().__init__(fp, frames, name)
        skel = self.skeleton = motion.skeleton
        self.precision = channel_decimals(skel) if precision == AUTO else precision
        self.sink = TextSink(fp)
        if not math.isfinite(motion.frame_time) or motion.frame_time < 0:
            raise FormatError(f"cannot write Frame Time {motion.frame_time!r}", name)
        out = ["HIERARCHY\n"]
        kids = skel.children
        name_of = name
        for j in skel.joints:
            jn = j.name
            if not jn or jn != jn.strip() or "\n" in jn or "\r" in jn or jn.endswith("{"):
                raise FormatError(f"joint name {jn!r} cannot be written to BVH", name_of)

        # Depth first, iteratively (no recursion limit). The joints' channels are
        # written in that order, which is the joint order of any skeleton read from
        # a file; other orders have their columns permuted to match.
        order: list[int] = []
        stack = [(r, 0, False) for r in reversed(skel.roots)]
        while stack:
            i, depth, closing = stack.pop()
            pad = "\t" * min(depth, MAX_INDENT)
            if closing:
                out.append(f"{pad}}}\n")
                continue
            j = skel.joints[i]
            off = " ".join(_num(v) for v in j.offset)
            if j.end_site:
                if j.parent < 0 or kids[i] or j.channels:
                    raise FormatError(f"End Site {j.name!r} must be a leaf without channels "
                                      "under a joint", name_of)
                out.append(f"{pad}End Site\n{pad}{{\n{pad}\tOFFSET {off}\n{pad}}}\n")
                continue
            order.append(i)
            kw = "ROOT" if j.parent < 0 else "JOINT"
            out.append(f"{pad}{kw} {j.name}\n{pad}{{\n{pad}\tOFFSET {off}\n")
            if j.channels:
                out.append(f"{pad}\tCHANNELS {len(j.channels)} {' '.join(j.channels)}\n")
            stack.append((i, depth, True))
            stack.extend((k, depth + 1, False) for k in reversed(kids[i]))
        self.cols = None
        if order != sorted(order):
            starts = skel.channel_starts
            self.cols = [c for i in order for c in range(starts[i], starts[i + 1])]
        self._check(motion)  # before anything is written, as for a whole take
        out.append(f"MOTION\nFrames: {COUNT}\nFrame Time: {_frame_time_text(motion.frame_time)}\n")
        self.write_header("".join(out))

    def _check(self, motion: Motion) -> np.ndarray:
        count = self.skeleton.channel_count
        channels = np.asarray(motion.channels, dtype=np.float64)
        if channels.ndim != 2 or channels.shape[1] != count:
            raise FormatError(f"channels must be (frames, {count}), got {channels.shape}", self.name)
        if not np.isfinite(channels).all():
            raise FormatError("cannot write non-finite channel values to BVH", self.name)
        return channels

    def write(self, motion: Motion) -> None:
        channels = self._check(motion)
        if self.cols is not None:
            channels = channels[:, self.cols]
        write_rows(self.sink, channels, self.precision)
        self.done += len(channels)


#: decimals of a written angle (degrees): 5e-10 degrees moves the end of a chain of twenty
#: bones by less than 2e-10 of its length
ANGLE_DECIMALS = 9


def channel_decimals(skel: Skeleton) -> int:
    """The decimals ``AUTO`` writes: what keeps position channels within 1e-9 of the
    skeleton's size at rest (``formats._text.decimals_for``), and angles to ``ANGLE_DECIMALS``."""
    rest = np.zeros((len(skel), 3))
    for i, j in enumerate(skel.joints):
        rest[i] = rest[j.parent] + skel.offsets[i] if j.parent >= 0 else skel.offsets[i]
    size = float(np.linalg.norm(rest.max(axis=0) - rest.min(axis=0))) if len(skel) else 0.0
    return max(ANGLE_DECIMALS, decimals_for(size))


class Bvh(Format):
    """A BVH file (a path, or a binary or text file object) as ``formats.File`` reads it:
    ``read()`` the whole take (:func:`read`), ``header()`` the header alone (no frame data
    read), ``chunks(size)`` Motions of up to ``size`` frames read in bounded memory (errors
    in the data, and a frame count short of ``Frames:``, raised when reading reaches them;
    a file opened here is closed when the iteration ends). ``partial=yes``: read whole."""

    def read(self) -> Motion:
        return read(self.source, self.name, **self.options)

    def read_header(self) -> Header:
        """The file's :class:`Header` (skeleton, rate, declared frame count); no frame data
        read. BVH files declare no units; their axes are the format's convention, Y up, +Z
        forward."""
        if self.partial:
            return super().read_header()
        fp, close = open_binary(self.source)
        try:
            skel, frame_time, declared, _ = _Header(fp, self.name).parse()
        finally:
            if close:
                fp.close()
        return _declared(skel, frame_time, declared)

    def chunks(self, size: int):
        if self.partial:
            return super().chunks(size)
        if size < 1:
            raise ValueError("a chunk holds at least 1 frame")
        return self._chunks(size)

    def _chunks(self, size: int):
        fp, close = open_binary(self.source)
        try:
            skel, frame_time, declared, line = _Header(fp, self.name).parse()
        except BaseException:
            if close:
                fp.close()
            raise
        self._heard(_declared(skel, frame_time, declared))
        blocks = _frame_blocks(fp, close, skel, declared, self.name, line + 1, size, use_kernel(_size(fp)))
        empty = True
        try:
            for block in blocks:
                empty = False
                yield _motion(skel, block, frame_time)
        finally:
            blocks.close()
        if empty:
            yield _motion(skel, np.zeros((0, skel.channel_count)), frame_time)

    write = staticmethod(write)
    Writer = Writer
