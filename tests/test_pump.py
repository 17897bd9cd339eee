"""The one path from a device to a stream (``hal.pump``): ``pump(device, sink, stop)``,
and ``record(frame)``, the one Frame -> record, which capture, serve and view share."""

import io

import numpy as np
import orjson
import pytest

import hal
from formats.stream import StreamReader, StreamWriter
from hal.device import Device, Frame, Header, Option
from hal.errors import DeviceError
from hal.pump import pump, record


class Sink:
    """An in-memory sink: the records written, and the end it was given."""

    def __init__(self):
        self.records: list[dict] = []
        self.ended: tuple[str, dict] | None = None

    def write(self, rec: dict) -> None:
        assert self.ended is None, "a record after the end"
        self.records.append(dict(rec))

    def end(self, reason: str, **extra) -> None:
        self.ended = (reason, extra)


class Markers(Device):
    """One marker at (i, i, i); ``fail_at``: raise there; ``said``: the source's own end."""

    scheme = "markers"
    kind = "optical"
    options = (Option("frames", int, 5, "frames", minimum=0),
               Option("fail_at", int, None, "frame to fail at"),
               Option("said", str, None, "the source's end reason"))

    def _open(self):
        return Header(kind=self.kind, frame_rate=10.0, frame_count=self.settings["frames"], markers=["m"])

    def _frames(self, start):
        for i in range(self.settings["frames"]):
            if i == self.settings["fail_at"]:
                raise DeviceError("markers: the source failed")
            yield None, np.full((1, 3), float(i))
        if self.settings["said"]:
            self._end_source(self.settings["said"], "the source says so")


def test_every_frame_becomes_a_record_and_the_take_ends_complete():
    sink = Sink()
    with hal.open("synth:walk?frames=6&rate=50") as dev:
        assert pump(dev, sink) == "complete"
    assert [r["index"] for r in sink.records] == list(range(6))
    assert [r["time"] for r in sink.records] == [i / 50 for i in range(6)]
    assert all(r["channels"].shape == (57,) and "positions" not in r for r in sink.records)
    assert sink.ended == ("complete", {})  # not realtime, not live: no "dropped"


def test_into_a_stream_writer_it_writes_a_whole_stream():
    buf = io.BytesIO()
    with hal.open("synth:walk?frames=4") as dev:
        pump(dev, StreamWriter(buf, dev.header()))
    lines = [orjson.loads(line) for line in buf.getvalue().splitlines()]
    assert [r["type"] for r in lines] == ["header", "frame", "frame", "frame", "frame", "end"]
    assert lines[-1] == {"type": "end", "frames": 4, "reason": "complete"}
    reader = StreamReader(io.BytesIO(buf.getvalue()))
    assert len(list(reader)) == 4 and reader.end_reason == "complete"


def test_a_stop_before_the_first_frame_starts_no_capture():
    sink = Sink()
    dev = Markers("")
    assert pump(dev, sink, lambda: "interrupted") == "interrupted"
    assert sink.records == [] and sink.ended == ("interrupted", {})
    assert dev.frames_delivered == 0


def test_a_stop_after_a_frame_ends_with_its_reason_and_releases_the_capture():
    sink = Sink()
    dev = Markers("", frames=100)
    assert pump(dev, sink, lambda: "stopped" if len(sink.records) >= 3 else None) == "stopped"
    assert [r["positions"][0, 0] for r in sink.records] == [0.0, 1.0, 2.0]
    assert sink.ended == ("stopped", {})
    assert not dev.running  # the capture was closed, not left open
    assert pump(dev, Sink()) == "complete"  # so the device captures again


def test_a_frame_limit_ends_stopped_and_a_source_that_says_how_it_ended_gives_its_detail():
    sink = Sink()
    assert pump(Markers("", limit=2), sink) == "stopped" and len(sink.records) == 2
    sink = Sink()
    assert pump(Markers("", frames=2, said="stopped"), sink) == "stopped"
    assert sink.ended == ("stopped", {"detail": "the source says so"})


def test_a_realtime_capture_ends_saying_how_many_frames_it_dropped():
    sink = Sink()
    with hal.open("synth:walk?frames=3&rate=100&realtime=true") as dev:
        pump(dev, sink)
    assert sink.ended == ("complete", {"dropped": dev.frames_dropped})  # 0 unless the machine lagged
    assert len(sink.records) + dev.frames_dropped == 3
    assert all(r["wall"] > 0 and r["latency"] >= 0 for r in sink.records)  # realtime: the clock keys


def test_an_error_is_raised_and_the_sink_gets_no_end():
    sink = Sink()
    dev = Markers("", fail_at=2)
    with pytest.raises(DeviceError, match="the source failed"):
        pump(dev, sink)
    assert len(sink.records) == 2 and sink.ended is None and not dev.running


def test_a_sink_that_fails_releases_the_capture():
    class Full(Sink):
        def write(self, rec):
            raise BrokenPipeError("the reader left")

    dev = Markers("")
    with pytest.raises(BrokenPipeError):
        pump(dev, Full())
    assert not dev.running and dev.end_reason == "stopped"


def test_a_record_keeps_what_the_device_knows_and_a_writer_numbers_frames_its_own_way():
    frame = Frame(7, 0.5, np.array([1.0, 2.0]), np.array([[0.0, 1.0, np.nan]]), wall=1000.25,
                  latency=0.002, source_index=41)
    rec = record(frame)
    assert list(rec) == ["time", "channels", "positions", "wall", "latency", "source_index", "index"]
    assert (rec["index"], rec["source_index"], rec["wall"], rec["latency"]) == (7, 41, 1000.25, 0.002)
    assert list(record(Frame(0, 0.0, np.zeros(2)))) == ["time", "channels", "index"]
    buf = io.BytesIO()
    from formats.model import Header

    writer = StreamWriter(buf, Header(kind="optical", frame_rate=10.0, markers=["m"]))
    writer.write(record(Frame(7, 0.5, positions=np.array([[0.0, 1.0, np.nan]]))))
    line = orjson.loads(buf.getvalue().splitlines()[1])
    assert line == {"type": "frame", "index": 0, "time": 0.5, "positions": [None]}  # the stream's index
