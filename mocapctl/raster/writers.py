"""Where frames go: mp4 (H.264, yuv420p), GIF, one PNG, a folder of PNGs;
and the background thread that encodes while the next frame is drawn.

Writers take a file name (the temporary one from ``mocapctl.files``) and
frames as ``(H, W, 3)`` uint8 arrays: ``append(frame)``, ``close()``,
``abort()`` (stop now, the file will be thrown away).

Video goes through the ffmpeg binary imageio-ffmpeg bundles (nothing to install
but the wheel), fed raw frames on its stdin; the encoder process starts on the
caller's thread, and its stderr goes to a log our messages quote.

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

from mocapctl.files import temporary_folder
from mocapctl.raster.errors import EncoderError
from mocapctl.signals import held as signals_held

# x264 options: browsers need yuv420p; "veryfast" is ~2x "medium" at a slightly larger file.
X264_PRESET = "veryfast"
X264_QUALITY = 7  # imageio's 0..10 scale, 7 -> crf 15 (our frames are flat colours: small files anyway)
# GIF: one palette for the whole clip, made from sample frames before encoding starts
# (palettegen over every frame would make ffmpeg hold the whole clip), one entry kept for
# transparency: the encoder then stores only the rectangle that changed and, inside it,
# pixels unchanged from the frame before as transparent. Our frames are flat colours, a
# sky gradient and a checkered ground: 255 colours hold them without dithering.
GIF_PALETTE = "palettegen=max_colors=256:stats_mode=full:reserve_transparent=1"
GIF_USE = "paletteuse=dither=none:diff_mode=rectangle"


class _Ffmpeg:
    """An ffmpeg process fed raw frames on its stdin, its stderr in a log file of its own that
    only our messages quote (its last line): nothing of ffmpeg's reaches our stderr (a full
    disk made it print seven lines before our one). Started on the caller's (main) thread:
    forking from a thread other than the main one while numba's TBB threading layer is up
    leaves TBB in an undefined state in the child, and numba says so on stderr."""

    path: str
    frames: int

    def _start(self, cmd: list[str]) -> None:
        import subprocess

        self._proc = None
        self._tmp = temporary_folder("ffmpeg")
        self._log = open(os.path.join(self._tmp.name, "ffmpeg.log"), "w+b")  # noqa: SIM115 - closed in _done()
        try:
            with signals_held():
                self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                              stderr=self._log, start_new_session=True)
        except BaseException:
            self.abort()
            raise

    def append(self, frame: np.ndarray) -> None:
        try:
            self._proc.stdin.write(np.ascontiguousarray(frame, np.uint8).data)
        except OSError:  # the pipe to ffmpeg broke: ffmpeg stopped, say why
            self._proc.wait()
            raise EncoderError(f"{self.path}: the encoder (ffmpeg) stopped after {self.frames} frames "
                               f"({self._error()}){_disk_note(self.path)}") from None
        self.frames += 1

    def _error(self) -> str:
        """ffmpeg's last line (cut short), else its exit status."""
        self._log.seek(0)
        return _last_line(self._log.read())[:60] or f"exit status {self._proc.returncode}"

    def close(self) -> None:
        try:
            with contextlib.suppress(BrokenPipeError):
                self._proc.stdin.close()
            if self._proc.wait() != 0:
                raise EncoderError(f"{self.path}: the encoder (ffmpeg) failed ({self._error()})"
                                   f"{_disk_note(self.path)}")
        finally:
            self._done()
        verify_video(self.path, self.frames)

    def abort(self) -> None:
        if self._proc is not None:
            self._proc.kill()
            with contextlib.suppress(OSError, ValueError):
                self._proc.stdin.close()
            self._proc.wait()
        self._done()

    def _done(self) -> None:
        self._log.close()
        self._tmp.cleanup()


class VideoWriter(_Ffmpeg):
    """mp4: libx264, yuv420p, +faststart; the command imageio-ffmpeg's ``write_frames`` ran
    for imageio's FFMPEG plugin (the same bytes: quality 7 is crf 15), run here so that
    ffmpeg's stderr goes to its log (GIF: :class:`GifWriter`)."""

    def __init__(self, path: str, fps: float, kind: str = "mp4", size=None, preset: str = X264_PRESET):
        from fractions import Fraction

        import imageio_ffmpeg

        self.path = path
        self.frames = 0
        if size is None:
            raise ValueError("a video writer needs the frame size")
        if kind != "mp4":
            raise ValueError(f"unknown video kind {kind!r}")
        # sizes are even (checked by the caller): no rescaling
        w, h = int(size[0]), int(size[1])
        rate = str(Fraction(float(fps)).limit_denominator())
        crf = int((1 - X264_QUALITY / 10.0) * 51)
        self._start([imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-f", "rawvideo", "-vcodec", "rawvideo",
                     "-s", f"{w}x{h}", "-pix_fmt", "rgb24", "-r", rate, "-i", "-", "-an",
                     "-vcodec", "libx264", "-pix_fmt", "yuv420p", "-crf", str(crf), "-v", "error",
                     "-preset", preset, "-movflags", "+faststart", path])


class GifWriter(_Ffmpeg):
    """An animated GIF (looping) with one palette, made from ``samples`` (a few rendered
    frames spread over the clip), then every frame mapped onto it by ffmpeg.

    Both ffmpeg processes start here, on the caller's thread (see :class:`_Ffmpeg`).
    """

    def __init__(self, path: str, fps: float, size, samples):
        import subprocess
        from fractions import Fraction

        import imageio_ffmpeg

        w, h = int(size[0]), int(size[1])
        self.path = path
        self.frames = 0
        exe = imageio_ffmpeg.get_ffmpeg_exe()
        rate = str(Fraction(float(fps)).limit_denominator(1000))
        raw = ["-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}"]
        self._palette_dir = temporary_folder("gif")
        palette = os.path.join(self._palette_dir.name, "palette.png")
        pal = subprocess.run([exe, "-hide_banner", "-loglevel", "error", *raw, "-i", "-",
                              "-vf", GIF_PALETTE, "-frames:v", "1", "-y", palette],
                             input=b"".join(np.ascontiguousarray(f, np.uint8).tobytes() for f in samples),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
        if pal.returncode != 0:
            self._palette_dir.cleanup()
            why = _last_line(pal.stderr)[:60]
            raise EncoderError(f"{path}: the encoder (ffmpeg) could not make the GIF's palette "
                               f"(exit status {pal.returncode}{': ' + why if why else ''}){_disk_note(path)}")
        self._start([exe, "-hide_banner", "-loglevel", "error", *raw, "-r", rate, "-i", "-", "-i", palette,
                     "-lavfi", f"[0:v][1:v]{GIF_USE}", "-loop", "0", "-f", "gif", "-y", path])

    def _done(self) -> None:
        super()._done()
        self._palette_dir.cleanup()


def _last_line(text: bytes) -> str:
    """ffmpeg's last message, without the ``[out#0/mp4 @ 0x55...]`` of the part that said it."""
    import re

    lines = [line for line in text.decode("utf-8", "replace").strip().splitlines()
             if line.strip() and not line.strip().startswith("Last message repeated")]
    return re.sub(r"^\[[^\]]*\]\s*", "", lines[-1].strip()) if lines else ""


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
        try:
            self._free: queue.Queue = queue.Queue()
            for _ in range(buffers):
                self._free.put(np.empty(shape, np.uint8))
            self._todo: queue.Queue = queue.Queue()
            self.error: BaseException | None = None
            self.written = 0
            self._thread = threading.Thread(target=self._run, name="mocapctl-encoder", daemon=True)
            self._thread.start()
        except BaseException:
            writer.abort()  # its process is running already
            raise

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
