"""Lengths: ``--scale``, ``--units`` and ``--from-units`` on a Motion or a MarkerTake."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from formats import units as length_units
from formats.model import Joint, MarkerTake, Motion, Skeleton
from mocapctl.convert.options import ConvertError


def rescale(take: Motion | MarkerTake, scale: float | None = None, units: str | None = None,
            from_units: str | None = None, name: str | None = None) -> Motion | MarkerTake:
    """``take`` with its lengths in ``units`` (times ``scale`` if given) and labelled so.

    ``from_units`` is the input's unit when it does not declare one (it wins
    over a declared one). With ``scale`` the user gives the factor and
    ``units`` only labels the result; without it the factor comes from the
    two units (:func:`unit_factor`). ``name``: the input, for the error.
    """
    factor = scale if scale is not None else 1.0
    label = from_units or take.units
    if units:
        if scale is None:
            factor = unit_factor(label, units, name)
        label = units
    if factor != 1.0:
        take = scale_motion(take, factor) if isinstance(take, Motion) else scale_markers(take, factor)
    if label != take.units:
        take = replace(take, units=label)
    return take


def unit_factor(source_units: str | None, target_units: str, path=None) -> float:
    """How much to scale lengths in ``source_units`` to get ``target_units``.

    An input that does not say its units cannot be converted: the output would
    be labelled with a unit its numbers are not in.
    """
    if source_units is None:
        raise ConvertError(f"the input does not declare its units, so it cannot be converted to "
                           f"{target_units}: give --from-units UNIT (or --scale F to scale and label)",
                           path)
    try:
        return length_units.scale(source_units, target_units)
    except ValueError as e:
        raise ConvertError(str(e), path) from None


def scale_skeleton(skeleton: Skeleton, factor: float) -> Skeleton:
    """The hierarchy with every offset times ``factor``."""
    return Skeleton(tuple(Joint(j.name, j.parent, tuple(float(v) * factor for v in j.offset), j.channels,
                                j.end_site) for j in skeleton.joints))


def scale_motion(motion: Motion, factor: float) -> Motion:
    """Offsets, position channels and carried positions times ``factor`` (rotations unchanged)."""
    skel = motion.skeleton
    cols = [k for k, name in enumerate(skel.channel_names) if name.endswith("position")]
    channels = np.array(motion.channels, dtype=np.float64, copy=True)
    channels[:, cols] *= factor
    positions = None if motion.positions is None else motion.positions * factor
    return replace(motion, skeleton=scale_skeleton(skel, factor), channels=channels, positions=positions)


def scale_markers(take: MarkerTake, factor: float) -> MarkerTake:
    """Positions (and the offsets of the skeleton they belong to) times ``factor``."""
    skel = None if take.skeleton is None else scale_skeleton(take.skeleton, factor)
    return replace(take, positions=take.positions * factor, skeleton=skel)
