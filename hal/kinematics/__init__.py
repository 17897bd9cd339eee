"""Forward (and, in ``hal.ik``, inverse) kinematics over a :class:`formats.model.Skeleton`.

:func:`forward` has the signature and results of :func:`reference.forward`
(the plain-numpy implementation every faster kernel is tested against) and
runs the numba kernels of :mod:`kernels`. :func:`prepare` turns a skeleton
into the flat arrays the kernels take, once per skeleton. :func:`frame_positions`
is the same forward kinematics over a chunk of stream frames (records), what
``mocapctl fk``, render and view call. The reference is for the tests.

Convention (docs/kinematics.md): rotation channels compose in CHANNELS order
(``Zrotation Xrotation Yrotation`` → Rz·Rx·Ry, column vectors, degrees); a
position channel replaces that axis of the OFFSET (``"replace"``, Blender)
or is added to it (``"add"``, three.js and the paper's Fig. 8).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hal.errors import KinematicsError

from formats.conventions import POSITION_MODES  # a re-export for callers

PARALLEL_MIN_FRAMES = 2048  # below this, threads cost more than they save
BLOCK = 64  # frames per kernel block (sines and cosines of a block stay in cache)


@dataclass(frozen=True)
class Prepared:
    """A skeleton as the kernels take it (see :mod:`hal.kinematics.kernels`)."""

    parents: np.ndarray  # (J,) int64
    offsets: np.ndarray  # (J, 3) float64
    rot_cols: np.ndarray  # (J, 3) int64, -1 = no such channel
    rot_axes: np.ndarray  # (J, 3) int64, 0/1/2 = X/Y/Z
    pos_cols: np.ndarray  # (J, 3) int64 by axis, -1 = none
    channel_count: int

    @property
    def joint_count(self) -> int:
        return int(self.parents.shape[0])


_PREPARED: dict = {}  # Skeleton (hashable, compared by joints) -> Prepared


def prepare(skeleton) -> Prepared:
    """The flat arrays for ``skeleton``, built once and cached per skeleton."""
    cached = _PREPARED.get(skeleton)
    if cached is not None:
        return cached
    n = len(skeleton)
    rot_cols = np.full((n, 3), -1, dtype=np.int64)
    rot_axes = np.zeros((n, 3), dtype=np.int64)
    pos_cols = np.full((n, 3), -1, dtype=np.int64)
    starts = skeleton.channel_starts
    for j, joint in enumerate(skeleton.joints):
        k = 0
        for c, name in enumerate(joint.channels):
            axis = "XYZ".index(name[0])
            if name.endswith("rotation"):
                if k == 3:
                    raise KinematicsError(f"joint {joint.name!r} has more than three rotation channels")
                rot_cols[j, k] = starts[j] + c
                rot_axes[j, k] = axis
                k += 1
            else:
                if pos_cols[j, axis] >= 0:
                    raise KinematicsError(f"joint {joint.name!r} has two {name} channels")
                pos_cols[j, axis] = starts[j] + c
    prepared = Prepared(parents=np.ascontiguousarray(skeleton.parents, dtype=np.int64),
                        offsets=np.ascontiguousarray(skeleton.offsets, dtype=np.float64),
                        rot_cols=rot_cols, rot_axes=rot_axes, pos_cols=pos_cols,
                        channel_count=skeleton.channel_count)
    if len(_PREPARED) > 64:  # a long-running process seeing many skeletons
        _PREPARED.clear()
    _PREPARED[skeleton] = prepared
    return prepared


def check_channels(skeleton, channels) -> np.ndarray:
    """``channels`` as a C-contiguous ``(F, C)`` float64 array, or KinematicsError."""
    arr = np.asarray(channels, dtype=np.float64)
    want = skeleton.channel_count
    if arr.ndim != 2 or arr.shape[1] != want:
        raise KinematicsError(f"channels of shape {arr.shape} do not fit a skeleton of "
                              f"{len(skeleton)} joints and {want} channels (expected (frames, {want}))")
    return np.ascontiguousarray(arr)


def forward(skeleton, channels, position_channels: str = "replace", rotations: bool = False,
            *, out=None, threads: bool | None = None):
    """World positions ``(F, J, 3)`` (and world rotations ``(F, J, 3, 3)`` if ``rotations``).

    The same results as :func:`hal.kinematics.reference.forward`. ``out``: a
    preallocated ``(F, J, 3)`` float64 array to write the positions into.
    ``threads``: True/False forces the parallel/serial kernel; None picks the
    parallel one for long inputs (``PARALLEL_MIN_FRAMES``).
    """
    from hal.kinematics import kernels

    return run_kernels(kernels, skeleton, channels, position_channels, rotations, out, threads)


def run_kernels(kernels, skeleton, channels, position_channels="replace", rotations=False,
                out=None, threads=None):
    """:func:`forward` with the kernels of the module ``kernels`` (tests pass a pure-Python copy)."""
    if position_channels not in POSITION_MODES:
        raise ValueError(f"position_channels must be one of {POSITION_MODES}")
    prep = prepare(skeleton)
    ch = check_channels(skeleton, channels)
    frames, n = ch.shape[0], prep.joint_count
    if out is None:
        pos = np.empty((frames, n, 3))
    else:
        if out.shape != (frames, n, 3) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError(f"out must be a C-contiguous float64 array of shape {(frames, n, 3)}")
        pos = out
    rot = np.empty((frames, n, 3, 3)) if rotations else np.empty((0, 0, 3, 3))
    if frames and n:
        if threads is None:
            threads = frames >= PARALLEL_MIN_FRAMES
        kernel = kernels.fk_parallel if threads else kernels.fk_serial
        kernel(prep.parents, prep.offsets, prep.rot_cols, prep.rot_axes, prep.pos_cols,
               position_channels == "add", ch, pos, rot, rotations, BLOCK)
    return (pos, rot) if rotations else pos


def frame_positions(skeleton, frames: list[dict], name: str = "<stream>",
                    position_channels: str = "replace", carried: bool = True) -> np.ndarray:
    """``(len(frames), J, 3)`` world positions of a chunk of stream frames (records, as
    :class:`formats.stream.StreamReader` yields them), by :func:`forward` of their
    ``channels`` (``formats.stream.channels_array``: NaN for null, a StreamError naming
    the frame for a value that is not a number).

    ``carried``: the positions a frame carries are kept (``formats.stream.positions_array``),
    forward kinematics runs only for the frames without them; False: every frame's
    positions come from its channels (``mocapctl fk``). A frame's result does not depend on
    the frames computed with it, so any chunking gives the same bits.
    """
    from formats.stream.arrays import channels_array, positions_array

    todo = [f for f in frames if f.get("positions") is None] if carried else frames
    if len(todo) < len(frames):  # positions that came with the frames are kept
        out = positions_array(frames, len(skeleton), name)
        if todo:
            lacking = [i for i, f in enumerate(frames) if f.get("positions") is None]
            out[lacking] = forward(skeleton, channels_array(todo, skeleton.channel_count, name),
                                   position_channels)
        return out
    return forward(skeleton, channels_array(frames, skeleton.channel_count, name), position_channels)
