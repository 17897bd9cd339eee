"""The glTF reader and the JSON a user names, under attack (issue 23: items 5, 9, 18, 19, 23, 24).

Every file is crafted by the test in tmp_path (``tests/support/gltf_files.py``). What is
promised: a bad file is exit 2 and one line naming it, before anything is sized by what it
claims; the reader reads no file but the glTF and the buffers inside its folder; no output
replaces a buffer; no numpy warning reaches stderr.
"""

from __future__ import annotations

import json
import os
import stat
import warnings

import numpy as np
import pytest

import formats
from formats.errors import FormatError
from tests.support import gltf_files, memory
from tests.support.cli import main_cli, one_line, run_mocapctl
from tests.support.paths import DATA

WALK = str(DATA / "walk.bvh")
TURN = [0.0, 0.0, 0.38268343, 0.9238795]  # 45 degrees about z (x, y, z, w)
STILL = [0.0, 0.0, 0.0, 1.0]


def refused(result, *words: str) -> str:
    """The one line of a command that refused its input (exit 2), holding every one of ``words``."""
    assert result.returncode == 2, result.stderr
    line = one_line(result)
    for word in words:
        assert word in line, line
    return line


def convert(path, out) -> object:
    return main_cli("convert", str(path), str(out), "--force")


# ------------------------------------------------------------------ 5: nodes that are not a tree


def test_a_skin_whose_node_is_its_own_child_is_refused_naming_the_file_and_the_node(tmp_path):
    """{"nodes":[{"children":[0]}],"skins":[{"joints":[0]}]} made a BVH with an empty HIERARCHY, exit 0."""
    src = gltf_files.write(tmp_path / "self.gltf", {"asset": {"version": "2.0"}, "nodes": [{"children": [0]}],
                                                    "skins": [{"joints": [0]}]})
    r = convert(src, tmp_path / "self.bvh")
    refused(r, "self.gltf", "node 0", "cycle")
    assert not (tmp_path / "self.bvh").exists()


def test_hips_made_the_child_of_a_leaf_is_a_cycle_refused_naming_hips(tmp_path):
    doc = gltf_files.sample(tmp_path)
    joints = doc["skins"][0]["joints"]
    leaf = next(j for j in joints if not doc["nodes"][j].get("children"))
    doc["nodes"][leaf]["children"] = [0]
    src = gltf_files.write(tmp_path / "hips_under_a_leaf.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "hips_under_a_leaf.gltf", "node 0 ('Hips')", "cycle")


def cycle_above(tmp_path) -> str:
    """The sample with two nodes above its root whose children loop: A holds B and Hips, B holds A."""
    doc = gltf_files.sample(tmp_path)
    a = len(doc["nodes"])
    doc["nodes"] += [{"name": "A", "children": [a + 1, 0]}, {"name": "B", "children": [a]}]
    return gltf_files.write(tmp_path / "cycle_above.gltf", doc)


def test_a_cycle_above_the_skins_root_is_refused_at_once_by_convert_and_retarget(tmp_path):
    """This hung `convert` and `retarget --to` forever (the walk up from the root never ended):
    real processes, each given 60 s."""
    src = cycle_above(tmp_path)
    r = run_mocapctl("convert", src, str(tmp_path / "out.bvh"), timeout=60)
    refused(r, "cycle_above.gltf", "node", "cycle")
    r = run_mocapctl("retarget", WALK, "--to", src, "-o", str(tmp_path / "out.ndjson"), timeout=60)
    refused(r, "cycle_above.gltf", "cycle")


def test_a_node_with_two_parents_is_refused_naming_both(tmp_path):
    doc = gltf_files.sample(tmp_path)
    doc["nodes"].append({"name": "Second", "children": [1]})
    src = gltf_files.write(tmp_path / "two_parents.gltf", doc)
    line = refused(convert(src, tmp_path / "out.bvh"), "two_parents.gltf", "node 1 ('LeftHip')",
                   "('Second')", "one parent")
    assert "node 0 ('Hips')" in line


def test_a_20000_joint_chain_reads_without_recursion(tmp_path):
    """The joints are ordered without recursion (a 20,000-long chain was 'a glTF document this
    reader cannot follow (RecursionError ...)'), and the checks are linear."""
    src = gltf_files.write(tmp_path / "chain.gltf", gltf_files.chain(20_000))
    motion = formats.open(src).read()
    assert len(motion.skeleton) == 20_000
    assert list(motion.skeleton.parents[:4]) == [-1, 0, 1, 2] and motion.skeleton.parents[-1] == 19_998


def test_many_roots_under_a_long_chain_cost_the_chain_once(tmp_path, monkeypatch):
    """1,000 joints, each a root under the same 1,000 nodes: the walk up from every root made
    each root's transform anew (10^6 node transforms, quadratic); now each node's is made once."""
    from formats import gltf

    above, roots = 1000, 1000
    nodes = [{"name": f"up{i}", "children": [i + 1]} for i in range(above)]
    nodes[-1]["children"] = list(range(above, above + roots))
    nodes += [{"name": f"root{i}", "translation": [float(i), 0.0, 0.0]} for i in range(roots)]
    doc = {"asset": {"version": "2.0"}, "nodes": nodes, "skins": [{"joints": list(range(above, above + roots))}]}
    src = gltf_files.write(tmp_path / "roots.gltf", doc)
    calls = []
    real = gltf._Reader._trs
    monkeypatch.setattr(gltf._Reader, "_trs", lambda self, *a: calls.append(1) or real(self, *a))
    motion = formats.open(src).read()
    assert len(motion.skeleton.roots) == roots and motion.channels[0, 6 * 999] == 999.0
    assert len(calls) <= above + roots, len(calls)


# ------------------------------------------------------------------ 9: buffer URIs


def external(tmp_path, uri: str, blob: bytes | None = None, name: str = "ext.gltf") -> tuple[str, bytes]:
    """An animated take whose buffer 0 is the file ``uri`` (``blob`` written at ``tmp_path/uri``
    unless None): ``(path of the glTF, the buffer's bytes)``."""
    doc = gltf_files.animated([0.0, 1.0], [STILL, TURN])
    data = gltf_files.buffer_bytes(doc)
    doc["buffers"][0]["uri"] = uri
    if blob is not None:
        (tmp_path / uri).write_bytes(blob)
    return gltf_files.write(tmp_path / name, doc), data


def test_a_buffer_inside_the_folder_is_read(tmp_path):
    src, data = external(tmp_path, "take_buffer.bin", b"")
    (tmp_path / "take_buffer.bin").write_bytes(data)
    motion = formats.open(src).read()
    assert motion.frame_count == 2 and np.isclose(motion.channels[1, 3], 45.0, atol=1e-4)  # Zrotation


def test_an_absolute_buffer_uri_is_refused_and_the_file_not_read(tmp_path):
    """An accessor pointed at a file elsewhere leaked it through convert's output."""
    secret = tmp_path / "elsewhere"
    secret.mkdir()
    folder = tmp_path / "take"
    folder.mkdir()
    src, data = external(folder, "placeholder.bin", None)
    (secret / "secret.bin").write_bytes(data)  # a file the accessors can read: the old reader did
    doc = json.loads(open(src).read())
    doc["buffers"][0]["uri"] = str(secret / "secret.bin")
    gltf_files.write(src, doc)
    refused(convert(src, tmp_path / "out.bvh"), "ext.gltf", "buffer 0", "absolute path")
    assert not (tmp_path / "out.bvh").exists()


@pytest.mark.parametrize("uri", ["../secret.bin", "%2E%2E/secret.bin", "sub/../../secret.bin", "link.bin",
                                 "file:secret.bin"])
def test_a_buffer_uri_leading_out_of_the_folder_is_refused(tmp_path, uri):
    """`..`, percent-encoded or not, and a symlink inside the folder pointing out of it (symlinks
    are resolved before the check), and any URI with a scheme other than data:."""
    folder = tmp_path / "take"
    (folder / "sub").mkdir(parents=True)
    src, data = external(folder, "x.bin", None)
    (tmp_path / "secret.bin").write_bytes(data)
    (folder / "secret.bin").write_bytes(data)  # what file:secret.bin would be
    (folder / "link.bin").symlink_to(tmp_path / "secret.bin")
    doc = json.loads(open(src).read())
    doc["buffers"][0]["uri"] = uri
    gltf_files.write(src, doc)
    refused(convert(src, tmp_path / "out.bvh"), "ext.gltf", "buffer 0")


def test_a_percent_encoded_uri_is_decoded_then_read(tmp_path):
    src, data = external(tmp_path, "take%20buffer.bin", None)
    (tmp_path / "take buffer.bin").write_bytes(data)
    assert formats.open(src).read().frame_count == 2


@pytest.mark.parametrize("kind", ["fifo", "device", "folder"])
def test_a_buffer_that_is_not_a_regular_file_is_refused_without_blocking(tmp_path, kind):
    """A FIFO (as /dev/stdin is) blocked forever, /dev/zero was read until memory ran out: a
    buffer is a regular file, opened without blocking (a real process, given 60 s)."""
    src, _ = external(tmp_path, "buffer.bin", None)
    target = tmp_path / "buffer.bin"
    if kind == "fifo":
        os.mkfifo(target)
    elif kind == "device":  # /dev/zero's twin inside the folder
        if os.geteuid() != 0:
            pytest.skip("making a character device needs root")
        os.mknod(target, 0o600 | stat.S_IFCHR, os.makedev(1, 5))
    else:
        target.mkdir()
    r = run_mocapctl("convert", src, str(tmp_path / "out.bvh"), timeout=60)
    refused(r, "ext.gltf", "buffer 0", "not a regular file")


def test_a_buffer_file_shorter_than_its_byte_length_is_refused(tmp_path):
    src, data = external(tmp_path, "short.bin", None)
    doc = json.loads(open(src).read())
    doc["buffers"][0]["byteLength"] = len(data) + 1000
    gltf_files.write(src, doc)
    (tmp_path / "short.bin").write_bytes(data)
    refused(convert(src, tmp_path / "out.bvh"), "ext.gltf", f"holds {len(data)} bytes",
            f"byteLength {len(data) + 1000}")


def test_only_the_buffers_byte_length_is_read(tmp_path, monkeypatch):
    """A buffer file longer than its byteLength (a 64 MB one here) is read no further."""
    src, data = external(tmp_path, "long.bin", None)
    with open(tmp_path / "long.bin", "wb") as fp:
        fp.write(data)
        fp.truncate(64 << 20)
    asked = []
    real = os.read
    monkeypatch.setattr(os, "read", lambda fd, n: asked.append(n) or real(fd, n))
    assert formats.open(src).read().frame_count == 2
    assert sum(asked) == len(data), asked


@pytest.mark.parametrize("name", ["ext.gltf", "ext.glb"])
def test_an_external_buffer_is_an_input_no_output_replaces(tmp_path, name):
    """`convert ext.gltf take_buffer.bin --force` replaced the buffer with the BVH."""
    src, data = external(tmp_path, "take_buffer.bin", None, name=name)
    (tmp_path / "take_buffer.bin").write_bytes(data)
    assert os.path.samefile(formats.open(src).paths[1], tmp_path / "take_buffer.bin")
    r = main_cli("convert", src, str(tmp_path / "take_buffer.bin"), "--to", "bvh", "--force")
    assert r.returncode != 0 and "input" in one_line(r), r.stderr
    assert (tmp_path / "take_buffer.bin").read_bytes() == data


@pytest.mark.parametrize("command", ["convert", "render", "capture"])
def test_a_hierarchy_s_external_buffer_is_an_input_no_output_replaces(tmp_path, command):
    """`--hierarchy rig.gltf` (capture: `?hierarchy=`) listed rig.gltf as an input, not the
    buffer it reads: `-o rig_buffer.bin --force` would have replaced it (a buffer's name is
    the file's to choose: `.png`, which render writes)."""
    buffer = "rig_buffer.png" if command == "render" else "rig_buffer.bin"
    rig, data = external(tmp_path, buffer, None, name="rig.gltf")
    (tmp_path / buffer).write_bytes(data)
    out = str(tmp_path / buffer)
    aoa = str(tmp_path / "rig.aoa")  # a marker per joint: what the hierarchy solves
    assert main_cli("convert", rig, aoa).returncode == 0
    args = {"convert": ("convert", aoa, out, "--to", "bvh", "--hierarchy", rig, "--force"),
            "render": ("render", aoa, "-o", out, "--hierarchy", rig, "--up", "y", "--force"),
            "capture": ("capture", "--device", f"aoa:{aoa}?hierarchy={rig}", "-o", out, "--force")}[command]
    r = main_cli(*args)
    assert r.returncode != 0 and "input" in one_line(r), r.stderr
    assert (tmp_path / buffer).read_bytes() == data


@pytest.mark.parametrize("replaced", ["buffer", "target", "map"])
def test_retarget_replaces_neither_its_targets_files_nor_its_bone_map(tmp_path, replaced):
    """`retarget take.bvh --to rig.gltf -o rig_buffer.bin --force` replaced the target's buffer
    (and `-o` the --to file or the --map file replaced that): they are inputs too."""
    src, data = external(tmp_path, "rig_buffer.bin", None, name="rig.gltf")
    (tmp_path / "rig_buffer.bin").write_bytes(data)
    rig = tmp_path / "rig.ndjson"  # a stream: what retarget writes
    assert main_cli("convert", WALK, str(rig)).returncode == 0
    bone_map = tmp_path / "map.json"
    bone_map.write_text('{"Hips": "Hips"}')
    to, extra, out = {"buffer": (src, [], tmp_path / "rig_buffer.bin"),
                      "target": (str(rig), [], rig),
                      "map": (WALK, ["--map", str(bone_map)], bone_map)}[replaced]
    before = out.read_bytes()
    if replaced == "buffer":  # a two-joint rig: name its one joint with channels
        extra = ["--map", str(tmp_path / "j0.json")]
        (tmp_path / "j0.json").write_text('{"Hips": "j0"}')
    r = main_cli("retarget", WALK, "--to", to, *extra, "-o", str(out), "--force")
    assert r.returncode != 0 and "refusing to overwrite an input file" in r.stderr.decode(), r.stderr
    assert out.read_bytes() == before


# ------------------------------------------------------------------ 18: deep JSON


@pytest.mark.parametrize("name", ["deep.gltf", "deep.glb"])
def test_json_of_100000_brackets_is_one_line_naming_the_file(tmp_path, name):
    """The standard library's json raised RecursionError: an internal error."""
    path = tmp_path / name
    if name.endswith(".glb"):
        gltf_files.glb_of_json_text(path, b"[" * 100_000)
    else:
        path.write_bytes(b"[" * 100_000)
    refused(main_cli("info", str(path)), name, "nested more than 1024 levels deep")
    refused(convert(path, tmp_path / "out.bvh"), name, "nested more than 1024 levels deep")


def test_a_bone_map_of_deep_arrays_is_one_line_naming_the_file(tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text('{"Hips": ' + "[" * 100_000)
    r = main_cli("retarget", WALK, "--to", WALK, "--map", str(deep), "-o", str(tmp_path / "out.ndjson"))
    refused(r, "deep.json", "nested more than 1024 levels deep")


# ------------------------------------------------------------------ 19: frames and counts bounded


def test_key_times_that_would_resample_to_80000_frames_from_4_keys_are_refused_saying_so(tmp_path):
    """Key times [0, 1e-4, 2e-4, 10] made 10^5 frames (and [0, 1e-6, 2e-6, 9.999] 10^7: 7.7 GB,
    then MemoryError): a resampling makes at most 1,000 frames per key the file holds."""
    step = 2.0**-13  # 0.12 ms, exact in float32
    doc = gltf_files.animated([0.0, step, 2 * step, 10.0], [STILL, TURN, STILL, TURN])
    src = gltf_files.write(tmp_path / "keys.gltf", doc)
    line = refused(convert(src, tmp_path / "out.bvh"), "keys.gltf", "would make 81921 frames",
                   "at most 4000", "1000 for each of the 4 keys", "1000000 in all")
    assert "median key step (0.00012207 s, from 0 s to 10 s)" in line


def test_a_resampling_to_10_million_frames_is_refused_before_anything_is_allocated(tmp_path):
    keys = np.concatenate([np.arange(5000) * 2.0**-20, [9.5]])  # steps of 0.95 microseconds
    doc = gltf_files.animated(keys, [STILL, TURN] * 2500 + [TURN])
    src = gltf_files.write(tmp_path / "keys.gltf", doc)
    with memory.traced() as mem, pytest.raises(FormatError, match="would make 9961473 frames; at most 1000000 are made"):
        formats.open(src).read()
    assert mem.peak < 20 << 20, mem.peak


def test_an_accessor_longer_than_its_buffer_view_is_refused(tmp_path):
    """The old reader checked the buffer only: an accessor read on past its view's bytes."""
    doc = gltf_files.animated([0.0, 1.0], [STILL, TURN])
    blob = gltf_files.buffer_bytes(doc) + np.array(TURN, np.float32).tobytes()
    doc["buffers"][0] = {"byteLength": len(blob), "uri": gltf_files.data_uri(blob)}
    doc["accessors"][1]["count"] = 3  # 48 bytes; its view holds 32 (the buffer 56)
    src = gltf_files.write(tmp_path / "long_accessor.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "long_accessor.gltf", "accessor 1", "need 48 bytes",
            "bufferView 1 holds 32")


def test_a_buffer_view_past_its_buffer_is_refused(tmp_path):
    doc = gltf_files.animated([0.0, 1.0], [STILL, TURN])
    doc["bufferViews"][1]["byteLength"] += 4
    src = gltf_files.write(tmp_path / "long_view.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "long_view.gltf", "bufferView 1", "runs past the end of buffer 0")


def without_buffer_views(count: int) -> dict:
    doc = gltf_files.animated([0.0, 1.0], [STILL, TURN])
    for acc in doc["accessors"]:
        del acc["bufferView"]
        acc["count"] = count
    return doc


def test_an_accessor_without_a_buffer_view_is_bounded(tmp_path):
    """An accessor without a bufferView (all zeros, per the specification) of 2^21 elements was
    allocated (and one of 2^28: 2.4 GB): at most 1,000,000 such elements."""
    src = gltf_files.write(tmp_path / "zeros.gltf", without_buffer_views(1 << 21))
    refused(convert(src, tmp_path / "out.bvh"), "zeros.gltf", "accessor 0", "no bufferView", "2097152 elements",
            "more than the 1000000")


def test_an_accessor_of_2_28_zeros_is_refused_without_allocating_it(tmp_path):
    src = gltf_files.write(tmp_path / "zeros.gltf", without_buffer_views(1 << 28))
    with memory.traced() as mem, pytest.raises(FormatError, match="268435456 elements"):
        formats.open(src).read()
    assert mem.peak < 20 << 20, mem.peak


def test_a_sparse_accessor_takes_its_values_and_its_indices_are_checked(tmp_path):
    """Sparse values were ignored (zeros read instead); an index past the count is refused."""
    doc = gltf_files.animated([0.0, 1.0], [STILL, STILL])
    blob = gltf_files.buffer_bytes(doc) + np.array([1], np.uint32).tobytes() + np.array(TURN, np.float32).tobytes()
    doc["buffers"][0] = {"byteLength": len(blob), "uri": gltf_files.data_uri(blob)}
    doc["bufferViews"] += [{"buffer": 0, "byteOffset": 40, "byteLength": 4},
                           {"buffer": 0, "byteOffset": 44, "byteLength": 16}]
    doc["accessors"][1]["sparse"] = {"count": 1, "indices": {"bufferView": 2, "componentType": 5125},
                                     "values": {"bufferView": 3}}
    src = gltf_files.write(tmp_path / "sparse.gltf", doc)
    motion = formats.open(src).read()
    assert np.isclose(motion.channels[1, 3], 45.0, atol=1e-4)
    blob = blob[:40] + np.array([2], np.uint32).tobytes() + blob[44:]
    doc["buffers"][0] = {"byteLength": len(blob), "uri": gltf_files.data_uri(blob)}
    gltf_files.write(src, doc)
    with pytest.raises(FormatError, match="sparse index 2 is past its 2 elements"):
        formats.open(src).read()


def test_a_take_of_more_numbers_than_the_limit_is_refused_before_it_is_sampled(tmp_path, monkeypatch):
    from formats import gltf

    monkeypatch.setattr(gltf, "MAX_TAKE_VALUES", 1000)
    doc = gltf_files.animated(np.arange(200) / 30, [STILL, TURN] * 100, joints=3)
    src = gltf_files.write(tmp_path / "big.gltf", doc)
    with pytest.raises(FormatError, match="200 frames of 9 channels, more than the 1000 numbers"):
        formats.open(src).read()


# ------------------------------------------------------------------ 23: a --map that is not UTF-8


def test_a_bone_map_that_is_not_utf8_is_one_line_naming_the_file(tmp_path):
    """Was click's 'Error: 'utf-8' codec can't decode byte 0xff ...', without the path."""
    bad = tmp_path / "latin1.json"
    bad.write_bytes(b'{"Hips": "H\xfcfte"}')
    r = main_cli("retarget", WALK, "--to", WALK, "--map", str(bad), "-o", str(tmp_path / "out.ndjson"))
    refused(r, "latin1.json", "not UTF-8")


# ------------------------------------------------------------------ 24: a zero quaternion


def convert_without_warnings(src, out):
    """convert in this process, asserting it warned nothing (numpy's RuntimeWarnings reach stderr)."""
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        r = convert(src, out)
    assert not seen, [str(w.message) for w in seen]
    return r


def test_a_zero_quaternion_in_a_rotation_track_is_refused_naming_the_accessor_without_warnings(tmp_path):
    """It gave NaN channels, exit 0, and numpy RuntimeWarnings on stderr. glTF rotations are unit
    quaternions; a zero one is no rotation: exit 2, naming the accessor and the key."""
    doc = gltf_files.animated([0.0, 1.0, 2.0], [STILL, [0.0, 0.0, 0.0, 0.0], TURN])
    src = gltf_files.write(tmp_path / "zero_quat.gltf", doc)
    refused(convert_without_warnings(src, tmp_path / "out.bvh"), "zero_quat.gltf", "accessor 1",
            "length 0 at key 1")


def test_a_zero_rest_rotation_is_refused_naming_the_node(tmp_path):
    doc = gltf_files.chain(3)
    doc["nodes"][1]["rotation"] = [0, 0, 0, 0]
    src = gltf_files.write(tmp_path / "zero_rest.gltf", doc)
    refused(convert_without_warnings(src, tmp_path / "out.bvh"), "zero_rest.gltf", "node 1 ('j1')", "length 0")


def test_a_key_value_that_is_not_finite_is_refused(tmp_path):
    doc = gltf_files.animated([0.0, 1.0], [STILL, [0.0, 0.0, float("nan"), 1.0]])
    src = gltf_files.write(tmp_path / "nan.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "nan.gltf", "accessor 1", "not a finite number")
