"""Where frames go: mp4 (H.264, yuv420p), GIF, one PNG, a folder of PNGs;
and the background thread that encodes while the next frame is drawn.

Writers take a file name (the temporary one from ``mocapctl.files``) and
frames as ``(H, W, 3)`` uint8 arrays: ``append(frame)``, ``close()``,
``abort()`` (stop now, the file will be thrown away).

Video goes through imageio v3's FFMPEG plugin, i.e. imageio-ffmpeg and the
ffmpeg binary it bundles (nothing to install but the wheel).

Nothing is trusted: ``close()`` raises :class:`EncoderError` when ffmpeg
exited non-zero or the file it wrote does not open or holds another number
of frames than were sent (:func:`verify_video`); PNGs are encoded in memory
and written with plain writes, each file's size checked. So the caller
(``mocapctl.files.atomic_path``) publishes only a complete output.
"""

from __future__ import annotations

import contextlib
import os
import queue
import threading

import numpy as np

from mocapctl.raster.errors import EncoderError

# x264 options: browsers need yuv420p; "veryfast" is ~2x "medium" at a slightly larger file.
X264_PRESET = "veryfast"
X264_QUALITY = 7  # imageio's 0..10 scale, 7 -> crf 15 (our frames are flat colours: small files anyway)
GIF_FILTER = ("split[a][b];[a]palettegen=stats_mode=single:reserve_transparent=0[p];"
              "[b][p]paletteuse=new=1:dither=bayer:bayer_scale=3")


class VideoWriter:
    """mp4 (libx264, yuv420p, +faststart) through imageio v3's FFMPEG plugin, or GIF
    (a palette per frame) through imageio-ffmpeg's ``write_frames`` (imageio's
    FFMPEG plugin refuses ``.gif`` names); both stream frames to the bundled ffmpeg.
    """

    def __init__(self, path: str, fps: float, kind: str = "mp4", size=None, preset: str = X264_PRESET):
        self._file = self._gen = self._process = None
        self.path = path
        self.frames = 0
        if kind == "mp4":
            import imageio.v3 as iio

            self._file = iio.imopen(path, "w", plugin="FFMPEG", legacy_mode=True)
            # sizes are even (checked by the caller): no rescaling by imageio-ffmpeg
            self._writer = self._file.legacy_get_writer(
                fps=float(fps), codec="libx264", pixelformat="yuv420p", quality=X264_QUALITY,
                macro_block_size=2, ffmpeg_log_level="error",
                output_params=["-preset", preset, "-movflags", "+faststart"])
        elif kind == "gif":
            import imageio_ffmpeg
            from fractions import Fraction

            if size is None:
                raise ValueError("a GIF writer needs the frame size")
            self._gen = imageio_ffmpeg.write_frames(
                path, (int(size[0]), int(size[1])), fps=Fraction(float(fps)).limit_denominator(1000),
                codec="gif", pix_fmt_out="pal8", quality=None, macro_block_size=2,
                ffmpeg_log_level="error", output_params=["-filter_complex", GIF_FILTER, "-loop", "0"])
            self._gen.send(None)
            self._ffmpeg  # noqa: B018 - the process, while the generator still holds it
        else:
            raise ValueError(f"unknown video kind {kind!r}")

    def append(self, frame: np.ndarray) -> None:
        try:
            if self._gen is not None:
                self._gen.send(frame)
            else:
                self._writer.append_data(frame)
        except OSError as e:  # the pipe to ffmpeg broke: ffmpeg stopped, say why
            self._stopped(e)
        self.frames += 1
        self._ffmpeg  # noqa: B018 - taken while the generator is alive (it dies with an error)

    @property
    def _ffmpeg(self):
        if self._process is None:
            self._process = _ffmpeg_process(self._gen if self._gen is not None
                                            else getattr(self._writer, "_write_gen", None))
        return self._process

    def close(self) -> None:
        try:
            if self._gen is not None:
                self._gen.close()
            else:
                self._writer.close()
                self._file.close()
        except OSError as e:
            self._stopped(e)
        status = None if self._ffmpeg is None else self._ffmpeg.poll()
        if status:
            raise EncoderError(f"{self.path}: the encoder (ffmpeg) failed, exit status {status}"
                               f"{_disk_note(self.path)}")
        verify_video(self.path, self.frames)

    def _stopped(self, error: OSError):
        status = None
        if self._ffmpeg is not None:
            with contextlib.suppress(Exception):
                status = self._ffmpeg.wait(timeout=10)
        how = f"exit status {status}" if status is not None else type(error).__name__
        raise EncoderError(f"{self.path}: the encoder (ffmpeg) stopped after {self.frames} frames "
                           f"({how}){_disk_note(self.path)}") from None

    def abort(self) -> None:
        with contextlib.suppress(OSError, RuntimeError, ValueError):
            if self._gen is not None:
                self._gen.close()
            else:
                self._writer.close()
                self._file.close()


def _ffmpeg_process(gen):
    """The ffmpeg process (``subprocess.Popen``) behind an imageio-ffmpeg ``write_frames``
    generator, for its exit status (imageio-ffmpeg never checks it), or None."""
    frame = getattr(gen, "gi_frame", None)
    return None if frame is None else frame.f_locals.get("p")


def _disk_note(path: str) -> str:
    """"; the disk is full" when the folder of ``path`` has (almost) no space left, else ""."""
    try:
        st = os.statvfs(os.path.dirname(os.path.abspath(path)))
    except OSError:
        return ""
    free = st.f_bavail * st.f_frsize
    return f"; the disk is full ({free // 1024} KiB free)" if free < (1 << 20) else ""


def verify_video(path: str, frames: int) -> None:
    """Raise :class:`EncoderError` unless ``path`` opens as a video of ``frames`` frames
    (counted by ffmpeg without decoding: a copy into the null muxer)."""
    import imageio_ffmpeg

    try:
        found, _ = imageio_ffmpeg.count_frames_and_secs(path)
    except Exception as e:  # noqa: BLE001 - whatever ffmpeg says, the file is not a video
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise EncoderError(f"{path}: the encoder's output does not open as a video "
                           f"({first[:60]}){_disk_note(path)}") from None
    if found != frames:
        raise EncoderError(f"{path}: the encoder wrote {found} frames of {frames}{_disk_note(path)}")


def _write_checked(path: str, data: bytes) -> None:
    """Write ``data`` to ``path`` and check the size that landed (a plain OSError names the file)."""
    try:
        with open(path, "wb") as fp:
            fp.write(data)
    except OSError as e:
        if e.filename is None:  # a failed flush at close names no file
            e.filename = path
        raise
    if os.path.getsize(path) != len(data):
        raise EncoderError(f"{path}: {os.path.getsize(path)} bytes written of {len(data)}{_disk_note(path)}")


def _png_bytes(frame: np.ndarray, **kw) -> bytes:
    import imageio.v3 as iio

    return iio.imwrite("<bytes>", frame, extension=".png", **kw)


class PngSequenceWriter:
    """``frame_000000.png``, ``frame_000001.png`` ... in a folder."""

    PATTERN = "frame_{:06d}.png"

    def __init__(self, folder: str):
        self.folder = folder
        self.count = 0

    def append(self, frame: np.ndarray) -> None:
        # encoded in memory, then one plain write: a full disk is an OSError naming the file
        # (imageio writing the file itself reports it again from a finalizer, with a traceback)
        _write_checked(os.path.join(self.folder, self.PATTERN.format(self.count)),
                       _png_bytes(frame, compress_level=3))
        self.count += 1

    def close(self) -> None:
        names = sorted(n for n in os.listdir(self.folder) if n.startswith("frame_"))
        if len(names) != self.count:
            raise EncoderError(f"{self.folder}: {len(names)} PNG files of {self.count}")

    def abort(self) -> None:
        pass


def write_png(path: str, frame: np.ndarray) -> None:
    _write_checked(path, _png_bytes(frame))


class EncoderThread:
    """Encode frames in a background thread while the caller draws the next one.

    A fixed pool of frame buffers circulates: ``buffer()`` hands out a free one
    (waiting while all are queued or being encoded), ``submit(buf)`` queues it
    for the writer, which gives it back once written. So memory is bounded by
    the pool, however long the take. An error in the writer is raised in the
    caller at the next ``buffer()``/``close()``.
    """

    def __init__(self, writer, shape, buffers: int = 4):
        self.writer = writer
        self._free: queue.Queue = queue.Queue()
        for _ in range(buffers):
            self._free.put(np.empty(shape, np.uint8))
        self._todo: queue.Queue = queue.Queue()
        self.error: BaseException | None = None
        self.written = 0
        self._thread = threading.Thread(target=self._run, name="mocapctl-encoder", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            buf = self._todo.get()
            if buf is None:
                return
            try:
                if self.error is None:
                    self.writer.append(buf)
                    self.written += 1
            except BaseException as e:  # noqa: BLE001 - handed to the drawing thread, raised there
                self.error = e
            finally:
                self._free.put(buf)

    def _check(self) -> None:
        if self.error is not None:
            raise self.error

    def buffer(self) -> np.ndarray:
        while True:
            self._check()
            try:
                return self._free.get(timeout=0.1)
            except queue.Empty:
                continue

    def submit(self, buf: np.ndarray) -> None:
        self._check()
        self._todo.put(buf)

    def close(self) -> None:
        """Wait for every queued frame to be written, then close the writer."""
        self._todo.put(None)
        self._thread.join()
        self._check()
        self.writer.close()

    def abort(self) -> None:
        """Stop without caring for the output (an error or Ctrl-C: the file is discarded)."""
        self.error = self.error or RuntimeError("aborted")
        self._todo.put(None)
        self._thread.join()
        self.writer.abort()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False
