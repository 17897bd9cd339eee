"""VMC (OSC over UDP) out of `serve --listen osc://...` and into the vmc:// device; loopback only.

VMC out is checked by independent OSC implementations: python-osc's
dispatcher and parser here (``hal.vmc`` builds its messages with python-osc's
builder too, but its bundles by hand; the parser is python-osc's, not ours),
and liblo's ``oscdump`` (Debian's liblo-tools) where it is installed. What
is sent is checked as a Unity avatar reads it (``tests.support.unity``): the
rest pose as identity rotations, the figure facing where it walks, and Unity's
Transform composition landing on ``mocapctl fk``. VMC in is fed by a test
performer that builds its bundles with python-osc, and the take's forward
kinematics must land on the performer's bone positions.
"""

from __future__ import annotations

import socket
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import formats
import hal
from formats import rotations
from hal import humanoid, vmc
from hal.kinematics import forward
from tests.support import unity
from tests.support.cli import checkout_env, main_cli, mocapctl_argv, run_mocapctl
from tests.support.net import free_udp_port, oscdump_serve, serving, wait_udp_bound
from tests.support.paths import DATA
from tests.support.takes import declared_z_up

WALK = str(DATA / "walk.bvh")
INCH = 0.0254


def _random_rotations(rng, n):
    q = rng.normal(size=(n, 4))
    return rotations.quat_to_matrix(q / np.linalg.norm(q, axis=1, keepdims=True))


# ------------------------------------------------------------------ coordinates and packets

def test_unity_coordinates_mirror_x_and_in_undoes_out():
    rng = np.random.default_rng(1)
    r = _random_rotations(rng, 50)
    p = rng.normal(size=(50, 3))
    up, uq = vmc.to_unity(p, r)
    assert np.array_equal(up, p * (-1, 1, 1))
    assert np.allclose(np.linalg.norm(uq, axis=1), 1.0)
    ours = rotations.matrix_to_quat(r)  # (w, x, y, z)
    mirrored = np.stack([ours[:, 1], -ours[:, 2], -ours[:, 3], ours[:, 0]], axis=1)  # (x, -y, -z, w)
    assert np.allclose(np.abs(np.sum(uq * mirrored, axis=1)), 1.0)  # the same rotation, up to sign
    back_p, back_r = vmc.from_unity(up, uq)
    assert np.allclose(back_p, p, atol=1e-15) and np.allclose(back_r, r, atol=1e-12)


def test_a_frame_is_split_into_bundles_of_at_most_1472_bytes_with_the_time_last():
    bones = list(humanoid.BONES)
    rng = np.random.default_rng(2)
    packets = vmc.encode_frame(1.5, bones, rng.normal(size=(55, 3)), rng.normal(size=(55, 4)))
    assert len(packets) > 1 and all(len(p) <= vmc.MAX_PACKET for p in packets)
    seen = []
    for i, p in enumerate(packets):
        bundled, messages = vmc.decode_packet(p)
        assert bundled
        seen += messages
        assert any(a == vmc.TIME for a, _ in messages) == (i == len(packets) - 1)
    assert [args[0] for a, args in seen if a == vmc.BONE] == bones
    assert dict(seen)[vmc.TIME] == [1.5] and dict(seen)[vmc.OK] == [1]


# ------------------------------------------------------------------ out

def _expected_walk():
    """The sample walk as VMC should carry it: per frame, each bone's world position (metres,
    ours) and the mapped bones."""
    take = formats.open(WALK).read()
    world = forward(take.skeleton, take.channels) * INCH  # the BVH's axes: Y up, +Z forward
    mapping = humanoid.map_names(take.skeleton.names)
    return take, world, mapping


def _compose(frame: dict) -> dict:
    """World positions (ours, metres) of a frame of received bones ``{name: (pos, quat)}``,
    composed down Unity's hierarchy as a VMC receiver does."""
    present = set(frame)
    world: dict = {}

    def solve(bone):
        if bone in world:
            return world[bone]
        p, r = vmc.from_unity(np.array(frame[bone][0]), np.array(frame[bone][1]))
        parent = humanoid.nearest_parent(bone, present)
        if parent is None:
            world[bone] = (p, r)
        else:
            pp, pr = solve(parent)
            world[bone] = (pp + pr @ p, pr @ r)
        return world[bone]

    return {b: solve(b)[0] for b in frame}


def _receive_vmc(port: int, frames: int, timeout: float) -> list[dict]:
    """Frames received with python-osc's dispatcher on 127.0.0.1:port: ``{"t": T, "bones": {...}}``."""
    from pythonosc.dispatcher import Dispatcher
    from pythonosc.osc_server import BlockingOSCUDPServer

    got: list[dict] = []
    current = {"bones": {}}
    d = Dispatcher()
    d.map(vmc.BONE, lambda _a, name, *v: current["bones"].__setitem__(name, (v[:3], v[3:])))
    d.map(vmc.ROOT, lambda _a, name, *v: current.__setitem__("root", (name, v)))

    def on_time(_a, t):
        current["t"] = t
        got.append(dict(current))
        current["bones"] = {}

    d.map(vmc.TIME, on_time)
    server = BlockingOSCUDPServer(("127.0.0.1", port), d)
    server.timeout = 0.2
    deadline = time.monotonic() + timeout
    try:
        while len(got) < frames and time.monotonic() < deadline:
            server.handle_request()
    finally:
        server.server_close()
    return got


def test_vmc_out_of_the_sample_walk_is_read_by_python_osc():
    take, world, mapping = _expected_walk()
    port = free_udp_port()
    result: dict = {}
    receiver = threading.Thread(target=lambda: result.setdefault("f", _receive_vmc(port, 60, 60)))
    receiver.start()
    time.sleep(0.3)  # the receiver is bound
    with serving(WALK, "--from-units", "in", "--listen", f"osc://127.0.0.1:{port}?profile=vmc") as server:
        assert server.url == f"osc://127.0.0.1:{port}?profile=vmc"
        receiver.join(90)
        code, err = server.wait(60)
    assert code == 0, err
    assert "vmc: joints with no humanoid bone, not sent" not in err  # every joint of the walk maps
    frames = result["f"]
    assert len(frames) >= 30  # UDP on loopback: nearly all of the first 60 arrive
    index = {name: i for i, name in enumerate(take.skeleton.names)}
    for f in frames:
        assert set(f["bones"]) == set(mapping.values())
        assert f["root"] == ("root", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0))
        for _, (p, q) in f["bones"].items():
            assert abs(np.linalg.norm(q) - 1.0) < 1e-6  # unit quaternions (float32)
        n = int(round(f["t"] * take.frame_rate))
        # local positions in metres: the left thigh hangs 5 in to the hips' left, Unity's -x
        p, _ = f["bones"]["LeftUpperLeg"]
        assert np.allclose(p, (-5 * INCH, 0.0, 0.0), atol=1e-6)
        assert np.allclose(f["bones"]["Hips"][0], world[n, 0] * (-1, 1, 1), atol=1e-6)
        # composed as a receiver composes them, they are the walk's world positions
        got = _compose(f["bones"])
        for name, bone in mapping.items():
            assert np.allclose(got[bone], world[n, index[name]], atol=2e-6), (n, name)


def test_vmc_out_needs_the_length_unit():
    r = main_cli("serve", WALK, "--listen", "osc://127.0.0.1:39541?profile=vmc")
    assert r.returncode == 2
    assert "--from-units" in r.stderr.decode()


def test_vmc_out_of_a_marker_take_is_refused():
    r = main_cli("serve", str(DATA / "walk.aoa"), "--listen", "osc://127.0.0.1:39541?profile=vmc")
    assert r.returncode == 2
    assert "joint angles" in r.stderr.decode()


def test_vmc_out_is_read_by_liblo_oscdump():
    lines = oscdump_serve(WALK, "--from-units", "in")
    bones = [line for line in lines if " /VMC/Ext/Bone/Pos " in line]
    assert bones and all(" sfffffff " in line for line in bones)  # name, position, quaternion
    names = {line.split('"')[1] for line in bones}
    assert names == set(_expected_walk()[2].values())
    times = [line for line in lines if " /VMC/Ext/T f " in line]
    assert len(times) >= 100  # of 180 frames, over loopback


# ------------------------------------------------------------------ out, as a Unity avatar reads it

# float32 on the wire rounds each value by up to 2**-24 of itself: 3e-7 m on a position 5 m from
# the origin, 6e-8 on a quaternion component (about 1.2e-7 rad); down a chain of 8 bones, 1 m
# from the hips to a fingertip, that is at most about 8 * (1.2e-7 * 1 m + 1e-7 m) = 2e-6 m.
# 1e-5 m (10 micrometres) leaves a margin of 5; the walks below measure 1.3e-7 and 2.3e-7 m.
WIRE = 1e-5
PYMO_WALK = "pymo_AV_8Walk_xyz.bvh"  # walks a figure of eight, inches, 120 Hz, 1064 frames


def _mocapctl_fk(path) -> dict[str, np.ndarray]:
    """``mocapctl fk``'s world positions of each joint (End Sites left out): ``{name: (F, 3)}``."""
    import orjson

    r = run_mocapctl("fk", str(path), "--drop-channels")
    assert r.returncode == 0, r.stderr.decode()
    records = [orjson.loads(line) for line in r.stdout.splitlines()]
    joints = records[0]["skeleton"]["joints"]
    positions = np.array([f["positions"] for f in records[1:] if f["type"] == "frame"], dtype=np.float64)
    return {j["name"]: positions[:, i] for i, j in enumerate(joints) if not j.get("end_site")}


def _by_bone(fk: dict[str, np.ndarray], scale: float) -> dict[str, np.ndarray]:
    """``mocapctl fk``'s positions of the joints that are humanoid bones, by bone, in metres."""
    return {bone: fk[name] * scale for name, bone in humanoid.map_names(fk).items()}


def _rest_pose(tmp_path, path) -> str:
    """A copy of a BVH file (in tmp_path) with its rest pose as its frames."""
    rest = tmp_path / f"rest-{Path(path).name}"
    rest.write_text(unity.rest_pose_bvh(Path(path).read_text()))
    return str(rest)


def test_vmc_out_sends_the_bvh_rest_pose_as_identity_rotations_in_unitys_axes(tmp_path):
    rest = _rest_pose(tmp_path, WALK)
    want = unity.avatar_offsets({b: p[0] for b, p in _by_bone(_mocapctl_fk(rest), INCH).items()})
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))  # bound before serve sends its first frame
        port = sock.getsockname()[1]
        with serving(rest, "--from-units", "in", "--listen", f"osc://127.0.0.1:{port}?profile=vmc") as server:
            datagrams = unity.receive_datagrams(sock, 3, 60)
            assert server.wait(60)[0] == 0
    frames = unity.vmc_frames(datagrams)  # python-osc's parser
    assert len(frames) == 3
    for f in frames:
        assert set(f["bones"]) == set(want)
        for bone, (p, q) in f["bones"].items():
            assert np.array_equal(q, (0.0, 0.0, 0.0, 1.0)), (bone, q)  # identity, exactly
            assert np.allclose(p, want[bone], rtol=0, atol=WIRE), (bone, p, want[bone])
        # Unity's axes: the left thigh 5 in to the figure's left, Unity's -x; the spine up +y
        assert np.allclose(f["bones"]["LeftUpperLeg"][0], (-5 * INCH, 0, 0), rtol=0, atol=WIRE)
        assert np.allclose(f["bones"]["Spine"][0], (0, 3 * INCH, 0), rtol=0, atol=WIRE)


def test_vmc_out_rest_pose_as_liblo_oscdump_prints_it(tmp_path):
    lines = oscdump_serve(_rest_pose(tmp_path, WALK), "--from-units", "in")
    bones = [line.split('"') for line in lines if " /VMC/Ext/Bone/Pos " in line]
    assert len(bones) >= 2 * len(humanoid.map_names(formats.open(WALK).read().skeleton.names))
    for _, name, values in bones:  # oscdump prints floats as %f: exactly the identity
        assert values.split()[3:] == ["0.000000", "0.000000", "0.000000", "1.000000"], name
        if name == "LeftUpperLeg":
            assert values.split()[:3] == ["-0.127000", "0.000000", "0.000000"]


def _sent(path, units: str):
    """What VMC out sends for every frame of a file, decoded by python-osc: the frames, the rate."""
    return _sent_take(formats.open(str(path)).read(), units)


def _sent_take(take, units: str):
    from mocapctl.serve.vmc import VmcSender

    sender = VmcSender(take.header(), "127.0.0.1", 9, from_units=units)  # nothing is sent
    try:
        datagrams = [d for i, channels in enumerate(take.channels)
                     for d in sender.encode({"time": i / take.frame_rate, "channels": channels})]
    finally:
        sender.sock.close()
    return unity.vmc_frames(datagrams), take.frame_rate


@pytest.mark.slow
def test_vmc_out_of_a_walk_faces_where_it_walks_and_lands_on_mocapctl_fk(corpus, tmp_path):
    path = corpus / PYMO_WALK
    frames, rate = _sent(path, "in")
    world = _by_bone(_mocapctl_fk(path), INCH)
    assert len(frames) == 1064 and all(len(p) == len(frames) for p in world.values())
    # the avatar faces where it walks: Hips' rotation on Unity's forward (+Z) against its travel
    # (the median of 1004 frames was 172 degrees before the fix, 7.7 after)
    angles = unity.facing_angles(frames, rate)
    assert len(angles) > 900 and np.median(angles) < 20, np.median(angles)
    # Unity-style FK of the bones as sent (their local positions and rotations), x mirrored back
    # to the BVH's axes, and an avatar built from the take's rest pose driven by the rotations
    # sent, both land on mocapctl fk's world positions
    rest = {b: p[0] for b, p in _by_bone(_mocapctl_fk(_rest_pose(tmp_path, path)), INCH).items()}
    avatar = unity.avatar_offsets(rest)
    for n, f in enumerate(frames):
        assert abs(f["t"] - n / rate) < 1e-6
        sent = {b: p * unity.UNMIRROR for b, (p, _) in unity.unity_fk(f).items()}
        driven = unity.drive_avatar(avatar, f)
        for bone, p in world.items():
            assert np.allclose(sent[bone], p[n], rtol=0, atol=WIRE), (n, bone, sent[bone], p[n])
            assert np.allclose(driven[bone], p[n], rtol=0, atol=WIRE), (n, bone, driven[bone], p[n])


def test_vmc_out_of_a_take_declared_z_up_sends_what_its_y_up_original_does():
    # the same figure in a Z-up lab's axes (-Y forward), declared so: VMC out changes the axes
    # back (conjugating each frame), so the bones and the rest pose are the same
    take = formats.open(WALK).read()
    (y_up, _), (z_up, _) = _sent_take(take, "in"), _sent_take(declared_z_up(take), "in")
    assert len(y_up) == len(z_up) == take.frame_count
    for a, b in zip(y_up, z_up):
        assert a["bones"].keys() == b["bones"].keys()
        for bone, (p, q) in a["bones"].items():
            assert np.allclose(b["bones"][bone][0], p, rtol=0, atol=WIRE), bone
            assert abs(abs(np.dot(b["bones"][bone][1], q)) - 1.0) < 1e-6, bone  # same rotation


# ------------------------------------------------------------------ in

PERFORMER_BONES = ("Hips", "Spine", "Chest", "Neck", "Head", "LeftShoulder", "LeftUpperArm",
                   "LeftLowerArm", "LeftHand", "RightShoulder", "RightUpperArm", "RightLowerArm",
                   "RightHand", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "RightUpperLeg",
                   "RightLowerLeg", "RightFoot")
RATE = 100.0


def _performer_pose(n: int):
    """Frame n of the test performer, in Unity's axes, rounded to float32 as OSC carries it:
    root (pos, quat), and per bone (local pos, local quat)."""
    rng = np.random.default_rng(1000 + n)
    f32 = lambda a: np.asarray(a, dtype=np.float32).astype(np.float64)  # noqa: E731
    rest = np.random.default_rng(7).normal(scale=0.2, size=(len(PERFORMER_BONES), 3))  # fixed offsets
    q = rng.normal(size=(len(PERFORMER_BONES), 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    bones = {b: (f32(rest[i]), f32(q[i])) for i, b in enumerate(PERFORMER_BONES)}
    hips_move = f32(rng.normal(scale=0.05, size=3) + (0.0, 0.9, 0.0))
    bones["Hips"] = (hips_move, bones["Hips"][1])
    root = (f32((0.5, 0.0, -1.0)), f32(np.array([0.0, 0.38268343, 0.0, 0.92387953])))
    return root, bones


def _performer_world(n: int) -> dict:
    """The performer's own bone positions (ours: right-handed, metres) for frame n."""
    root, bones = _performer_pose(n)
    present = set(bones)
    world = {}
    rp, rr = vmc.from_unity(root[0], root[1])
    for b in PERFORMER_BONES:  # parents before children in this order
        p, r = vmc.from_unity(bones[b][0], bones[b][1])
        parent = humanoid.nearest_parent(b, present)
        pp, pr = (rp, rr) if parent is None else world[parent]
        world[b] = (pp + pr @ p, pr @ r)
    return {b: world[b][0] for b in world}


def _perform(port: int, stop: threading.Event, frames: int = 3000, bundle: bool = True,
             split: bool = False, t0: float = 0.0) -> None:
    """Send frames at RATE to 127.0.0.1:port until ``stop`` (or ``frames`` were sent); frame n's
    /VMC/Ext/T is ``t0 + n / RATE``. ``split``: each frame as two bundles, the bones, then
    Root, T and OK (as our VMC out splits a frame), from the moment the port is bound."""
    from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
    from pythonosc.osc_message_builder import OscMessageBuilder
    from pythonosc.udp_client import SimpleUDPClient

    client = SimpleUDPClient("127.0.0.1", port)

    def message(address, *args):
        m = OscMessageBuilder(address)
        for a in args:
            m.add_arg(a)
        return m.build()

    def bundled(msgs):
        b = OscBundleBuilder(IMMEDIATELY)
        for m in msgs:
            b.add_content(m)
        return b.build()

    if split:
        wait_udp_bound(port)
    for n in range(frames):
        if stop.is_set():
            return
        root, bones = _performer_pose(n)
        head = [message(vmc.ROOT, "root", *map(float, root[0]), *map(float, root[1]))]
        msgs = [message(vmc.BONE, b, *map(float, p), *map(float, q)) for b, (p, q) in bones.items()]
        tail = [message(vmc.TIME, float(t0 + n / RATE)), message(vmc.OK, 1)]
        if split:
            client.send(bundled(msgs))
            client.send(bundled(head + tail))
        elif bundle:
            client.send(bundled(head + msgs + tail))
        else:
            for m in head + msgs + tail:
                client.send(m)
        time.sleep(1.0 / RATE)


@pytest.mark.parametrize("bundle", [True, False], ids=["bundles", "bare-messages"])
def test_vmc_in_gives_a_take_whose_fk_lands_on_the_performers_bones(bundle):
    port = free_udp_port()
    stop = threading.Event()
    performer = threading.Thread(target=_perform, args=(port, stop), kwargs={"bundle": bundle})
    performer.start()  # what it sends before the device is bound is lost, as over any network
    try:
        with hal.open(f"vmc://127.0.0.1:{port}?timeout=30", limit=40) as dev:
            caps = dev.caps()
            frames = list(dev.frames())
    finally:
        stop.set()
        if performer.is_alive():
            performer.join(10)
    assert caps.kind == "mechanical" and caps.units == "m" and 50 <= caps.frame_rate <= 200
    assert (caps.up, caps.forward) == ("y", "z")  # Unity's Y up, +Z forward: x is what is mirrored
    skeleton = dev.skeleton
    assert set(skeleton.names) == set(PERFORMER_BONES) and skeleton.names[0] == "Hips"
    assert len(frames) == 40
    channels = np.stack([f.channels for f in frames])
    world = forward(skeleton, channels)
    for f, pos in zip(frames, world):
        n = int(round(f.time * RATE))
        assert abs(f.time - n / RATE) < 1e-6  # the time is the performer's /VMC/Ext/T
        want = _performer_world(n)
        for j, name in enumerate(skeleton.names):
            assert np.allclose(pos[j], want[name], atol=1e-6), (n, name, pos[j], want[name])


def test_a_frame_split_over_two_bundles_arrives_whole_from_the_first_frame():
    # the performer starts once the device has bound its port: its first frame is the first
    # captured, and it must carry that frame's root transform and /VMC/Ext/T (5.0, not 0.0)
    port = free_udp_port()
    stop = threading.Event()
    performer = threading.Thread(target=_perform, args=(port, stop),
                                 kwargs={"split": True, "t0": 5.0})
    performer.start()
    try:
        with hal.open(f"vmc://127.0.0.1:{port}?timeout=30", limit=20) as dev:
            frames = list(dev.frames())
    finally:
        stop.set()
        performer.join(30)
    assert len(frames) == 20
    assert frames[0].time == 5.0  # the sender's first /VMC/Ext/T, not the receive clock's 0
    skeleton = dev.skeleton
    assert set(skeleton.names) == set(PERFORMER_BONES)
    world = forward(skeleton, np.stack([f.channels for f in frames]))
    for f, pos in zip(frames, world):
        n = int(round((f.time - 5.0) * RATE))
        assert abs(f.time - (5.0 + n / RATE)) < 1e-6
        want = _performer_world(n)  # the root transform composed in: 0.5 m across, turned 45 degrees
        for j, name in enumerate(skeleton.names):
            assert np.allclose(pos[j], want[name], atol=1e-6), (n, name, pos[j], want[name])
    assert [int(round((f.time - 5.0) * RATE)) for f in frames[:3]] == [0, 1, 2]


def test_vmc_in_through_capture_and_fk_on_the_command_line(tmp_path):
    port = free_udp_port()
    stop = threading.Event()
    performer = threading.Thread(target=_perform, args=(port, stop))
    performer.start()
    try:
        r = subprocess.run(["bash", "-o", "pipefail", "-c",
                            f'"{mocapctl_argv()[0]}" -m mocapctl capture --device vmc://127.0.0.1:{port} '
                            f'--frames 20 | "{mocapctl_argv()[0]}" -m mocapctl fk -o {tmp_path}/vt.ndjson'],
                           capture_output=True, timeout=120, env=checkout_env())
    finally:
        stop.set()
        performer.join(10)
    assert r.returncode == 0, r.stderr.decode()
    import orjson

    records = [orjson.loads(line) for line in (tmp_path / "vt.ndjson").read_bytes().splitlines()]
    header, frames, end = records[0], records[1:-1], records[-1]
    assert header["units"] == "m" and header["kind"] == "mechanical"
    assert end["frames"] == 20 and end["reason"] == "stopped"
    names = [j["name"] for j in header["skeleton"]["joints"]]
    for f in frames:
        want = _performer_world(int(round(f["time"] * RATE)))
        for name, p in zip(names, f["positions"]):
            assert np.allclose(p, want[name], atol=1e-6)


def test_vmc_in_is_the_inverse_of_vmc_out_for_the_sample_walk():
    take, world, mapping = _expected_walk()
    port = free_udp_port()
    got: dict = {}

    def receive():
        with hal.open(f"vmc://127.0.0.1:{port}?timeout=60", limit=40) as dev:
            got["skeleton"] = dev.skeleton
            got["frames"] = list(dev.frames())

    receiver = threading.Thread(target=receive)
    receiver.start()
    time.sleep(0.5)  # bound
    with serving(WALK, "--from-units", "in", "--listen", f"osc://127.0.0.1:{port}?profile=vmc") as server:
        receiver.join(90)
        assert server.wait(60)[0] == 0
    assert not receiver.is_alive() and len(got["frames"]) == 40
    skeleton = got["skeleton"]
    assert set(skeleton.names) == set(mapping.values())
    positions = forward(skeleton, np.stack([f.channels for f in got["frames"]]))
    index = {name: i for i, name in enumerate(take.skeleton.names)}
    for f, pos in zip(got["frames"], positions):
        n = int(round(f.time * take.frame_rate))
        for name, bone in mapping.items():
            # float32 on the wire: a few micrometres over a 1.7 m figure
            assert np.allclose(pos[skeleton.names.index(bone)], world[n, index[name]], atol=1e-5), (n, bone)


def test_an_unbundled_sender_joined_midway_gives_no_partial_first_frame():
    # bound after the sender's root message of a frame, before its bones: that frame's
    # bones and /VMC/Ext/T arrive without the root, and must not become a frame
    from hal.drivers.vmc import _Assembler
    from hal.vmc import BONE, ROOT, TIME

    bone = (BONE, ["Hips", 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    root = (ROOT, ["root", 0.5, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0])
    a = _Assembler()
    got = [f for msgs in ([bone, (TIME, [0.0])], [root, bone, (TIME, [1 / 60])],
                          [root, bone, (TIME, [2 / 60])])
           for f in a.feed(False, msgs)]
    assert [f[0] for f in got] == [1 / 60, 2 / 60] and got[0][1] == (root[1][1:4], root[1][4:8])


def test_an_unbundled_sender_heard_from_the_start_of_a_frame_keeps_that_frame():
    # one first-frame rule for every sender: held until the second, kept when it lacks
    # nothing the second carries (bare messages from the start of a frame are a whole frame)
    from hal.drivers.vmc import _Assembler
    from hal.vmc import BONE, ROOT, TIME

    bone = (BONE, ["Hips", 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    root = (ROOT, ["root", 0.5, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0])
    a = _Assembler()
    got = [f for t in (0.0, 1 / 60, 2 / 60) for f in a.feed(False, [root, bone, (TIME, [t])])]
    assert [f[0] for f in got] == [0.0, 1 / 60, 2 / 60]


def _bone(name: str, x: float = 0.0):
    return (vmc.BONE, [name, x, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0])


def test_a_receiver_bound_midway_through_a_frame_split_in_three_drops_that_frame():
    # frames of three bundles: (Hips, Spine), (Chest), (Root, T, OK); bound after the first of
    # frame 0, the receiver gets its Chest and tail only: that frame lacks bones and is dropped
    from hal.drivers.vmc import _Assembler

    def frame(t):
        return [[_bone("Hips"), _bone("Spine")], [_bone("Chest")],
                [(vmc.ROOT, ["root", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]), (vmc.TIME, [t]), (vmc.OK, [1])]]

    a = _Assembler()
    bundles = frame(0.0)[1:] + frame(0.1) + frame(0.2)
    got = [f for b in bundles for f in a.feed(True, b)]
    assert [f[0] for f in got] == [0.1, 0.2]
    assert all(set(f[2]) == {"Hips", "Spine", "Chest"} for f in got)


def test_a_bundled_sender_without_time_gives_a_frame_per_bundle_the_first_one_too():
    from hal.drivers.vmc import _Assembler

    a = _Assembler()
    got = [a.feed(True, [_bone("Hips", x), _bone("Spine", x)]) for x in (0.0, 0.1, 0.2, 0.3)]
    # the first bundle is held until the second names its bones again: no T is coming for it
    assert [[f[2]["Hips"][0][0] for f in fs] for fs in got] == [[], [0.0, 0.1], [0.2], [0.3]]
    assert all(f[0] is None for fs in got for f in fs)  # no /VMC/Ext/T: the receive clock it is
