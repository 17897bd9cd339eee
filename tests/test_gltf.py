"""Animated glTF (formats.gltf, formats.glb): valid by Khronos' validator, read back by three.js.

The validator and three.js are npm packages run with Node.js (tests/support/node.py;
.ci/run installs them); those tests skip, saying so, where they are absent.
"""

from __future__ import annotations

import dataclasses
import json
import struct
import sys

import numpy as np
import pytest

import formats
from formats.errors import MissingLibraryError
from formats.rotations import change_of_basis
from hal.kinematics import forward
from tests.support.cli import main_cli
from tests.support.node import three_world_positions, validate_gltf
from tests.support.paths import DATA, corpus_files
from tests.support.takes import declared_z_up

WALK = DATA / "walk.bvh"
BVHS = [WALK] + corpus_files("*.bvh")


def read_motion(path, units="cm"):
    return dataclasses.replace(formats.open(path).read(), units=units)


def gltf_json(data: bytes) -> tuple[dict, bytes]:
    """The JSON chunk and the binary chunk of a GLB (read by hand: the layout is simple)."""
    magic, version, length = struct.unpack_from("<4sII", data)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    n, kind = struct.unpack_from("<I4s", data, 12)
    assert kind == b"JSON"
    doc = json.loads(data[20:20 + n])
    m, kind = struct.unpack_from("<I4s", data, 20 + n)
    assert kind == b"BIN\0"
    return doc, data[28 + n:28 + n + m]


def accessor(doc: dict, blob: bytes, index: int) -> np.ndarray:
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = {5126: np.float32, 5123: np.uint16, 5125: np.uint32}[acc["componentType"]]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc["type"]]
    a = np.frombuffer(blob, dtype, acc["count"] * width, view.get("byteOffset", 0) + acc.get("byteOffset", 0))
    return a.reshape(acc["count"], width) if width > 1 else a


def gltf_fk(motion) -> np.ndarray:
    """Our fk of ``motion`` in glTF's space: metres, Y up, +Z forward."""
    from formats import units

    up = motion.up or "y"
    basis = change_of_basis(up, motion.forward or ("-y" if up == "z" else "z"), "y", "z")
    return forward(motion.skeleton, motion.channels) * units.scale(motion.units, "m") @ basis.T


# --------------------------------------------------------------------------- what is written


def test_the_sample_as_glb_has_one_skin_over_every_joint_and_an_animation_per_channel(tmp_path):
    motion = read_motion(WALK)
    out = tmp_path / "walk.glb"
    formats.open(out, writing=True).write(motion)
    doc, blob = gltf_json(out.read_bytes())
    skel = motion.skeleton
    assert [n["name"] for n in doc["nodes"][:len(skel)]] == skel.names
    assert len(doc["skins"]) == 1 and doc["skins"][0]["joints"] == list(range(len(skel)))
    figure = doc["nodes"][len(skel)]
    assert figure["mesh"] == 0 and figure["skin"] == 0 and len(skel) in doc["scenes"][0]["nodes"]
    prim = doc["meshes"][0]["primitives"][0]
    assert {"POSITION", "NORMAL", "JOINTS_0", "WEIGHTS_0"} <= set(prim["attributes"])
    normals = accessor(doc, blob, prim["attributes"]["NORMAL"])
    assert np.allclose(np.linalg.norm(normals, axis=1), 1, atol=1e-6)
    # inverse bind matrices: the inverse of each joint's rest world transform
    ibm = accessor(doc, blob, doc["skins"][0]["inverseBindMatrices"]).reshape(-1, 4, 4)
    rest = gltf_fk(dataclasses.replace(motion, channels=np.zeros((1, skel.channel_count))))[0]
    assert np.allclose(ibm[:, 3, :3], -rest, atol=1e-6)
    (anim,) = doc["animations"]
    paths = [(c["target"]["node"], c["target"]["path"]) for c in anim["channels"]]
    rotated = [j for j in range(len(skel)) if skel.rotation_order(j)]
    assert sorted(j for j, p in paths if p == "rotation") == rotated
    assert [j for j, p in paths if p == "translation"] == [0]  # the root's
    assert {s["interpolation"] for s in anim["samplers"]} == {"LINEAR"}
    times = accessor(doc, blob, anim["samplers"][0]["input"])
    assert len(times) == motion.frame_count
    assert np.allclose(times, np.arange(motion.frame_count) * motion.frame_time, atol=1e-6)


def test_rotations_are_unit_quaternions_with_no_sign_flip_between_frames(tmp_path):
    motion = read_motion(WALK)
    # a joint turning through a full turn and more: matrix_to_quat alone would flip sign at 180 degrees
    ch = motion.channels.copy()
    col = motion.skeleton.channel_names.index("Chest.Yrotation")
    ch[:, col] = np.linspace(0, 540, motion.frame_count)
    out = tmp_path / "spin.glb"
    formats.open(out, writing=True).write(dataclasses.replace(motion, channels=ch))
    doc, blob = gltf_json(out.read_bytes())
    anim = doc["animations"][0]
    checked = 0
    for c in anim["channels"]:
        if c["target"]["path"] != "rotation":
            continue
        q = accessor(doc, blob, anim["samplers"][c["sampler"]]["output"]).astype(np.float64)
        assert np.allclose(np.linalg.norm(q, axis=1), 1, atol=1e-6)
        assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0), doc["nodes"][c["target"]["node"]]["name"]
        checked += 1
    assert checked == len([j for j in range(len(motion.skeleton)) if motion.skeleton.rotation_order(j)])


def test_a_z_up_take_is_turned_to_y_up(tmp_path):
    """The same motion declared Z up (offsets and rotations re-expressed) writes the same figure."""
    motion = read_motion(WALK, "m")
    turned = declared_z_up(motion)
    a, b = tmp_path / "y.glb", tmp_path / "z.glb"
    formats.open(a, writing=True).write(motion)
    formats.open(b, writing=True).write(turned)
    (da, ba), (db, bb) = gltf_json(a.read_bytes()), gltf_json(b.read_bytes())
    for i in range(len(da["accessors"])):
        assert np.allclose(accessor(da, ba, i), accessor(db, bb, i), atol=2e-6), da["accessors"][i]


def test_gltf_is_one_json_file_with_the_same_document(tmp_path):
    motion = read_motion(WALK)
    formats.open(tmp_path / "w.gltf", writing=True).write(motion)
    formats.open(tmp_path / "w.glb", writing=True).write(motion)
    doc = json.loads((tmp_path / "w.gltf").read_text())
    glb, blob = gltf_json((tmp_path / "w.glb").read_bytes())
    assert doc["buffers"][0]["uri"].startswith("data:application/octet-stream;base64,")
    assert doc["buffers"][0]["byteLength"] == glb["buffers"][0]["byteLength"] == len(blob)
    assert {k: v for k, v in doc.items() if k != "buffers"} == {k: v for k, v in glb.items() if k != "buffers"}


def test_a_take_without_declared_units_is_refused_naming_from_units(tmp_path):
    r = main_cli("convert", str(WALK), str(tmp_path / "walk.glb"))
    assert r.returncode == 2
    msg = r.stderr.decode()
    assert "--from-units" in msg and str(tmp_path / "walk.glb") in msg and ".mocapctl-" not in msg
    assert not list(tmp_path.iterdir())  # nothing left behind
    r = main_cli("convert", str(WALK), str(tmp_path / "walk.glb"), "--from-units", "cm")
    assert r.returncode == 0, r.stderr


def test_markers_are_written_once_solved_onto_a_hierarchy(tmp_path):
    out = tmp_path / "aoa.glb"
    r = main_cli("convert", str(DATA / "walk.aoa"), str(out), "--from-units", "cm")
    assert r.returncode == 2 and b"--hierarchy" in r.stderr
    r = main_cli("convert", str(DATA / "walk.aoa"), str(out), "--hierarchy", str(WALK), "--from-units", "cm")
    assert r.returncode == 0, r.stderr
    doc, _ = gltf_json(out.read_bytes())
    assert len(doc["skins"][0]["joints"]) == len(formats.read_hierarchy(WALK))


# --------------------------------------------------------------------------- reading it back


@pytest.mark.parametrize("src", BVHS, ids=[p.stem for p in BVHS])
def test_what_we_write_reads_back_as_the_same_motion(tmp_path, src):
    motion = read_motion(src)
    out = tmp_path / "take.glb"
    formats.open(out, writing=True).write(motion)
    back = formats.open(out).read()
    assert back.units == "m" and (back.up, back.forward) == ("y", "z")
    assert back.frame_count == motion.frame_count
    assert back.frame_time == pytest.approx(motion.frame_time, rel=1e-6)
    assert back.skeleton.names == motion.skeleton.names
    assert [j.end_site for j in back.skeleton.joints] == [j.end_site for j in motion.skeleton.joints]
    ours = gltf_fk(motion)
    height = float(np.ptp(ours[..., 1], axis=1).max())
    assert np.abs(forward(back.skeleton, back.channels) - ours).max() <= 1e-6 * height


def test_a_gltf_with_an_armature_node_above_the_joints_folds_it_into_the_root(tmp_path):
    """Blender writes an 'Armature' node (here turned -90 degrees about X and scaled 0.01, as a
    Z-up rig in centimetres is) above the root joint: what it does to the joints is kept."""
    from formats.rotations import quat_to_matrix

    motion = read_motion(WALK)
    src = tmp_path / "w.gltf"
    formats.open(src, writing=True).write(motion)
    doc = json.loads(src.read_text())
    half = np.sqrt(0.5)
    doc["nodes"].append({"name": "Armature", "children": [0], "rotation": [-half, 0, 0, half],
                         "scale": [0.01, 0.01, 0.01], "translation": [1.0, 2.0, 3.0]})
    doc["scenes"][0]["nodes"] = [len(doc["nodes"]) - 1, len(motion.skeleton)]
    out = tmp_path / "armature.gltf"
    out.write_text(json.dumps(doc))
    back = formats.open(out).read()
    turn = quat_to_matrix(np.array([half, -half, 0, 0]))
    want = np.array([1.0, 2.0, 3.0]) + 0.01 * gltf_fk(motion) @ turn.T
    assert np.abs(forward(back.skeleton, back.channels) - want).max() <= 1e-8


def test_convert_takes_glb_to_bvh(tmp_path):
    glb = tmp_path / "walk.glb"
    assert main_cli("convert", str(WALK), str(glb), "--from-units", "cm").returncode == 0
    bvh = tmp_path / "walk.bvh"
    r = main_cli("convert", str(glb), str(bvh), "--units", "cm")
    assert r.returncode == 0, r.stderr
    back = formats.open(bvh).read()
    motion = formats.open(WALK).read()
    assert np.abs(forward(back.skeleton, back.channels) - forward(motion.skeleton, motion.channels)).max() < 1e-3
    # a GLB is told by its first bytes, whatever its name
    odd = tmp_path / "walk.bin"
    odd.write_bytes(glb.read_bytes())
    assert formats.open(odd).properties.name == "glb"


@pytest.mark.parametrize("data, words", [
    (b"glTF\x02\0\0\0\x0c\0\0\0", "shorter than its header"),
    (b"glTF\x02\0\0\0\x14\0\0\0\0\0\0\0BIN\0", "without a JSON chunk"),
    (b'{"asset": {"version": "1.0"}}', "not a glTF 2.0 document"),
    (b'{"asset": {"version": "2.0"}, "nodes": [{}]}', "0 skins"),
    (b"{not json", "not glTF JSON"),
])
def test_bad_gltf_is_a_format_error_naming_the_file(tmp_path, data, words):
    p = tmp_path / "bad.gltf"
    p.write_bytes(data)
    r = main_cli("info", str(p))
    assert r.returncode == 2, r.stderr
    assert words in r.stderr.decode() and "bad.gltf" in r.stderr.decode()


def test_without_pygltflib_the_error_names_the_extra(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "pygltflib", None)  # import fails as if not installed
    monkeypatch.delitem(sys.modules, "formats.gltf", raising=False)
    monkeypatch.delitem(sys.modules, "formats.glb", raising=False)
    monkeypatch.delattr(formats, "gltf", raising=False)
    monkeypatch.delattr(formats, "glb", raising=False)
    with pytest.raises(MissingLibraryError, match=r"pip install 'mocapctl\[gltf\]'") as e:
        formats.open(tmp_path / "x.glb", writing=True).write(read_motion(WALK))
    assert e.value.exit_code == 1


# --------------------------------------------------------------------------- Khronos' validator


def test_every_bvh_passes_the_khronos_validator(tmp_path):
    paths = []
    for src in BVHS:
        for ext in (".glb", ".gltf") if src == WALK else (".glb",):
            out = tmp_path / (src.stem + ext)
            formats.open(out, writing=True).write(read_motion(src))
            paths.append(out)
    solved = tmp_path / "walk_aoa.glb"
    assert main_cli("convert", str(DATA / "walk.aoa"), str(solved), "--hierarchy", str(WALK),
                    "--from-units", "cm").returncode == 0
    paths.append(solved)
    reports = validate_gltf(*paths)
    assert len(reports) == len(paths)
    bad = {r["file"]: r["messages"][:5] for r in reports if r["errors"] or r["warnings"]}
    assert bad == {}


# --------------------------------------------------------------------------- three.js reads it


@pytest.mark.parametrize("src", BVHS, ids=[p.stem for p in BVHS])
def test_three_js_gltfloader_puts_every_joint_where_our_fk_does(tmp_path, src):
    motion = read_motion(src)
    out = tmp_path / "take.glb"
    formats.open(out, writing=True).write(motion)
    n = motion.frame_count
    frames = sorted({0, 1, n // 3, n // 2, n - 1})
    assert_joints_where_fk_puts_them(three_world_positions(out, frames), motion, frames)


def assert_joints_where_fk_puts_them(seen: dict, motion, frames) -> None:
    """A reader's joint world positions (``gltf_three_eval.mjs``) against our fk: 1e-5 of the height."""
    skel = motion.skeleton
    assert seen["nodes"][:len(skel)] == skel.names
    assert seen["skins"] == [list(range(len(skel)))]
    ours = gltf_fk(motion)
    height = float(np.ptp(ours[..., 1], axis=1).max())
    for f in frames:
        theirs = np.array(seen["frames"][str(f)][:len(skel)], dtype=np.float64)
        err = np.abs(theirs - ours[f]).max()
        assert err <= 1e-5 * height, (f, err / height)


def test_three_js_in_headless_chromium_reads_the_same_joints(tmp_path):
    """The loader in a real browser (Chromium's JavaScript engine and fetch, an import map) puts
    the joints where our fk does, as under Node.js."""
    from tests.support.three import browser_world_positions

    motion = read_motion(WALK)
    out = tmp_path / "walk.glb"
    formats.open(out, writing=True).write(motion)
    frames = [0, 45, 90, motion.frame_count - 1]
    assert_joints_where_fk_puts_them(browser_world_positions(out, frames), motion, frames)
