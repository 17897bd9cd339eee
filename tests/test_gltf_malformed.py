"""The glTF reader under a second attack (issue 23, red team over items 5, 9, 18, 19, 24).

What the first pass left: a take read wrong without a word (a sampler whose values do not
match its key times, two channels on one target, a huge rest rotation), numpy warnings and
messages that blame the output, and messages that quote a name unbounded. Every file is
crafted by the test in tmp_path (``tests/support/gltf_files.py``); a bad file is exit 2 and
one line naming it.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from tests.support import gltf_files
from tests.support.cli import main_cli, one_line

TURN = [0.0, 0.0, 0.38268343, 0.9238795]  # 45 degrees about z (x, y, z, w)
STILL = [0.0, 0.0, 0.0, 1.0]


def refused(result, *words: str) -> str:
    """The one line of a command that refused its input (exit 2), holding every one of ``words``."""
    assert result.returncode == 2, (result.returncode, result.stdout[-300:], result.stderr)
    line = one_line(result)
    for word in words:
        assert word in line, line
    return line


def convert(path, out, *options) -> object:
    """convert in this process, asserting it warned nothing (numpy's RuntimeWarnings reach stderr)."""
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        r = main_cli("convert", str(path), str(out), "--force", *options)
    assert not [w for w in seen if not issubclass(w.category, ResourceWarning)], [str(w.message) for w in seen]
    return r


# ------------------------------------------------------------------ samplers and channels


def _with_values(times, values, interpolation="LINEAR", key_type="SCALAR") -> dict:
    doc = gltf_files.animated(times, values)
    doc["animations"][0]["samplers"][0]["interpolation"] = interpolation
    doc["accessors"][0]["type"] = key_type
    if key_type != "SCALAR":
        doc["accessors"][0]["count"] = len(times) // 3
    return doc


@pytest.mark.parametrize("case, doc, words", [
    ("fewer", lambda: _with_values([0.0, 1.0, 2.0, 3.0], [STILL, TURN]), ["2 values for the 4 key times"]),
    ("more", lambda: _with_values([0.0, 1.0], [STILL, TURN, STILL, TURN]), ["4 values for the 2 key times"]),
    ("cubic", lambda: _with_values([0.0, 1.0], [STILL, STILL, STILL, TURN], "CUBICSPLINE"),
     ["4 values for the 2 key times", "CUBICSPLINE has 3 a key"]),
    ("vec3_keys", lambda: _with_values([0.0, 0.5, 0.7, 1.0, 1.5, 1.7], [STILL, TURN], key_type="VEC3"),
     ["key times", "accessor 0", "not SCALAR"]),
])
def test_a_sampler_whose_values_do_not_match_its_key_times_is_refused(tmp_path, case, doc, words):
    """Four key times and two values held the last value for three frames, exit 0; four values
    for two keys dropped two; CUBICSPLINE values not three a key took tangents for values; VEC3
    key times were read as their first column. The specification says one value a key (three
    for CUBICSPLINE) and SCALAR key times: anything else is exit 2 naming the accessors."""
    src = gltf_files.write(tmp_path / f"{case}.gltf", doc())
    refused(convert(src, tmp_path / "out.bvh"), f"{case}.gltf", "node 0 ('j0')", *words)
    assert not (tmp_path / "out.bvh").exists()


def test_two_channels_on_one_target_are_refused(tmp_path):
    """The second silently replaced the first (and 10^6 copies of one channel took a minute)."""
    doc = gltf_files.animated([0.0, 1.0], [STILL, TURN])
    doc["animations"][0]["channels"] *= 2
    src = gltf_files.write(tmp_path / "twice.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "twice.gltf", "two channels", "the rotation of node 0 ('j0')")


# ------------------------------------------------------------------ numbers finite each, too large together


def test_a_rest_rotation_whose_square_overflows_is_read_as_the_rotation_it_is(tmp_path):
    """[1e200, 0, 0, 1e200] is 90 degrees about x; its squared length overflowed, numpy warned,
    and the joint was read unturned, exit 0."""
    doc = gltf_files.chain(2)
    doc["nodes"][0]["rotation"] = [1e200, 0, 0, 1e200]
    src = gltf_files.write(tmp_path / "huge_rotation.gltf", doc)
    assert convert(src, tmp_path / "out.bvh").returncode == 0
    from formats import bvh

    angles = bvh.read(tmp_path / "out.bvh").channels[0, 3:6]  # Z, X, Y
    np.testing.assert_allclose(angles, [0.0, 90.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("case, change", [
    ("above", lambda d: d["nodes"].extend([{"name": "A", "children": [3], "scale": [1e200] * 3},
                                           {"name": "B", "children": [0], "scale": [1e200] * 3}])),
    ("offset", lambda d: (d["nodes"][1].update(translation=[1.7e308, 0, 0]),
                          d["nodes"].append({"name": "A", "children": [0], "scale": [10, 10, 10]}))),
])
@pytest.mark.parametrize("out", ["out.bvh", "out.ndjson"])
def test_transforms_that_overflow_together_are_refused_naming_the_glTF_without_warnings(tmp_path, case, change, out):
    """Two scales of 1e200 above the skeleton, or a translation of 1.7e308 under a scale of 10:
    numpy warned on stderr, then the writer blamed the output ('out.bvh: cannot write non-finite
    channel values') or said 'skeleton joint 0: float() argument must be ... NoneType'."""
    doc = gltf_files.chain(2)
    change(doc)
    src = gltf_files.write(tmp_path / f"{case}.gltf", doc)
    line = refused(convert(src, tmp_path / out), f"{case}.gltf", "too large for a float")
    assert out not in line and "NoneType" not in line


def test_a_singular_matrix_is_called_singular(tmp_path):
    """A node matrix of 1e-200 (its scale underflows to 0) was 'not 16 numbers': the singular
    matrix's FormatError, a ValueError, was caught as a parsing error."""
    doc = gltf_files.chain(2)
    doc["nodes"][0]["matrix"] = [1e-200, 0, 0, 0, 0, 1e-200, 0, 0, 0, 0, 1e-200, 0, 0, 0, 0, 1]
    src = gltf_files.write(tmp_path / "singular.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "singular.gltf", "the matrix of node 0 ('j0') is singular")


# ------------------------------------------------------------------ messages quote input briefly


@pytest.mark.parametrize("name", ["x" * 1_000_000, ["a"] * 100_000, "\x1b[31mred\x07"])
def test_a_scaled_joint_is_refused_quoting_its_name_briefly(tmp_path, name):
    """The message held the node's name whole (a million characters, or a list's repr)."""
    doc = gltf_files.chain(2)
    doc["nodes"][1].update(name=name, scale=[2, 2, 2])
    src = gltf_files.write(tmp_path / "scaled.gltf", doc)
    line = refused(convert(src, tmp_path / "out.bvh"), "scaled.gltf", "node 1", "is scaled (2, 2, 2)")
    assert len(line) < 300 and "\x1b" not in line and "\x07" not in line, line[:300]


# ------------------------------------------------------------------ joints and nodes bounded


def test_a_skin_of_more_joints_than_the_limit_is_refused_before_they_are_read(tmp_path):
    """A skin of 10^6 joints, each a root (a 27 MB file), was read at ~0.5 ms a joint: minutes.
    A take is read with at most MAX_JOINTS (32,768) joints; 40,000 took 15 s, now refused at once."""
    n = 40_000
    doc = {"asset": {"version": "2.0"}, "nodes": [{"name": f"j{i}"} for i in range(n)],
           "skins": [{"joints": list(range(n))}]}
    src = gltf_files.write(tmp_path / "many_roots.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "many_roots.gltf", "the skin has 40000 joints", "32768")


def test_more_nodes_above_the_skeleton_than_the_limit_are_refused(tmp_path):
    """A chain of 10^6 nodes above a two-joint skin (a 24 MB file) took 79 s and 735 MB."""
    doc = gltf_files.chain(2)
    first = len(doc["nodes"])
    doc["nodes"] += [{"children": [first + i + 1]} for i in range(40_000)] + [{"children": [0]}]
    src = gltf_files.write(tmp_path / "tall.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "tall.gltf", "more than 32768 nodes above the skeleton")


# ------------------------------------------------------------------ buffers: a folder swapped after the check


def test_a_folder_above_the_buffer_swapped_for_a_symlink_after_the_check_is_not_followed(tmp_path, monkeypatch):
    """The buffer's path was resolved and checked, then opened with O_NOFOLLOW, which guards its
    last name only: 'take/sub' replaced by a symlink to another folder between the check and the
    open made the reader take that folder's buf.bin (a secret's bytes in the output, exit 0).
    The file is opened from the glTF's folder down one name at a time, none followed."""
    import formats.gltf as gltf_module

    doc = gltf_files.animated([0.0, 1.0], [STILL, TURN])
    blob = gltf_files.buffer_bytes(doc)
    doc["buffers"][0]["uri"] = "sub/buf.bin"
    (tmp_path / "take" / "sub").mkdir(parents=True)
    (tmp_path / "take" / "sub" / "buf.bin").write_bytes(blob)
    (tmp_path / "secret").mkdir()
    secret = np.concatenate([np.zeros(2, np.float32), np.tile(np.float32([0.0, 0.0, 1.0, 0.0]), 2)])
    (tmp_path / "secret" / "buf.bin").write_bytes(secret.tobytes())  # 180 degrees: what would leak
    src = gltf_files.write(tmp_path / "take" / "swap.gltf", doc)
    checked = gltf_module.buffer_path

    sub, kept = tmp_path / "take" / "sub", tmp_path / "take" / "kept"

    def check_then_swap(*args):  # each check sees the real folder, what follows the symlink
        if sub.is_symlink():
            sub.unlink()
            kept.rename(sub)
        path = checked(*args)
        sub.rename(kept)
        sub.symlink_to(tmp_path / "secret")
        return path

    monkeypatch.setattr(gltf_module, "buffer_path", check_then_swap)
    refused(convert(src, tmp_path / "out.bvh"), "swap.gltf", "buffer 0", "cannot read")
    assert not (tmp_path / "out.bvh").exists()


# ------------------------------------------------------------------ data: URIs


def _data_uri_variant(doc: dict, change) -> dict:
    uri = doc["buffers"][0]["uri"]
    head, _, body = uri.partition(",")
    doc["buffers"][0]["uri"] = change(head, body)
    return doc


@pytest.mark.parametrize("case, change", [
    ("upper", lambda head, body: head.upper() + "," + body),
    ("escaped", lambda head, body: head + "," + body.replace("+", "%2B").replace("/", "%2F").replace("=", "%3D")),
    ("wrapped", lambda head, body: head + "," + "\n".join(body[k:k + 76] for k in range(0, len(body), 76))),
])
def test_a_data_uri_is_read_in_any_case_escaped_or_wrapped(tmp_path, case, change):
    """'DATA:' (a URI's scheme is case-insensitive) was refused as 'only data: URIs ... are read';
    base64 with '+' escaped as %2B was 'not base64'. Whitespace (a wrapped URI) is dropped, as before."""
    doc = gltf_files.animated([0.0, 1.0, 2.0], [STILL, [0.0, 0.62, 0.0, 0.78], TURN])
    assert "+" in doc["buffers"][0]["uri"] or "/" in doc["buffers"][0]["uri"]
    plain = gltf_files.write(tmp_path / "plain.gltf", doc)
    src = gltf_files.write(tmp_path / f"{case}.gltf", _data_uri_variant(doc, change))
    import formats

    assert convert(src, tmp_path / "out.bvh").returncode == 0
    np.testing.assert_array_equal(formats.open(src).read().channels, formats.open(plain).read().channels)


def test_a_data_uri_with_a_character_outside_base64_is_refused_not_skipped(tmp_path):
    """b64decode without validate skips what is not base64 (here '!!!!' before the data)."""
    doc = _data_uri_variant(gltf_files.animated([0.0, 1.0], [STILL, TURN]), lambda h, b: h + ",!!!!" + b)
    src = gltf_files.write(tmp_path / "junk.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "junk.gltf", "buffer 0's data: URI is not base64")


# ------------------------------------------------------------------ accessors: layout and sparse order


def test_an_accessor_whose_stride_is_not_a_multiple_of_its_numbers_is_refused(tmp_path):
    """A byteStride of 17 for float32 VEC4 read the second key from byte 17: its numbers across
    two floats' bytes (a 180-degree turn for 45), exit 0. The specification wants offsets and
    strides that are multiples of the component's size."""
    doc = gltf_files.animated([0.0, 1.0], [STILL, TURN])
    blob = gltf_files.buffer_bytes(doc) + b"\0" * 4
    doc["buffers"][0] = {"byteLength": len(blob), "uri": gltf_files.data_uri(blob)}
    doc["bufferViews"][1].update(byteLength=36, byteStride=17)
    src = gltf_files.write(tmp_path / "stride.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "stride.gltf", "accessor 1", "stride 17", "multiples of 4")


@pytest.mark.parametrize("indices", [[1, 1], [2, 1]])
def test_sparse_indices_that_do_not_increase_are_refused(tmp_path, indices):
    """[1, 1] took the second value for key 1 (which one wins is numpy's choice), [2, 1] was read
    out of the order the specification demands; both exit 0."""
    doc = gltf_files.animated([0.0, 1.0, 2.0], [STILL, STILL, STILL])
    blob = (gltf_files.buffer_bytes(doc) + np.array(indices, np.uint32).tobytes()
            + np.array([TURN, STILL], np.float32).tobytes())
    base = len(gltf_files.buffer_bytes(doc))
    doc["buffers"][0] = {"byteLength": len(blob), "uri": gltf_files.data_uri(blob)}
    doc["bufferViews"] += [{"buffer": 0, "byteOffset": base, "byteLength": 8},
                           {"buffer": 0, "byteOffset": base + 8, "byteLength": 32}]
    doc["accessors"][1]["sparse"] = {"count": 2, "indices": {"bufferView": 2, "componentType": 5125},
                                     "values": {"bufferView": 3}}
    src = gltf_files.write(tmp_path / "sparse.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "sparse.gltf", "accessor 1's sparse indices do not increase",
            f"index 1 is {indices[1]}, after {indices[0]}")


def test_a_signalling_nan_key_value_is_refused_without_a_numpy_warning(tmp_path):
    """A float32 signalling NaN (0x7fa00000, what a fuzzed file held) made numpy warn 'invalid
    value encountered in cast' on stderr before the value was refused."""
    doc = gltf_files.animated([0.0, 1.0], [STILL, TURN])
    blob = bytearray(gltf_files.buffer_bytes(doc))
    blob[8 + 16:8 + 20] = (0x7FA00000).to_bytes(4, "little")  # key 1's x
    doc["buffers"][0]["uri"] = gltf_files.data_uri(bytes(blob))
    src = gltf_files.write(tmp_path / "snan.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "snan.gltf", "accessor 1", "not a finite number")


# ------------------------------------------------------------------ a node between two joints


def test_a_joint_under_a_node_that_is_not_a_joint_moves_with_the_joint_above(tmp_path):
    """j0 (a joint, turned 45 degrees about z) -> node 1 (not in the skin) -> j2 (a joint): j2 was
    read as a root of its own and stood still while j0 turned, exit 0. The node between two
    joints is read as a joint, so j2 turns with j0 as it does in the glTF."""
    from hal.kinematics import forward

    doc = gltf_files.animated([0.0, 1.0], [STILL, TURN], joints=3)
    doc["skins"][0]["joints"] = [0, 2]
    src = gltf_files.write(tmp_path / "gap.gltf", doc)
    import formats

    motion = formats.open(src).read()
    assert list(motion.skeleton.names) == ["j0", "j1", "j2"] and list(motion.skeleton.parents) == [-1, 0, 1]
    world = np.asarray(forward(motion.skeleton, motion.channels))
    c = np.cos(np.pi / 4)
    np.testing.assert_allclose(world[1, 2], [-0.2 * c, 0.1 + 0.2 * c, 0.0], atol=1e-6)
    assert convert(src, tmp_path / "out.bvh").returncode == 0


def test_nodes_between_joints_count_towards_the_joint_limit(tmp_path):
    """Two joints with 40,000 nodes between them would be read as 40,002 joints."""
    doc = gltf_files.chain(40_002)
    doc["skins"][0]["joints"] = [0, 40_001]
    src = gltf_files.write(tmp_path / "long_gap.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "long_gap.gltf", "the skin's 2 joints and the nodes between them "
            "are 40002", "32768")


def _quantised(values, component: int, dtype, normalized=True) -> dict:
    doc = gltf_files.animated([0.0, 1.0], [STILL, TURN])
    keys = gltf_files.buffer_bytes(doc)[:8]
    blob = keys + np.asarray(values, dtype).tobytes()
    blob += b"\0" * (-len(blob) % 4)
    doc["buffers"][0] = {"byteLength": len(blob), "uri": gltf_files.data_uri(blob)}
    doc["bufferViews"][1]["byteLength"] = len(blob) - 8
    doc["accessors"][1].update(componentType=component, normalized=normalized)
    return doc


@pytest.mark.parametrize("component, dtype, scale", [(5120, np.int8, 127), (5121, np.uint8, 255),
                                                     (5122, np.int16, 32767), (5123, np.uint16, 65535)])
def test_normalized_integer_rotations_are_read_as_the_specification_scales_them(tmp_path, component, dtype, scale):
    """Animation outputs may be normalised bytes and shorts (signed: max(c / 127, -1)); they were
    read right before this pass, and this keeps them so."""
    quats = np.round(np.asarray([STILL, TURN]) * scale).astype(dtype)
    src = gltf_files.write(tmp_path / "quantised.gltf", _quantised(quats, component, dtype))
    import formats

    z = formats.open(src).read().channels[1, 3]  # Zrotation of the root at key 1
    expected = np.degrees(2 * np.arctan2(quats[1, 2] / scale, quats[1, 3] / scale))
    np.testing.assert_allclose(z, expected, atol=1e-9)



# ------------------------------------------------------------------ an external buffer's size bounded


def test_an_external_buffer_larger_than_the_limit_is_refused_before_it_is_read(tmp_path, monkeypatch):
    """A buffer file is read whole, and a sparse file claims any size for free: a byteLength of
    1 TB over a sparse 1 TB buf.bin (80 bytes of it used) read until memory ran out. An external
    buffer is read with at most MAX_BUFFER_FILE_BYTES (1 GiB); here 1 MiB, against a 64 MiB file."""
    from tests.support import memory
    import formats
    import formats.gltf as gltf_module

    default = getattr(gltf_module, "MAX_BUFFER_FILE_BYTES", None)
    monkeypatch.setattr(gltf_module, "MAX_BUFFER_FILE_BYTES", 1 << 20, raising=False)
    doc = gltf_files.animated([0.0, 1.0], [STILL, TURN])
    blob = gltf_files.buffer_bytes(doc)
    with open(tmp_path / "buf.bin", "wb") as fp:
        fp.write(blob)
        fp.truncate(64 << 20)  # sparse: 64 MiB on paper
    doc["buffers"][0] = {"byteLength": 64 << 20, "uri": "buf.bin"}
    src = gltf_files.write(tmp_path / "sparse_buffer.gltf", doc)
    with memory.traced() as mem, pytest.raises(formats.FormatError, match="byteLength of 67108864, more than "
                                                                            "the 1048576 bytes"):
        formats.open(src).read()
    assert mem.peak < 8 << 20, mem.peak
    assert default == 1 << 30


# ------------------------------------------------------------------ GLB containers


def _glb(tmp_path) -> bytes:
    doc = gltf_files.animated([0.0, 1.0], [STILL, TURN])
    return open(gltf_files.write(tmp_path / "take.glb", doc), "rb").read()


@pytest.mark.parametrize("case, change, words", [
    ("short_header", lambda b: b[:8] + (60).to_bytes(4, "little") + b[12:],
     ["@8", "the GLB header says the file is 60 bytes"]),
    ("long_header", lambda b: b[:8] + (2**32 - 1).to_bytes(4, "little") + b[12:], ["cut short"]),
    ("long_bin_chunk", lambda b: b[:-48] + (2**32 - 1).to_bytes(4, "little") + b[-44:],
     ["a GLB chunk of 4294967295 bytes runs past the end of the file"]),
])
def test_a_glb_whose_lengths_disagree_with_the_file_is_refused_saying_so(tmp_path, case, change, words):
    """A header length shorter than the file dropped the chunks past it ('buffer 0 has no uri
    and there is no GLB binary chunk'); a header or BIN chunk length past the end of the file
    was read as if it were right, exit 0."""
    src = tmp_path / f"{case}.glb"
    src.write_bytes(change(_glb(tmp_path)))
    refused(convert(src, tmp_path / "out.bvh"), f"{case}.glb", *words)


# ------------------------------------------------------------------ a --map bone map's names in messages


@pytest.mark.parametrize("name", ["Hips" * 250_000, "\x1b]0;owned\x07Hips"])
def test_a_bone_map_naming_a_joint_that_is_not_there_quotes_it_briefly(tmp_path, name):
    """'the source skeleton has no joint ...' held the map's name whole (a million characters)."""
    import json

    from tests.support.paths import DATA

    bone_map = tmp_path / "map.json"
    bone_map.write_text(json.dumps({name: "Hips"}))
    walk = str(DATA / "walk.bvh")
    r = main_cli("retarget", walk, "--to", walk, "--map", str(bone_map), "-o", str(tmp_path / "out.ndjson"))
    line = refused(r, "the source skeleton has no joint")
    assert len(line) < 300 and "\x1b" not in line and "\x07" not in line, line[:300]


# ------------------------------------------------------------------ accessors shared by many samplers


def test_samplers_sharing_one_accessor_hold_one_copy_of_it(tmp_path, monkeypatch):
    """A 668 KB file whose 1,000 joints' tracks share one sampler of 20,000 keys took 1.77 GB
    (each track read its own float64 copy of the keys and values) before the take's own size was
    checked. Here 100 joints share 4,096 keys, and the take limit is lowered so that the take is
    refused: what was read before that is one copy (old: 100 copies, a 17 MB peak)."""
    import formats
    import formats.gltf as gltf_module
    from tests.support import memory

    monkeypatch.setattr(gltf_module, "MAX_TAKE_VALUES", 1 << 20)
    keys = 4096
    doc = gltf_files.animated(np.arange(keys) / 30.0, np.tile(STILL, (keys, 1)), joints=100)
    doc["animations"][0]["channels"] = [{"sampler": 0, "target": {"node": j, "path": "rotation"}}
                                        for j in range(100)]
    src = gltf_files.write(tmp_path / "shared.gltf", doc)
    with memory.traced() as mem, pytest.raises(formats.FormatError, match="4096 frames of 303 channels"):
        formats.open(src).read()
    assert mem.peak < 6 << 20, mem.peak


def test_key_times_shared_by_many_samplers_count_once_towards_the_resampling_limit(tmp_path):
    """The resampling limit is 1,000 frames for each key the file holds; 200 tracks sharing
    four key times [0, 1, 2, 10000] ms counted 800 keys, so 10,001 frames were made from four
    numbers (by the same arithmetic, 43 joints' 86 tracks sharing 13 key times reach the
    1,000,000-frame limit: a 1 GiB take from a file of a few KB)."""
    doc = gltf_files.animated([0.0, 0.001, 0.002, 10.0], [STILL, TURN, STILL, TURN], joints=200)
    doc["animations"][0]["channels"] = [{"sampler": 0, "target": {"node": j, "path": "rotation"}}
                                        for j in range(200)]
    src = gltf_files.write(tmp_path / "shared_keys.gltf", doc)
    refused(convert(src, tmp_path / "out.bvh"), "shared_keys.gltf", "would make 10001 frames", "at most 4000",
            "the 4 keys the file holds")
