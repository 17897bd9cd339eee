"""Where frames go: mp4 (H.264, yuv420p), GIF, one PNG, a folder of PNGs;
and the background thread that encodes while the next frame is drawn.

Writers take a file name (the temporary one from ``mocapctl.files``) and
frames as ``(H, W, 3)`` uint8 arrays: ``append(frame)``, ``close()``,
``abort()`` (stop now, the file will be thrown away).

Video goes through imageio v3's FFMPEG plugin, i.e. imageio-ffmpeg and the
ffmpeg binary it bundles (nothing to install but the wheel).
"""

from __future__ import annotations

import contextlib
import os
import queue
import signal
import threading

import numpy as np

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


class VideoWriter:
    """mp4 (libx264, yuv420p, +faststart) through imageio-ffmpeg's ``write_frames``, which
    streams frames to the ffmpeg it bundles (GIF: :class:`GifWriter`).

    The ffmpeg process starts here, in the constructor: on the caller's (main) thread,
    never from the encoder thread at the first frame. Forking from a thread other than
    the main one while numba's TBB threading layer is up leaves TBB in an undefined
    state in the child, and numba says so on stderr.
    """

    def __init__(self, path: str, fps: float, kind: str = "mp4", size=None, preset: str = X264_PRESET):
        import imageio_ffmpeg

        if size is None:
            raise ValueError("a video writer needs the frame size")
        size = (int(size[0]), int(size[1]))
        if kind == "mp4":
            # what imageio's FFMPEG plugin passed (the same bytes); sizes are even (checked by
            # the caller): no rescaling by imageio-ffmpeg
            self._gen = imageio_ffmpeg.write_frames(
                path, size, pix_fmt_in="rgb24", pix_fmt_out="yuv420p", fps=float(fps), codec="libx264",
                quality=X264_QUALITY, macro_block_size=2, ffmpeg_log_level="error",
                output_params=["-preset", preset, "-movflags", "+faststart"])
        else:
            raise ValueError(f"unknown video kind {kind!r}")
        try:
            with signals_held():
                self._gen.send(None)  # starts ffmpeg
        except BaseException:
            self.abort()  # a signal while it started: it stops before the output is removed
            raise

    def append(self, frame: np.ndarray) -> None:
        self._gen.send(np.ascontiguousarray(frame))

    def close(self) -> None:
        self._gen.close()

    def abort(self) -> None:
        with contextlib.suppress(OSError, RuntimeError, ValueError):
            self.close()


class GifWriter:
    """An animated GIF (looping) with one palette, made from ``samples`` (a few rendered
    frames spread over the clip), then every frame mapped onto it by ffmpeg.

    Both ffmpeg processes start here, on the caller's thread (see :class:`VideoWriter`).
    """

    def __init__(self, path: str, fps: float, size, samples):
        import subprocess
        import tempfile
        from fractions import Fraction

        import imageio_ffmpeg

        w, h = int(size[0]), int(size[1])
        self._exe = imageio_ffmpeg.get_ffmpeg_exe()
        rate = str(Fraction(float(fps)).limit_denominator(1000))
        raw = ["-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}"]
        self._tmp = tempfile.TemporaryDirectory(prefix="mocapctl-gif-")
        palette = os.path.join(self._tmp.name, "palette.png")
        self._log = open(os.path.join(self._tmp.name, "ffmpeg.log"), "w+b")  # noqa: SIM115 - closed in close()
        pal = subprocess.run([self._exe, "-hide_banner", "-loglevel", "error", *raw, "-i", "-",
                              "-vf", GIF_PALETTE, "-frames:v", "1", "-y", palette],
                             input=b"".join(np.ascontiguousarray(f, np.uint8).tobytes() for f in samples),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
        if pal.returncode != 0:
            self._log.close()
            self._tmp.cleanup()
            raise OSError(f"ffmpeg could not make the GIF's palette: {_last_line(pal.stderr)}")
        self._proc = None
        try:
            with signals_held():
                self._proc = subprocess.Popen(
                    [self._exe, "-hide_banner", "-loglevel", "error", *raw, "-r", rate, "-i", "-", "-i", palette,
                     "-lavfi", f"[0:v][1:v]{GIF_USE}", "-loop", "0", "-f", "gif", "-y", path],
                    stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=self._log, start_new_session=True)
        except BaseException:
            self.abort()
            raise

    def append(self, frame: np.ndarray) -> None:
        try:
            self._proc.stdin.write(np.ascontiguousarray(frame, np.uint8).data)
        except BrokenPipeError:
            self._proc.wait()
            raise OSError(f"ffmpeg stopped writing the GIF: {self._error()}") from None

    def _error(self) -> str:
        self._log.seek(0)
        return _last_line(self._log.read()) or f"exit status {self._proc.returncode}"

    def close(self) -> None:
        try:
            with contextlib.suppress(BrokenPipeError):
                self._proc.stdin.close()
            if self._proc.wait() != 0:
                raise OSError(f"ffmpeg failed to write the GIF: {self._error()}")
        finally:
            self._log.close()
            self._tmp.cleanup()

    def abort(self) -> None:
        if self._proc is not None:
            self._proc.kill()
            with contextlib.suppress(OSError, ValueError):
                self._proc.stdin.close()
            self._proc.wait()
        self._log.close()
        self._tmp.cleanup()


@contextlib.contextmanager
def signals_held():
    """SIGINT and SIGTERM held back (on the main thread) while an encoder process starts:
    one that comes then is raised just after, when the process can be stopped, not while
    it is half started (it would outlive us and write its file after ours was removed)."""
    held = (threading.current_thread() is threading.main_thread() and hasattr(signal, "pthread_sigmask"))
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM}) if held else None
    try:
        yield
    finally:
        if held:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _last_line(text: bytes) -> str:
    lines = text.decode("utf-8", "replace").strip().splitlines()
    return lines[-1] if lines else ""


class PngSequenceWriter:
    """``frame_000000.png``, ``frame_000001.png`` ... in a folder."""

    PATTERN = "frame_{:06d}.png"

    def __init__(self, folder: str):
        self.folder = folder
        self.count = 0

    def append(self, frame: np.ndarray) -> None:
        import imageio.v3 as iio

        iio.imwrite(os.path.join(self.folder, self.PATTERN.format(self.count)), frame,
                    extension=".png", compress_level=3)
        self.count += 1

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass


def write_png(path: str, frame: np.ndarray) -> None:
    import imageio.v3 as iio

    iio.imwrite(path, frame, extension=".png")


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
