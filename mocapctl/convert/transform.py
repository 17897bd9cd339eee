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
    IK's notes go into ``opts.notes``."""
    if isinstance(take, MarkerTake):
        if holds == "motion" or (holds == "stream" and opts.hierarchy is not None):
            out = solve(take, src, opts)
        else:
            out = without_end_sites(take) if holds == "markers" and opts.markers == "joints" else take
    elif holds == "markers":
        out = to_markers(take, opts)
    else:
        out = reorder(replace(take, positions=None), opts.rotation_order)
    out = rescale(out, opts.scale, opts.units, opts.from_units, src.name)
    return resample(out, opts.fps)  # a no-op when to_markers resampled already


def solve(take: MarkerTake, src, opts: Options) -> Motion:
    """Joint angles for the markers: inverse kinematics against ``--hierarchy`` (or the
    skeleton the take belongs to), in ``--rotation-order`` if given."""
    from hal import ik

    if opts.hierarchy is not None:
        skeleton = formats.read_hierarchy(opts.hierarchy)
    elif take.skeleton is not None:
        skeleton = take.skeleton
    else:
        raise ConvertError(f"{src.properties.name} markers have no hierarchy to solve joint angles for; "
                           "give --hierarchy skeleton.bvh (marker i belongs to joint i, "
                           "or --map FILE says which)", src.name)
    marker_map = read_marker_map(opts.marker_map) if opts.marker_map else None
    positions = joint_positions(skeleton, take, marker_map, opts.marker_map, src.name)
    result = ik.solve(skeleton, positions, rotation_order=opts.rotation_order,
                      position_channels=opts.position_channels)
    opts.notes.extend(result.report.notes())
    meta = {"source": take.metadata["source"]} if take.metadata.get("source") else {}
    return Motion(result.skeleton, result.channels, 1.0 / take.frame_rate, take.units, meta,
                  up=take.up, forward=take.forward)


def to_markers(motion: Motion, opts: Options) -> MarkerTake:
    """A marker per joint: the world positions ``motion`` carries (as after ``mocapctl fk``),
    else forward kinematics of its angles (resampled to ``--fps`` first)."""
    if motion.positions is None:
        return fk_markers(resample(motion, opts.fps), opts.markers, opts.position_channels)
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


def reorder(motion: Motion, order: str | None) -> Motion:
    """Every joint's rotation re-expressed in ``order`` (None: as it is); the pose is unchanged."""
    if not order:
        return motion
    from hal.ik import reorder_rotations

    skeleton, channels = reorder_rotations(motion.skeleton, motion.channels, order)
    return replace(motion, skeleton=skeleton, channels=channels)


def resample(take: Motion | MarkerTake, fps: float | None) -> Motion | MarkerTake:
    """``take`` at ``fps`` frames per second (None, or its own rate: as it is). A Motion's
    carried positions are not resampled: the result has none."""
    if fps is None or abs(fps - take.frame_rate) <= 1e-9 * fps:
        return take
    from mocapctl.filters.resample import resample_markers, resample_motion

    if isinstance(take, Motion):
        return replace(resample_motion(take, fps), up=take.up, forward=take.forward)
    return replace(resample_markers(take, fps), skeleton=take.skeleton, up=take.up, forward=take.forward)
