"""The HAL: the device interface (the paper's IMoCapDevice), its options and buffer, the
registry, the synth driver. The realtime schedule (``hal.pacing``) is tests/test_realtime.py."""

import io
import threading

import numpy as np
import orjson
import pytest

import hal
from hal.buffer import CaptureBuffer
from hal.device import Device, Header, Option  # the driver API, as a plug-in imports it (docs/hal.md)
from hal.errors import DeviceError, NotSupportedError
from hal.options import COMMON_OPTIONS, parse_options
from formats.errors import MissingLibraryError
from hal.registry import parse_uri
from hal.skeletons import REST_HEIGHT, human23


# ------------------------------------------------------------------ the skeleton

def test_human23_has_the_papers_23_markers_in_fig9_order():
    skel = human23()
    assert len(skel) == 23
    assert skel.names[:5] == ["Hips", "LeftHip", "LeftKnee", "LeftAnkle", "LeftAnkle_End"]
    assert sum(j.end_site for j in skel.joints) == 5
    assert skel.joints[0].channels == ("Xposition", "Yposition", "Zposition",
                                       "Zrotation", "Xrotation", "Yrotation")
    assert all(skel.rotation_order(i) == "ZXY" for i in range(len(skel)) if not skel.joints[i].end_site)


def test_human23_rest_pose_reproduces_fig9_marker_coordinates():
    from hal.kinematics.reference import forward

    skel = human23()
    rest = np.zeros((1, skel.channel_count))
    rest[0, 1] = REST_HEIGHT
    pos = forward(skel, rest)[0]
    # Fig. 9, first frame, rounded to the paper's precision (it is a captured frame, not the rest pose)
    fig9 = [(-0.004, 36.508, -0.087), (4.098, 36.508, -0.323), (5.042, 19.008, -0.276),
            (5.087, 3.508, -0.241), (5.033, -0.008, -1.721), (-4.999, 36.508, 0.148),
            (-4.996, 19.008, 0.197), (-4.994, 3.508, 0.239), (-5.064, 0.002, -1.244),
            (-0.051, 39.508, -1.086), (0.054, 58.502, 0.017), (6.547, 58.484, -0.289),
            (6.512, 46.484, -0.321), (6.484, 36.984, -0.344), (6.464, 29.984, -0.343),
            (0.054, 58.502, 0.017), (-6.439, 58.520, 0.323), (-6.472, 46.520, 0.331),
            (-6.496, 37.021, 0.378), (-6.518, 30.021, 0.344)]
    # Fig. 9's toes point -Z with its left hip at +X (a mirror image); human23's point +Z, the way
    # its hips face: compare them mirrored
    fig9 = np.array(fig9)
    fig9[[4, 8], 2] *= -1
    # Fig. 9's LeftHip x (4.098) is off by ~0.9 from the others; everything else is within 1.5
    assert np.abs(pos[:20] - fig9).max() < 1.5


# ------------------------------------------------------------------ the registry

def test_parse_uri_splits_scheme_path_and_options():
    assert parse_uri("synth:walk?frames=600&rate=60") == ("synth", "walk", {"frames": "600", "rate": "60"})
    assert parse_uri("bvh:data/walk.bvh") == ("bvh", "data/walk.bvh", {})
    assert parse_uri("aoa:my%20take.aoa?hierarchy=m.bvh") == ("aoa", "my take.aoa", {"hierarchy": "m.bvh"})


@pytest.mark.parametrize("uri, words", [
    ("walk.bvh", ["scheme:path"]),
    ("nope:x", ["unknown device scheme 'nope'", "bvh", "synth"]),
    ("synth:walk?fps=3", ["unknown option 'fps'", "valid:", "frames", "rate", "loop"]),
    ("synth:walk?frames=abc", ["'frames' expects an integer", "'abc'"]),
    ("synth:walk?frames=0", ["'frames' expects an integer >= 1"]),
    ("synth:walk?loop=maybe", ["'loop' expects true or false"]),
    ("synth:walk?frames=1&frames=2", ["given twice"]),
    ("synth:jog", ["unknown motion 'jog'", "walk"]),
    ("bvh:/no/such/file.bvh", ["/no/such/file.bvh: no such file"]),
    ("aoa:/no/such/take.aoa", ["/no/such/take.aoa: no such file"]),
])
def test_open_errors_say_what_would_have_worked(uri, words):
    with pytest.raises(DeviceError) as err:
        hal.open(uri)
    for w in words:
        assert w in str(err.value)


def test_keyword_options_override_the_uri_and_are_checked_too():
    with hal.open("synth:walk?frames=10", frames=3) as dev:
        assert dev.caps().frame_count == 3
    with pytest.raises(DeviceError, match="'rate' expects a number"):
        hal.open("synth:walk", rate="fast")


def test_a_missing_library_is_told_apart_from_an_unknown_scheme(monkeypatch, tmp_path):
    import sys

    from hal import registry

    (tmp_path / "needs_lib_driver.py").write_text("import surely_not_installed_lib\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(registry.BUILTIN, "fancy", "needs_lib_driver:FancyDevice")
    with pytest.raises(MissingLibraryError, match="needs the Python package 'surely_not_installed_lib'"):
        hal.open("fancy:x")
    info = {d.scheme: d for d in hal.query_drivers()}["fancy"]
    assert "surely_not_installed_lib" in info.error
    sys.modules.pop("needs_lib_driver", None)


def test_third_party_drivers_come_from_the_entry_point_group(monkeypatch):
    from importlib import metadata

    from hal import registry

    ep = metadata.EntryPoint("null", "tests.test_hal:NullDevice", registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(metadata, "entry_points",
                        lambda group=None: [ep] if group == registry.ENTRY_POINT_GROUP else [])
    assert "null" in registry.schemes()
    with hal.open("null:?frames=2") as dev:
        assert [f.positions.tolist() for f in dev.frames()] == [[[0.0, 0.0, 0.0]], [[1.0, 1.0, 1.0]]]
    assert {d.scheme: d.origin for d in hal.query_drivers()}["null"] == "plugin"


def test_drivers_lists_capabilities_and_options_without_opening():
    found = {d.scheme: d for d in hal.query_drivers()}
    assert {"bvh", "aoa", "synth"} <= set(found)
    assert found["synth"].kind == "mechanical" and found["aoa"].kind == "optical"
    names = [o.name for o in found["synth"].options]
    assert names[:3] == [o.name for o in COMMON_OPTIONS] and "frames" in names
    assert found["aoa"].to_dict()["options"][-1]["name"] == "hierarchy"


# ------------------------------------------------------------------ the options

def test_the_driver_api_keeps_option_and_header_beside_device():
    import hal.device
    import hal.options

    assert hal.device.Option is hal.options.Option  # one class; plug-ins importing it from hal.device keep working
    assert {"Device", "Header", "Option"} <= set(hal.device.__all__)


def test_options_are_parsed_from_uri_text_or_python_values_and_default_otherwise():
    specs = COMMON_OPTIONS + (Option("rate", float, 60.0, "frames per second", minimum=1e-3),
                              Option("motion", str, "walk", "what", choices=("walk", "rest")))
    assert parse_options(specs, {"loop": "yes", "limit": "7", "rate": "120"}, "synth") == \
        {"realtime": False, "loop": True, "limit": 7, "rate": 120.0, "motion": "walk"}
    assert parse_options(specs, {"realtime": True, "limit": 0, "rate": 1}) == \
        {"realtime": True, "loop": False, "limit": 0, "rate": 1.0, "motion": "walk"}
    with pytest.raises(DeviceError, match=r"synth: unknown option 'fps' \(valid: limit, loop, motion, rate"):
        parse_options(specs, {"fps": "3"}, "synth")
    with pytest.raises(DeviceError, match=r"'motion' expects a string \(one of walk, rest\), got 'jog'"):
        parse_options(specs, {"motion": "jog"}, "synth")
    for bad in ({"limit": True}, {"limit": "-1"}, {"rate": "nan"}, {"rate": "inf"}, {"loop": 1}):
        with pytest.raises(DeviceError, match="expects"):
            parse_options(specs, bad)


def test_import_hal_stays_light():
    import subprocess
    import sys

    code = "import sys, hal; print(','.join(m for m in ('numpy', 'hal.registry') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


# ------------------------------------------------------------------ a device, end to end

class NullDevice(Device):
    """The smallest driver: one marker at (i, i, i); a 'null tracker' as in VRPN."""

    scheme = "null"
    kind = "optical"
    description = "test driver"
    options = (Option("frames", int, 3, "frames per take", minimum=0),)

    def _open(self):
        return Header(kind=self.kind, frame_rate=10.0, frame_count=self.settings["frames"], markers=["m"])

    def _frames(self, start):
        for i in range(self.settings["frames"]):
            yield None, np.full((1, 3), float(i))


def test_caps_describe_the_device():
    with hal.open("synth:walk?frames=30&rate=120") as dev:
        caps = dev.caps()
    assert (caps.scheme, caps.kind, caps.frame_rate, caps.frame_count) == ("synth", "mechanical", 120.0, 30)
    assert (caps.joint_count, caps.marker_count, caps.channel_count) == (23, 0, 57)
    assert caps.channels[:2] == ("Hips.Xposition", "Hips.Yposition") and len(caps.channels) == 57
    assert caps.units == "in" and caps.realtime_capable
    with pytest.raises(Exception):
        caps.frame_rate = 1.0  # frozen


def test_caps_derive_from_the_header_the_driver_gives():
    """A take is described once: the driver's Header; caps and the stream header derive from it."""
    dev = NullDevice("", frames=4, loop=True, limit=3)
    caps = dev.caps()
    assert caps.header is dev.header() and caps.header.source == "null:"  # the URI
    assert dev.header("take").source == "take" and caps.header.source == "null:"
    assert (caps.kind, caps.frame_rate, caps.units, caps.up) == ("optical", 10.0, None, None)
    assert caps.frame_count == caps.header.frame_count == 3  # the capture's: loop, then limit
    assert (caps.marker_count, caps.joint_count, caps.channels) == (1, 0, ())
    assert (caps.scheme, caps.realtime_capable, caps.description) == ("null", True, "test driver")
    with hal.open("synth:walk?frames=2") as synth:  # a driver may describe the source it opened
        assert synth.caps().description == "synthetic walk on the 23-joint human skeleton"
        assert synth.caps().channels == tuple(synth.header().skeleton.channel_names)


def test_frames_iterator_numbers_and_times_frames():
    with hal.open("synth:walk?frames=5&rate=50") as dev:
        frames = list(dev.frames())
    assert [f.index for f in frames] == [0, 1, 2, 3, 4]
    assert [f.time for f in frames] == [i / 50 for i in range(5)]
    assert all(f.channels.shape == (57,) and f.positions is None for f in frames)
    assert dev.end_reason == "complete"


def test_synth_is_deterministic_and_walks_forward():
    from hal.kinematics.reference import forward

    a = np.array([f.channels for f in hal.open("synth:walk?frames=120")])
    b = np.array([f.channels for f in hal.open("synth:walk?frames=120")])
    assert np.array_equal(a, b)
    pos = forward(human23(), a)
    assert pos[-1, 0, 2] > pos[0, 0, 2] + 20  # travelled along +Z, the way it faces
    assert pos[:, 0, 1].min() < REST_HEIGHT - 0.5  # the root bobs
    feet = pos[:, [4, 8], 1]
    assert feet.min() > -1.5 and feet.max() < 14  # the feet stay near the ground, lifting in swing
    knees = a[:, human23().channel_names.index("LeftKnee.Xrotation")]
    assert knees.max() > 40 and knees.min() >= 0  # knees bend one way only (+ about X: the shin back)


def test_frame_limit_ends_with_reason_stopped_without_pulling_more():
    pulled = []

    class Counting(NullDevice):
        def _frames(self, start):
            for pos in super()._frames(start):
                pulled.append(1)
                yield pos

    dev = Counting("", frames=10, limit=4)
    assert dev.caps().frame_count == 4
    assert len(list(dev.frames())) == 4
    assert dev.end_reason == "stopped" and len(pulled) == 4


def test_limit_zero_gives_no_frames():
    dev = NullDevice("", limit=0)
    assert list(dev.frames()) == [] and dev.end_reason == "stopped"


def test_loop_repeats_the_take_and_makes_the_count_unknown():
    dev = NullDevice("", frames=3, loop=True, limit=7)
    assert dev.caps().frame_count == 7
    frames = list(dev.frames())
    assert [f.positions[0, 0] for f in frames] == [0, 1, 2, 0, 1, 2, 0]
    assert [f.index for f in frames] == list(range(7))
    assert NullDevice("", loop=True).caps().frame_count is None


def test_loop_of_an_empty_take_ends():
    dev = NullDevice("", frames=0, loop=True)
    assert list(dev.frames()) == [] and dev.end_reason == "complete"


def test_a_looped_synth_walk_keeps_walking():
    with hal.open("synth:walk?frames=10&loop=true&limit=20") as dev:
        z = [f.channels[2] for f in dev.frames()]
    assert all(b > a for a, b in zip(z, z[1:]))  # on along +Z, no jump back at frame 10


def test_callback_and_iterator_see_the_same_frames():
    seen = []
    with hal.open("synth:walk?frames=6") as dev:
        dev.on_frame(seen.append)
        pulled = list(dev.frames())
    assert seen == pulled


def test_stop_from_the_callback_makes_that_frame_the_last():
    dev = NullDevice("", frames=10)
    dev.on_frame(lambda f: dev.stop() if f.index == 2 else None)
    assert [f.index for f in dev.frames()] == [0, 1, 2]
    assert dev.end_reason == "stopped"


def test_start_runs_the_capture_in_the_background_into_the_buffer():
    with hal.open("synth:walk?frames=50") as dev:
        gate, done = threading.Event(), threading.Event()

        def draw(frame):  # the paper's drawing callback, in the capture thread
            if frame.index == 0:
                gate.wait(60)  # hold the capture until the main thread has looked
            if frame.index == 49:
                done.set()

        dev.on_frame(draw)
        buf = dev.create_buffer()
        dev.start()
        assert dev.running
        with pytest.raises(DeviceError, match="already capturing"):
            dev.frames()
        gate.set()
        assert dev.wait(timeout=60)
        assert done.is_set() and dev.end_reason == "complete"
    assert len(buf) == 50 and buf.channels().shape == (50, 57)
    motion = buf.to_motion()
    assert motion.frame_time == 1 / 60 and motion.skeleton == human23()
    assert np.array_equal(motion.channels[7], list(hal.open("synth:walk?frames=50").frames())[7].channels)


def test_stop_ends_a_background_realtime_capture():
    dev = hal.open("synth:walk?loop=true&realtime=true")
    dev.create_buffer(capacity=5)
    dev.start()
    dev.stop()  # returns once the capture thread has ended
    assert not dev.running and dev.end_reason == "stopped"
    assert len(dev.get_buffer()) <= 5


def test_a_driver_error_in_the_background_surfaces_in_wait():
    class Broken(NullDevice):
        def _frames(self, start):
            yield None, np.zeros((1, 3))
            raise DeviceError("cable unplugged")

    dev = Broken("")
    dev.start()
    with pytest.raises(DeviceError, match="cable unplugged"):
        dev.wait(timeout=60)


def test_buffer_with_capacity_keeps_the_latest_frames():
    dev = NullDevice("", frames=10)
    buf = dev.create_buffer(capacity=3)
    list(dev.frames())
    assert [f.index for f in buf.frames] == [7, 8, 9]
    assert buf.positions().shape == (3, 1, 3) and buf.marker_count == 1
    assert buf.to_take().positions[0, 0, 0] == 7.0
    with pytest.raises(NotSupportedError):
        buf.to_motion()


def test_get_buffer_before_create_buffer_is_an_error():
    with pytest.raises(DeviceError, match="create_buffer"):
        NullDevice("").get_buffer()


def test_mechanical_devices_do_not_take_a_hierarchy():
    with hal.open("synth:walk") as dev:
        with pytest.raises(NotSupportedError):
            dev.set_hierarchy(human23())


def test_abandoning_the_iterator_ends_the_capture():
    dev = NullDevice("", frames=10)
    it = dev.frames()
    next(it)
    assert dev.running
    it.close()
    assert not dev.running and dev.end_reason == "stopped"


def test_a_devices_frame_is_written_as_a_stream_frame(runner):
    from mocapctl.cli import cli

    with hal.open("synth:walk?frames=4") as dev:
        delivered = list(dev.frames())
    res = runner.invoke(cli, ["capture", "--device", "synth:walk?frames=4"])
    assert res.exit_code == 0, res.output
    rec = orjson.loads(res.stdout_bytes.splitlines()[1 + 3])  # after the header
    assert list(rec)[:2] == ["type", "index"] and rec["type"] == "frame" and rec["index"] == 3
    assert rec["time"] == delivered[3].time and rec["channels"] == delivered[3].channels.tolist()
    assert "positions" not in rec and "wall" not in rec and "latency" not in rec


# Frame 1: marker B not seen, C without its Y (an empty cell); frame 2: all seen.
GAP_TRC = ("PathFileType\t4\t(X/Y/Z)\tgap.trc\n"
           "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
           "100.00\t100.00\t2\t3\tmm\t100.00\t1\t2\n"
           "Frame#\tTime\tA\t\t\tB\t\t\tC\t\t\n"
           "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3\n"
           "\n"
           "1\t0.00\t1234.5678\t0.1\t-0.0025\t\t\t\t4\t\t6\n"
           "2\t0.01\t1234.5678\t0.1\t-0.0025\t7\t8\t9\t4\t5\t6\n")


def test_an_unseen_marker_is_nan_in_the_frame_and_null_in_the_stream(runner, tmp_path):
    from formats.stream import StreamReader, positions_array
    from mocapctl.cli import cli

    path = tmp_path / "gap.trc"
    path.write_text(GAP_TRC)
    with hal.open(f"trc:{path}") as dev:
        delivered = [f.positions for f in dev.frames()]
    assert np.isnan(delivered[0]).tolist() == [[False] * 3, [True] * 3, [False, True, False]]

    res = runner.invoke(cli, ["capture", "--device", f"trc:{path}"])
    assert res.exit_code == 0, res.output
    out = res.stdout_bytes
    first, second = (orjson.loads(line) for line in out.splitlines()[1:3])
    assert first["positions"] == [[1234.5678, 0.1, -0.0025], None, None]  # a NaN anywhere: the marker is null
    assert b'"positions":[[1234.5678,0.1,-0.0025],null,null]' in out
    assert b"[null,null,null]" not in out and b"NaN" not in out
    # every marker seen: the numbers exactly as the device delivered them
    assert second["positions"] == delivered[1].tolist() == [[1234.5678, 0.1, -0.0025], [7.0, 8.0, 9.0],
                                                              [4.0, 5.0, 6.0]]
    read = positions_array(list(StreamReader(io.BytesIO(out), "<capture>")), 3)
    assert np.isnan(read[0, 1:]).all() and np.array_equal(read[1], delivered[1])


def test_buffer_is_the_papers_mocapclass():
    with hal.open("synth:walk?frames=2&rate=30") as dev:
        buf = dev.create_buffer()
        assert isinstance(buf, CaptureBuffer) and dev.get_buffer() is buf
        assert (buf.skeleton, buf.data_per_frame, buf.marker_count, buf.frame_rate) == (human23(), 57, 0, 30.0)


# ------------------------------------------------------------------ realtime pacing

def test_realtime_capture_takes_about_as_long_as_the_take():
    import time

    with hal.open("synth:walk?frames=20&rate=100&realtime=true") as dev:
        t0 = time.monotonic()
        frames = list(dev.frames())
        elapsed = time.monotonic() - t0
    assert elapsed >= 0.19 - 0.02  # 19 frame periods at least (generous: never flaky on a slow box)
    assert all(f.wall is not None and f.latency >= 0 for f in frames)


# ------------------------------------------------------------------ the URI parser, by property

from hypothesis import given, strategies as st  # noqa: E402

_key = st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=10)
_value = st.text(st.characters(blacklist_categories=("Cs",)), max_size=20)
_path = st.text(st.characters(blacklist_categories=("Cs",)), max_size=30)


@given(scheme=st.sampled_from(["bvh", "aoa", "synth", "my-driver"]), path=_path,
       options=st.dictionaries(_key, _value, max_size=5))
def test_parse_uri_reads_back_what_urlencode_wrote(scheme, path, options):
    from urllib.parse import quote, urlencode

    written = quote(path, safe='/')
    if written.startswith("//"):  # scheme://... is the URL form, whose '//' the parser drops: say it
        written = "//" + written
    uri = f"{scheme}:{written}" + (f"?{urlencode(options)}" if options else "")
    assert parse_uri(uri) == (scheme, path, options)
