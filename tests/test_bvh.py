"""BVH reading and writing: real exporters' files, the variants they write, errors, round trips."""

from __future__ import annotations

import io
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from formats import FormatError, bvh
from formats.model import Joint, Motion, Skeleton
from tests.support.paths import DATA, ROOT, corpus_files

SMALL = """HIERARCHY
ROOT Hips
{
\tOFFSET 0.0 0.0 0.0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT LeftHip
\t{
\t\tOFFSET 5.0 0.0 0.0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0.0 -3.5 -1.5
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.0333333
1 2 3 4 5 6 7 8 9
-1 -2 -3 -4 -5 -6 -7 -8 -9.5
"""
# line numbers in SMALL: OFFSET of LeftHip is line 8, CHANNELS line 9, frame lines 19-20


def file_facts(path):
    """What a BVH file says, counted independently of the parser: joints, channels, data."""
    text = path.read_bytes().decode("utf-8", "replace").lstrip("\ufeff")
    head, _, motion = re.split(r"^\s*(MOTION)\s*$", text, maxsplit=1, flags=re.M)
    joints = len(re.findall(r"^\s*(?:ROOT|JOINT)\s", head, flags=re.M))
    end_sites = len(re.findall(r"^\s*End\s+Site", head, flags=re.M | re.I))
    channels = sum(int(n) for n in re.findall(r"CHANNELS\s+(\d+)", head))
    lines = [ln for ln in motion.splitlines() if ln.strip()]
    frames = int(lines[0].split(":")[1])
    values = [[float(t) for t in ln.split()] for ln in lines[2:]]
    return joints, end_sites, channels, frames, np.array(values).reshape(len(values), channels)


# -- the real-world corpus ----------------------------------------------------

@pytest.mark.parametrize("path", corpus_files("*.bvh"), ids=lambda p: p.name)
def test_corpus_files_read_with_the_counts_and_values_in_the_file(path, corpus):
    joints, end_sites, channels, frames, values = file_facts(path)
    motion = bvh.read(path)
    skel = motion.skeleton
    assert sum(not j.end_site for j in skel.joints) == joints
    assert sum(j.end_site for j in skel.joints) == end_sites
    assert skel.channel_count == channels
    assert motion.channels.shape == (frames, channels)
    # bit for bit what float() makes of each token
    assert np.array_equal(motion.channels, values)
    assert motion.channels.tobytes() == values.tobytes()


def test_cmu_file_matches_the_manifest(corpus):
    motion = bvh.read(corpus / "cmu_01_01_cgspeed_mb.bvh")
    skel = motion.skeleton
    assert sum(not j.end_site for j in skel.joints) == 31 and skel.channel_count == 96
    assert motion.frame_count == 2752 and motion.frame_rate == 120.0  # .0083333 is 1/120
    assert skel.rotation_order(0) == "ZYX"
    assert skel.joints[1].offset == (0.0, 0.0, 0.0)


def test_corpus_variants(corpus):
    mixamo = bvh.read(corpus / "mixamo_mixamorig_freebvh.bvh").skeleton
    assert mixamo.names[0] == "mixamorig:Hips"
    head_top = mixamo.index("mixamorig:HeadTop_End")
    assert mixamo.joints[head_top].channels and not mixamo.joints[head_top].end_site
    assert mixamo.joints[head_top + 1].name == "mixamorig:HeadTop_End_End"
    elephant = bvh.read(corpus / "truebones_elephant_idle1_allpos.bvh").skeleton
    assert all(len(j.channels) == 6 for j in elephant.joints if not j.end_site)
    sinus = bvh.read(corpus / "fairmotion_sinusoidal_xyz_noendsite.bvh")
    assert not any(j.end_site for j in sinus.skeleton.joints)
    assert sinus.frame_time == 0.016666666666666666
    crlf = bvh.read(corpus / "mocapbank_crlf_zxy.bvh")
    assert crlf.frame_count == 455 and crlf.skeleton.rotation_order(0) == "ZXY"
    assert bvh.read(corpus / "mixamo_blender_keyframes_ft1.bvh").frame_time == 1.0


@pytest.mark.parametrize("path", corpus_files("*.bvh"), ids=lambda p: p.name)
def test_corpus_round_trip_keeps_hierarchy_and_values(path, corpus):
    motion = bvh.read(path)
    again = bvh.loads(bvh.dumps(motion, precision=None))
    assert again.skeleton == motion.skeleton
    assert again.frame_time == motion.frame_time
    assert again.channels.tobytes() == motion.channels.tobytes()
    rounded = bvh.loads(bvh.dumps(motion, precision=6))
    assert np.allclose(rounded.channels, motion.channels, rtol=0, atol=5.1e-7)


def test_the_header_and_the_chunks_agree_with_read(corpus):
    path = corpus / "cmu_01_01_cgspeed_mb.bvh"
    motion = bvh.read(path)
    header = bvh.Bvh(path).header()
    assert header == motion.header().replace(frame_count=2752)  # the skeleton, the rate, the axes
    blocks = list(bvh.Bvh(path).chunks(1000))
    assert [b.frame_count for b in blocks] == [1000, 1000, 752]
    assert all(b.skeleton == motion.skeleton and b.frame_time == motion.frame_time for b in blocks)
    assert np.array_equal(np.concatenate([b.channels for b in blocks]), motion.channels)


# -- variants real exporters write --------------------------------------------

def test_small_file_reads_as_documented():
    m = bvh.loads(SMALL, "small.bvh")
    assert m.skeleton.names == ["Hips", "LeftHip", "LeftHip_End"]
    assert m.skeleton.joints[2] == Joint("LeftHip_End", 1, (0.0, -3.5, -1.5), (), True)
    assert m.channels[1, 8] == -9.5 and m.frame_time == 1 / 30  # 0.0333333 is 1/30


@pytest.mark.parametrize("variant", [
    lambda s: s.replace("\n", "\r\n"),
    lambda s: "\ufeff" + s,
    lambda s: s.replace(" ", "\t"),
    lambda s: s.replace("End Site", "End site"),
    lambda s: s.replace("Frame Time: ", "Frame Time:"),
    lambda s: s.replace("Frames: 2", "Frames:\t2"),
    lambda s: s + "\n\n   \n",
    lambda s: s.replace("MOTION\n", "MOTION\n\n").replace("HIERARCHY\n", "HIERARCHY\n\n"),
    lambda s: s.replace("1 2 3", "1e0 2.0E+00 30e-1"),
    lambda s: s.replace("ROOT Hips\n{", "ROOT Hips {"),
], ids=["crlf", "bom", "tabs", "End site", "Frame Time:.x", "tab after Frames:", "trailing blanks",
        "blank lines", "scientific", "brace on name line"])
def test_variants_read_the_same(variant):
    plain = bvh.loads(SMALL)
    other = bvh.loads(variant(SMALL))
    assert other.skeleton == plain.skeleton
    assert np.array_equal(other.channels, plain.channels)
    assert other.frame_time == plain.frame_time


def test_several_roots_mixed_orders_names_with_spaces_and_leaf_without_end_site():
    text = """HIERARCHY
ROOT Left Hand
{
  OFFSET 1 2 3
  CHANNELS 6 Zposition Xposition Yposition Yrotation Xrotation Zrotation
  JOINT mixamorig:Finger 1
  {
    OFFSET 0 1 0
    CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
  }
}
ROOT Prop
{
  OFFSET 0 0 0
  CHANNELS 3 Xrotation Zrotation Yrotation
}
MOTION
Frames: 1
Frame Time: 0.01
""" + " ".join(str(i) for i in range(15)) + "\n"
    m = bvh.loads(text)
    skel = m.skeleton
    assert skel.names == ["Left Hand", "mixamorig:Finger 1", "Prop"]
    assert skel.roots == [0, 2] and skel.parents.tolist() == [-1, 0, -1]
    assert [skel.rotation_order(i) for i in range(3)] == ["YXZ", "XYZ", "XZY"]
    assert m.channels.tolist() == [list(map(float, range(15)))]
    assert bvh.loads(bvh.dumps(m)).skeleton == skel


def test_zero_frames():
    m = bvh.loads(SMALL.split("MOTION")[0] + "MOTION\nFrames: 0\nFrame Time: 0.01\n")
    assert m.channels.shape == (0, 9)
    assert bvh.loads(bvh.dumps(m)).channels.shape == (0, 9)


def test_read_accepts_paths_and_binary_and_text_files(tmp_path):
    path = tmp_path / "small.bvh"
    path.write_text(SMALL)
    for source in (path, str(path), io.BytesIO(SMALL.encode()), io.StringIO(SMALL)):
        assert bvh.read(source).channels.shape == (2, 9)


def test_the_header_does_not_read_frame_data():
    header = bvh.Bvh(io.BytesIO(SMALL.replace("1 2 3", "garbage").encode())).header()
    assert len(header.skeleton) == 3 and header.frame_count == 2


# -- errors: file, line, what was expected ------------------------------------

ERRORS = [
    (lambda s: s.replace("OFFSET 5.0 0.0 0.0", "OFFSET 5.0 0.0"), 8,
     "expected OFFSET with 3 numbers, got 2"),
    (lambda s: s.replace("CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation"), 9,
     "CHANNELS 4 lists 3 channel names"),
    (lambda s: s.replace("3 Zrotation Xrotation", "3 Zrot Xrotation"), 9, "unknown channel 'Zrot'"),
    (lambda s: s.replace("\t}\n}\nMOTION", "\t}\nMOTION"), 15, "expected OFFSET, CHANNELS"),
    (lambda s: s.replace("MOTION", "}\nMOTION"), 16, "unbalanced braces"),
    (lambda s: s.split("MOTION")[0].rstrip("}\n\t"), 12, "file ends early"),
    (lambda s: s.replace("7 8 9\n", "7 8\n"), 19, "frame line has 8 values, expected 9"),
    (lambda s: s.replace("Frames: 2", "Frames: 3"), 20, "Frames: 3 but the file has only 2"),
    (lambda s: s.replace("Frames: 2", "Frames: 1"), 20, "more frame lines than Frames: 1"),
    (lambda s: s.replace("-4 -5", "-4 x5"), 20, "expected a number, got 'x5'"),
    (lambda s: s.replace("-4 -5", "-4 nan"), 20, "expected a number, got 'nan'"),
    (lambda s: s.replace("-4 -5", "-4 inf"), 20, "expected a number, got 'inf'"),
    (lambda s: s.replace("-4 -5", "-4 1e999"), 20, "out of range"),
    (lambda s: s.replace("-4 -5", "-4 1_0"), 20, "expected a number"),
    (lambda s: s.replace("0.0 -3.5", "0.0 -3,5"), 12, "expected an OFFSET number"),
    (lambda s: s.replace("Frame Time: 0.0333333", "Frame Time: fast"), 18, "Frame Time"),
    (lambda s: s.replace("Frames: 2", "Frame: 2"), 17, "expected Frames"),
    (lambda s: s.replace("HIERARCHY", "HIERARCHIE"), 1, "expected HIERARCHY"),
    (lambda s: s.replace("End Site", "End Sight"), 10, "expected 'End Site'"),
]


@pytest.mark.parametrize("mutate,line,message", ERRORS, ids=[e[2][:30] for e in ERRORS])
def test_bad_input_names_file_line_and_what_was_expected(mutate, line, message):
    with pytest.raises(FormatError) as err:
        bvh.loads(mutate(SMALL), "walk.bvh")
    assert err.value.path == "walk.bvh" and err.value.line == line, str(err.value)
    assert message in str(err.value)
    assert str(err.value).startswith(f"walk.bvh:{line}: ")


def test_error_names_the_path_it_read(tmp_path):
    path = tmp_path / "walk.bvh"
    path.write_text(SMALL.replace("OFFSET 5.0 0.0 0.0", "OFFSET 5.0"))
    with pytest.raises(FormatError, match=r"walk\.bvh:8: expected OFFSET with 3 numbers, got 1"):
        bvh.read(path)


def test_a_header_claiming_billions_of_frames_fails_without_allocating_for_them():
    text = SMALL.replace("Frames: 2", "Frames: 900000000000")
    with pytest.raises(FormatError, match="Frames: 900000000000 but the file has only 2"):
        bvh.loads(text)
    assert bvh.Bvh(io.BytesIO(text.encode())).header().frame_count == 900000000000
    with pytest.raises(FormatError, match="only 2"):
        list(bvh.Bvh(io.BytesIO(text.encode())).chunks(4096))


def test_chunks_yield_good_frames_before_a_late_error():
    body = "\n".join(" ".join(["1"] * 9) for _ in range(20000))  # 360 kB: several blocks
    text = SMALL.split("Frames")[0] + f"Frames: 20001\nFrame Time: 0.1\n{body}\n1 2\n"
    got = []
    with pytest.raises(FormatError, match=r":20019: frame line has 2 values, expected 9"):
        for chunk in bvh.Bvh(io.BytesIO(text.encode())).chunks(4):
            got.append(chunk.channels)
    assert all(len(b) == 4 for b in got) and len(got) >= 1000
    assert np.all(np.concatenate(got) == 1.0)


# -- round trips and properties -----------------------------------------------

NAMES = st.text(st.characters(codec="utf-8", exclude_categories=("Cs", "Cc", "Zl", "Zp")),
                min_size=1, max_size=8).map(str.strip).filter(
                    lambda n: n and not n.endswith("{") and n == n.strip())
FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)
ORDERS = st.permutations(["Xrotation", "Yrotation", "Zrotation"])


@st.composite
def motions(draw):
    joints = []
    for i in range(draw(st.integers(1, 6))):
        parent = -1 if i == 0 else draw(st.integers(-1, i - 1))
        if parent >= 0 and draw(st.booleans()) and not joints[parent].end_site:
            joints.append(Joint(f"{joints[parent].name}_End", parent,
                                tuple(draw(st.tuples(FINITE, FINITE, FINITE))), (), True))
            continue
        chans = tuple(draw(ORDERS))
        if draw(st.booleans()):
            chans = ("Xposition", "Yposition", "Zposition") + chans
        joints.append(Joint(draw(NAMES), parent,
                            tuple(draw(st.tuples(FINITE, FINITE, FINITE))), chans))
    # an End Site must be a leaf and must not be a root: re-home children of end sites
    fixed = []
    for j in joints:
        p = j.parent
        while p >= 0 and fixed[p].end_site:
            p = fixed[p].parent
        fixed.append(Joint(j.name, p, j.offset, j.channels, j.end_site and p >= 0))
    skel = Skeleton(tuple(_depth_first(fixed)))
    frames = draw(st.integers(0, 4))
    values = draw(st.lists(FINITE, min_size=frames * skel.channel_count,
                           max_size=frames * skel.channel_count))
    channels = np.array(values, dtype=np.float64).reshape(frames, skel.channel_count)
    frame_time = draw(st.floats(0, 10, allow_nan=False))
    return Motion(skel, channels, frame_time)


def _depth_first(joints):
    """Reorder joints so children follow their parent depth first (BVH file order)."""
    kids = {i: [k for k, j in enumerate(joints) if j.parent == i] for i in range(-1, len(joints))}
    order = []

    def visit(i):
        order.append(i)
        for k in kids[i]:
            visit(k)

    for r in kids[-1]:
        visit(r)
    new = {old: n for n, old in enumerate(order)}
    out, ends = [], {}
    for o in order:
        j = joints[o]
        parent = new.get(j.parent, -1)
        name = j.name
        if j.end_site:  # the reader's names: <parent>_End, <parent>_End2, ...
            ends[parent] = ends.get(parent, 0) + 1
            name = out[parent].name + "_End" + (str(ends[parent]) if ends[parent] > 1 else "")
        out.append(Joint(name, parent, j.offset, j.channels, j.end_site))
    return out


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(motions())
def test_write_read_round_trip_is_exact_with_repr_precision(motion):
    again = bvh.loads(bvh.dumps(motion, precision=None))
    assert again.skeleton == motion.skeleton
    assert again.frame_time == motion.frame_time
    assert again.channels.tobytes() == motion.channels.tobytes()


@settings(max_examples=40, deadline=None)
@given(motions(), st.integers(0, 8))
def test_round_trip_keeps_values_to_the_printed_precision(motion, precision):
    again = bvh.loads(bvh.dumps(motion, precision=precision))
    assert again.skeleton == motion.skeleton and again.frame_time == motion.frame_time
    expected = np.array([[float(f"{v:.{precision}f}") for v in row] for row in motion.channels])
    assert np.array_equal(again.channels, expected.reshape(motion.channels.shape))


def test_write_to_path_binary_and_text_files(tmp_path):
    motion = bvh.loads(SMALL)
    bvh.write(motion, tmp_path / "a.bvh")
    binary, text = io.BytesIO(), io.StringIO()
    bvh.write(motion, binary)
    bvh.write(motion, text)
    assert (tmp_path / "a.bvh").read_bytes() == binary.getvalue() == text.getvalue().encode()
    assert "Frame Time: 0.03333333333333333\n" in text.getvalue()  # 1/30 exactly


def test_writing_non_finite_values_is_refused():
    motion = bvh.loads(SMALL)
    motion.channels[0, 0] = np.nan
    with pytest.raises(FormatError, match="non-finite"):
        bvh.dumps(motion)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, len(SMALL) - 1), st.binary(min_size=0, max_size=3)),
                min_size=1, max_size=4))
def test_fuzz_mutated_files_only_ever_raise_format_error(edits):
    data = bytearray(SMALL.encode())
    for pos, new in edits:
        pos = min(pos, len(data))
        data[pos:pos + 1] = new
    try:
        m = bvh.loads(bytes(data), "fuzz.bvh")
    except FormatError as err:
        assert str(err).startswith("fuzz.bvh")
    else:
        assert m.channels.shape == (m.frame_count, m.skeleton.channel_count)


def test_deep_hierarchies_read_and_write_without_recursion_limits():
    depth = 1500  # beyond Python's recursion limit
    text = "HIERARCHY\n" + "".join(f"{'ROOT' if i == 0 else 'JOINT'} j{i}\n{{\nOFFSET 0 1 0\n"
                                    "CHANNELS 1 Xrotation\n" for i in range(depth))
    text += "}\n" * depth + "MOTION\nFrames: 1\nFrame Time: 0.1\n" + " ".join(["1"] * depth) + "\n"
    m = bvh.loads(text)
    assert len(m.skeleton) == depth and m.skeleton.parents[-1] == depth - 2
    assert bvh.loads(bvh.dumps(m)).skeleton == m.skeleton


def test_a_skeleton_not_in_depth_first_order_is_written_with_matching_columns():
    skel = Skeleton((Joint("A", -1, (0, 0, 0), ("Xrotation",)),
                     Joint("B", -1, (0, 0, 0), ("Yrotation",)),
                     Joint("A2", 0, (1, 0, 0), ("Zrotation",))))
    m = Motion(skel, np.array([[1.0, 2.0, 3.0]]), 0.1)
    back = bvh.loads(bvh.dumps(m))
    assert back.skeleton.names == ["A", "A2", "B"]
    assert back.channels.tolist() == [[1.0, 3.0, 2.0]]


class Trickle:
    """A pipe-like binary reader: short reads, no readinto, no seek."""

    def __init__(self, data: bytes, step: int):
        self.data, self.pos, self.step = data, 0, step

    def read(self, n=-1):
        n = self.step if n is None or n < 0 else min(n, self.step)
        out = self.data[self.pos:self.pos + n]
        self.pos += len(out)
        return out

    def readline(self):
        end = self.data.find(b"\n", self.pos)
        end = len(self.data) if end < 0 else end + 1
        out, self.pos = self.data[self.pos:end], end
        return out


@pytest.mark.parametrize("step", [1, 7, 1 << 20])
@pytest.mark.parametrize("tail", ["", "\n", "\n\n"])
def test_chunks_from_a_pipe_with_short_reads(step, tail):
    body = "\n".join(" ".join([str(i)] * 9) for i in range(50)) + tail
    text = SMALL.split("Frames")[0] + "Frames: 50\nFrame Time: 0.1\n" + body
    blocks = [chunk.channels for chunk in bvh.Bvh(Trickle(text.encode(), step)).chunks(16)]
    assert [len(b) for b in blocks] == [16, 16, 16, 2]
    assert np.concatenate(blocks)[:, 0].tolist() == list(map(float, range(50)))


@pytest.mark.parametrize("path", corpus_files("*.bvh") + [DATA / "walk.bvh"], ids=lambda p: p.name)
def test_small_and_large_file_paths_read_the_same(path, monkeypatch):
    """Files under formats._text.JIT_MIN_BYTES are parsed in plain Python (no numba
    import), larger ones by the kernel: both give the same values, bit for bit."""
    from formats import _text

    data = path.read_bytes()
    monkeypatch.setattr(_text, "JIT_MIN_BYTES", 10 ** 12)  # always the plain-Python path
    plain = bvh.loads(data, path.name)
    chunked_plain = np.concatenate([c.channels for c in bvh.Bvh(path).chunks(500)])
    monkeypatch.setattr(_text, "JIT_MIN_BYTES", 0)  # always the kernel
    kernel = bvh.loads(data, path.name)
    chunked_kernel = np.concatenate([c.channels for c in bvh.Bvh(path).chunks(500)])
    assert plain.skeleton == kernel.skeleton
    for a in (kernel.channels, chunked_plain.reshape(kernel.channels.shape),
              chunked_kernel.reshape(kernel.channels.shape)):
        assert a.tobytes() == plain.channels.tobytes()
    assert bvh.dumps(plain) == bvh.dumps(kernel)  # the writer's two paths too


def test_a_small_file_needs_no_numba():
    """`mocapctl info data/walk.bvh` answers without importing numba (a 0.5 s cost)."""
    probe = ("import sys; sys.argv = ['mocapctl', 'info', %r]\n"
             "from mocapctl.cli import main\n"
             "try:\n    main()\nexcept SystemExit as e:\n    assert e.code == 0, e.code\n"
             "assert 'numba' not in sys.modules, 'numba was imported'\n") % str(DATA / "walk.bvh")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, cwd=str(ROOT))
    assert out.returncode == 0, out.stderr
    assert b"23 (5 End Sites)" in out.stdout
