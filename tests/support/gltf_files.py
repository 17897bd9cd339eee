"""Crafted glTF documents for the reader's tests: a chain of joints, an animated one, the sample's.

Each function returns the document as a dict (its buffer a base64 data URI unless said);
``write`` puts one in a file (``.gltf``, or ``.glb`` with the buffer as the binary chunk).
"""

from __future__ import annotations

import base64
import json
import struct

import numpy as np

from tests.support.paths import DATA

FLOAT = 5126


def data_uri(blob: bytes) -> str:
    return "data:application/octet-stream;base64," + base64.b64encode(blob).decode("ascii")


def chain(joints: int) -> dict:
    """``joints`` nodes, each the child of the one before, one skin over them, no animation."""
    nodes = [{"name": f"j{i}", "translation": [0.0, 0.1, 0.0]} for i in range(joints)]
    for i in range(joints - 1):
        nodes[i]["children"] = [i + 1]
    return {"asset": {"version": "2.0"}, "nodes": nodes, "skins": [{"joints": list(range(joints))}]}


def animated(times, rotations, joints: int = 2) -> dict:
    """A chain of ``joints`` whose root turns: one rotation track (keys ``times``, values
    ``rotations``, quaternions x, y, z, w), LINEAR; buffer 0 holds the keys then the values."""
    doc = chain(joints)
    keys = np.asarray(times, dtype=np.float32).tobytes()
    values = np.asarray(rotations, dtype=np.float32).tobytes()
    blob = keys + values
    doc["buffers"] = [{"byteLength": len(blob), "uri": data_uri(blob)}]
    doc["bufferViews"] = [{"buffer": 0, "byteOffset": 0, "byteLength": len(keys)},
                          {"buffer": 0, "byteOffset": len(keys), "byteLength": len(values)}]
    doc["accessors"] = [{"bufferView": 0, "componentType": FLOAT, "count": len(times), "type": "SCALAR"},
                        {"bufferView": 1, "componentType": FLOAT, "count": len(rotations), "type": "VEC4"}]
    doc["animations"] = [{"samplers": [{"input": 0, "output": 1}],
                          "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}]}]
    return doc


def buffer_bytes(doc: dict, index: int = 0) -> bytes:
    """What buffer ``index``'s data URI holds."""
    return base64.b64decode(doc["buffers"][index]["uri"].partition(",")[2])


def sample(tmp_path) -> dict:
    """The sample take (data/walk.bvh, in centimetres) as we write it to glTF."""
    from tests.support.cli import main_cli

    out = tmp_path / "walk_sample.gltf"
    r = main_cli("convert", str(DATA / "walk.bvh"), str(out), "--from-units", "cm", "--force")
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


def write(path, doc: dict) -> str:
    """``doc`` into ``path``: JSON, or a GLB (``.glb``) whose binary chunk is buffer 0 when that
    buffer is a data URI. Returns the path as a string."""
    path = str(path)
    if not path.endswith(".glb"):
        with open(path, "w") as fp:
            json.dump(doc, fp)
        return path
    doc = json.loads(json.dumps(doc))
    blob = b""
    if doc.get("buffers") and str(doc["buffers"][0].get("uri", "")).startswith("data:"):
        blob = buffer_bytes(doc)
        del doc["buffers"][0]["uri"]
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    blob += b"\0" * (-len(blob) % 4)
    chunks = struct.pack("<I4s", len(text), b"JSON") + text
    if blob:
        chunks += struct.pack("<I4s", len(blob), b"BIN\0") + blob
    with open(path, "wb") as fp:
        fp.write(struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks)
    return path


def glb_of_json_text(path, text: bytes) -> str:
    """A GLB whose JSON chunk is ``text`` as it is (valid JSON or not)."""
    text += b" " * (-len(text) % 4)
    chunk = struct.pack("<I4s", len(text), b"JSON") + text
    with open(path, "wb") as fp:
        fp.write(struct.pack("<4sII", b"glTF", 2, 12 + len(chunk)) + chunk)
    return str(path)
