"""VMC (OSC over UDP) out of `serve --listen osc://...` and into the vmc:// device; loopback only.

VMC out is checked by independent OSC implementations: python-osc's
dispatcher here, and liblo's ``oscdump`` (Debian's liblo-tools) where it is
installed. VMC in is fed by a test performer that builds its bundles with
python-osc, and the take's forward kinematics must land on the performer's
bone positions.
"""

from __future__ import annotations

import shutil
import subprocess
import threading
import time

import numpy as np
import pytest

import formats
import hal
from formats import rotations
from hal import humanoid, vmc
from hal.kinematics import forward
from tests.support.cli import checkout_env, main_cli, mocapctl_argv
from tests.support.net import free_udp_port, serving
from tests.support.paths import DATA

WALK = str(DATA / "walk.bvh")
INCH = 0.0254
TURN = np.array([-1.0, 1.0, -1.0])  # half a turn about Y: the BVH's +Z forward to -Z, Unity's +Z mirrored


def _random_rotations(rng, n):
    q = rng.normal(size=(n, 4))
    return rotations.quat_to_matrix(q / np.linalg.norm(q, axis=1, keepdims=True))


# ------------------------------------------------------------------ coordinates and packets

def test_unity_coordinates_mirror_z_and_in_undoes_out():
    rng = np.random.default_rng(1)
    r = _random_rotations(rng, 50)
    p = rng.normal(size=(50, 3))
    up, uq = vmc.to_unity(p, r)
    assert np.array_equal(up, p * (1, 1, -1))
    assert np.allclose(np.linalg.norm(uq, axis=1), 1.0)
    ours = rotations.matrix_to_quat(r)  # (w, x, y, z)
    mirrored = np.stack([-ours[:, 1], -ours[:, 2], ours[:, 3], ours[:, 0]], axis=1)  # (-x, -y, z, w)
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
    world = forward(take.skeleton, take.channels) * INCH * TURN  # turned to face -Z (Unity's +Z)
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
        # local positions in metres: the left thigh hangs 5 in to the side of the hips
        p, _ = f["bones"]["LeftUpperLeg"]
        assert np.allclose(p, (5 * INCH, 0.0, 0.0), atol=1e-6)
        assert np.allclose(f["bones"]["Hips"][0], world[n, 0] * (1, 1, -1), atol=1e-6)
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
    """liblo's oscdump binds every interface, so it runs in a network namespace of its own whose
    only interface is loopback, with the server beside it: nothing leaves 127.0.0.1."""
    if shutil.which("oscdump") is None:
        pytest.skip("oscdump not installed (Debian package liblo-tools; .ci/run installs it)")
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        pytest.skip("unshare/ip not available: cannot keep oscdump on a loopback-only network")
    probe = subprocess.run(["unshare", "-n", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot make a network namespace for oscdump: {probe.stderr.decode().strip()}")
    import shlex

    serve = " ".join(shlex.quote(a) for a in mocapctl_argv(
        "serve", WALK, "--from-units", "in", "--listen", "osc://127.0.0.1:39600?profile=vmc"))
    script = ("ip link set lo up && { oscdump -L 39600 > dump.txt & } && sleep 1 && "
              f"{serve} > /dev/null && sleep 0.5 && kill %1")
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        r = subprocess.run(["unshare", "-n", "bash", "-c", script], cwd=tmp, capture_output=True,
                           timeout=120, env=checkout_env())
        assert r.returncode == 0, r.stderr.decode()[-2000:]
        lines = open(f"{tmp}/dump.txt").read().splitlines()
    bones = [line for line in lines if " /VMC/Ext/Bone/Pos " in line]
    assert bones and all(" sfffffff " in line for line in bones)  # name, position, quaternion
    names = {line.split('"')[1] for line in bones}
    assert names == set(_expected_walk()[2].values())
    times = [line for line in lines if " /VMC/Ext/T f " in line]
    assert len(times) >= 100  # of 180 frames, over loopback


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


def _perform(port: int, stop: threading.Event, frames: int = 3000, bundle: bool = True) -> None:
    """Send frames at RATE to 127.0.0.1:port until ``stop`` (or ``frames`` were sent)."""
    from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
    from pythonosc.osc_message_builder import OscMessageBuilder
    from pythonosc.udp_client import SimpleUDPClient

    client = SimpleUDPClient("127.0.0.1", port)

    def message(address, *args):
        m = OscMessageBuilder(address)
        for a in args:
            m.add_arg(a)
        return m.build()

    for n in range(frames):
        if stop.is_set():
            return
        root, bones = _performer_pose(n)
        msgs = [message(vmc.ROOT, "root", *map(float, root[0]), *map(float, root[1]))]
        msgs += [message(vmc.BONE, b, *map(float, p), *map(float, q)) for b, (p, q) in bones.items()]
        msgs += [message(vmc.TIME, float(n / RATE)), message(vmc.OK, 1)]
        if bundle:
            b = OscBundleBuilder(IMMEDIATELY)
            for m in msgs:
                b.add_content(m)
            client.send(b.build())
        else:
            for m in msgs:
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
    assert (caps.up, caps.forward) == ("y", "-z")  # Unity's Y up, +Z forward, mirrored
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
    got = [f for msgs in ([bone, (TIME, [0.0])], [root, bone, (TIME, [1 / 60])])
           for f in a.feed(False, msgs)]
    assert [f[0] for f in got] == [1 / 60] and got[0][1] == (root[1][1:4], root[1][4:8])
