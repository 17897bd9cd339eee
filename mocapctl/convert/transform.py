"""From the take read to the take written: FK, IK, rotation order, lengths, frame rate.

:func:`transform` turns what ``formats.open(INPUT).read()`` gave (a Motion,
perhaps with the world positions a stream carried, or a MarkerTake) into what
the output's format holds (``File.properties.holds``):

* ``motion``: a Motion as it is; markers are solved by inverse kinematics
  (``hal.ik.solve``) against ``--hierarchy`` or the skeleton the take has,
  marker i belonging to joint i or as ``--map`` says (:mod:`.markers`);
* ``markers``: a MarkerTake as it is; from a Motion the positions it carries
  if any, else forward kinematics (``hal.kinematics.forward``) of its angles,
  one marker per joint (End Sites unless ``--markers joints``), the angles
  resampled first for ``--fps``;
* ``stream``: the take as it is, except markers with a ``--hierarchy``,
  which are solved. A Motion is written with its channels only.

Then ``--rotation-order`` for motion read as motion (IK writes the order
itself), lengths (:func:`.scaling.rescale`) and ``--fps``
(``mocapctl.filters.resample``: slerp for rotations, linear for positions).

:class:`Transform` does the same to a take given in consecutive chunks (convert
in bounded memory), carrying what the next chunk needs, so that the chunks give
the whole take's bytes.
"""

from __future__ import annotations

from dataclasses import replace

import formats
from formats.model import MarkerTake, Motion
from mocapctl.convert.markers import joint_positions, read_marker_map, without_end_sites
from mocapctl.convert.options import ConvertError, Options
from mocapctl.convert.scaling import rescale


def transform(take: Motion | MarkerTake, src, holds: str, opts: Options) -> Motion | MarkerTake:
    """What to write to an output holding ``holds`` ("motion" | "markers" | "stream"), from
    ``take`` as read from ``src`` (a ``formats`` File: its name and format, for messages).
    IK's notes go into ``opts.notes``. A take in chunks: :class:`Transform`."""
    return Transform(src, holds, opts)(take)


class Transform:
    """:func:`transform` on a take given in consecutive chunks: call it on each, in order,
    then :meth:`finish`. What carries from chunk to chunk is kept here, so that the chunks
    give what the whole take gives, bit for bit: the resampler's last input frame and
    angles (``--fps``), the last frame's angles (``--rotation-order``: unwrapped across
    frames), and for inverse kinematics a solver prepared by :meth:`first_pass`, a first
    read of the input for what IK needs from the whole take (which markers are ever seen,
    where gaps end)."""

    def __init__(self, src, holds: str, opts: Options):
        self.src, self.holds, self.opts = src, holds, opts
        self._resample: dict = {}  # resample()'s carry
        self._angles: dict = {}  # reorder()'s
        self._ik = None  # first_pass(): (skeleton, marker map, gap filler, hal.ik.Solver)

    def solves(self, take) -> bool:
        """Whether ``take`` (a chunk) is solved by inverse kinematics."""
        return isinstance(take, MarkerTake) and (
            self.holds == "motion" or (self.holds == "stream" and self.opts.hierarchy is not None))

    def count(self, frames: int | None, rate: float) -> int | None:
        """How many frames ``frames`` input frames at ``rate`` give (None: unknown)."""
        fps = self.opts.fps
        if frames is None or fps is None or abs(fps - rate) <= 1e-9 * fps:
            return frames
        from mocapctl.filters.resample import output_count

        return output_count(frames, rate, fps)

    def first_pass(self, parts) -> int:
        """Read ``parts`` (the marker input's chunks) for inverse kinematics a chunk at a
        time; returns how many frames they hold."""
        from hal import gaps, ik

        seen = gaps.Sightings()
        found = None
        for part in parts:
            if found is None:
                found = _skeleton(part, self.src, self.opts)
            skeleton, marker_map = found
            seen.add(joint_positions(skeleton, part, marker_map, self.opts.marker_map, self.src.name))
        if found is None or seen.seen is None:
            return 0
        solver = ik.Solver(found[0], seen.seen, seen.frames, rotation_order=self.opts.rotation_order,
                           position_channels=self.opts.position_channels)
        self._ik = (*found, gaps.BlockFill(seen), solver)
        return seen.frames

    def __call__(self, take: Motion | MarkerTake) -> Motion | MarkerTake:
        opts = self.opts
        if isinstance(take, MarkerTake):
            if not self.solves(take):
                out = without_end_sites(take) if self.holds == "markers" and opts.markers == "joints" else take
            elif self._ik is None:
                out = solve(take, self.src, opts)
            else:
                out = self._solve(take)
        elif self.holds == "markers":
            out = to_markers(take, opts, self._resample)
        else:
            out = reorder(replace(take, positions=None), opts.rotation_order, self._angles)
        out = rescale(out, opts.scale, opts.units, opts.from_units, self.src.name)
        return resample(out, opts.fps, self._resample)  # a no-op when to_markers resampled already

    def _solve(self, take: MarkerTake) -> Motion:
        skeleton, marker_map, fill, solver = self._ik
        positions = joint_positions(skeleton, take, marker_map, self.opts.marker_map, self.src.name)
        return _motion(take, solver.skeleton, solver.block(fill(positions)))

    def finish(self) -> None:
        """After the last chunk: IK's notes into ``opts.notes`` (``hal.ik.NotStreamable`` if
        the chunks did not solve as the whole take would)."""
        if self._ik is not None:
            _, _, fill, solver = self._ik
            self.opts.notes.extend(solver.finish(fill.counts).notes())


def _skeleton(take: MarkerTake, src, opts: Options):
    """``(skeleton, marker map)`` the markers are solved against: ``--hierarchy`` (or the
    skeleton the take belongs to) and ``--map``."""
    if opts.hierarchy is not None:
        skeleton = formats.read_hierarchy(opts.hierarchy)
    elif take.skeleton is not None:
        skeleton = take.skeleton
    else:
        raise ConvertError(f"{src.properties.name} markers have no hierarchy to solve joint angles for; "
                           "give --hierarchy skeleton.bvh (marker i belongs to joint i, "
                           "or --map FILE says which)", src.name)
    return skeleton, read_marker_map(opts.marker_map) if opts.marker_map else None


def _motion(take: MarkerTake, skeleton, channels) -> Motion:
    meta = {"source": take.metadata["source"]} if take.metadata.get("source") else {}
    return Motion(skeleton, channels, 1.0 / take.frame_rate, take.units, meta, up=take.up, forward=take.forward)


def solve(take: MarkerTake, src, opts: Options) -> Motion:
    """Joint angles for the markers: inverse kinematics against ``--hierarchy`` (or the
    skeleton the take belongs to), in ``--rotation-order`` if given."""
    from hal import ik

    skeleton, marker_map = _skeleton(take, src, opts)
    positions = joint_positions(skeleton, take, marker_map, opts.marker_map, src.name)
    result = ik.solve(skeleton, positions, rotation_order=opts.rotation_order,
                      position_channels=opts.position_channels)
    opts.notes.extend(result.report.notes())
    return _motion(take, result.skeleton, result.channels)


def to_markers(motion: Motion, opts: Options, carry: dict | None = None) -> MarkerTake:
    """A marker per joint: the world positions ``motion`` carries (as after ``mocapctl fk``),
    else forward kinematics of its angles (resampled to ``--fps`` first; ``carry``: as
    :func:`resample`'s)."""
    if motion.positions is None:
        return fk_markers(resample(motion, opts.fps, carry), opts.markers, opts.position_channels)
    skel = motion.skeleton
    per_joint = motion.positions.shape[1] == len(skel)
    take = MarkerTake(motion.positions, motion.frame_rate, list(skel.names) if per_joint else None,
                      motion.units, dict(motion.metadata), skeleton=skel if per_joint else None,
                      up=motion.up, forward=motion.forward)
    return without_end_sites(take) if opts.markers == "joints" else take


def fk_markers(motion: Motion, markers: str = "all", position_channels: str = "replace") -> MarkerTake:
    """Marker positions from joint angles: one marker per joint, in hierarchy order, named
    after it (``markers="joints"``: End Sites left out). With every joint, the take keeps
    the skeleton, so it converts back without a hierarchy."""
    from hal.kinematics import forward

    skel = motion.skeleton
    take = MarkerTake(forward(skel, motion.channels, position_channels), motion.frame_rate, list(skel.names),
                      motion.units, dict(motion.metadata), skeleton=skel, up=motion.up, forward=motion.forward)
    return without_end_sites(take) if markers == "joints" else take


def reorder(motion: Motion, order: str | None, carry: dict | None = None) -> Motion:
    """Every joint's rotation re-expressed in ``order`` (None: as it is); the pose is unchanged.
    ``carry``: a dict kept across consecutive chunks of one take (angles unwrapped across them)."""
    if not order:
        return motion
    from hal.ik import reorder_rotations

    skeleton, channels = reorder_rotations(motion.skeleton, motion.channels, order, carry)
    return replace(motion, skeleton=skeleton, channels=channels)


def resample(take: Motion | MarkerTake, fps: float | None, carry: dict | None = None) -> Motion | MarkerTake:
    """``take`` at ``fps`` frames per second (None, or its own rate: as it is). A Motion's
    carried positions are not resampled: the result has none. ``carry``: a dict kept across
    consecutive chunks of one take: the resampler's state goes on from chunk to chunk."""
    if fps is None or abs(fps - take.frame_rate) <= 1e-9 * fps:
        return take
    from mocapctl.filters.resample import ArrayResampler, resample_markers, resample_motion

    core = None if carry is None else carry.get("core")
    if core is None:
        core = ArrayResampler(take.skeleton if isinstance(take, Motion) else None, take.frame_rate, fps)
        if carry is not None:
            carry["core"] = core
    if isinstance(take, Motion):
        return replace(resample_motion(take, fps, core), up=take.up, forward=take.forward)
    return replace(resample_markers(take, fps, core), skeleton=take.skeleton, up=take.up, forward=take.forward)
