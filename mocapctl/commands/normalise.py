"""``mocapctl normalise``: axes, units, floor height, root motion."""

from __future__ import annotations

import click

from formats.conventions import AXES, UP_AXES
from formats.units import UNITS
from mocapctl.commands.filter_options import run_filter, stream_io



@click.command("normalise")
@stream_io
@click.option("--up", type=click.Choice(UP_AXES), default=None,
              help="Target up axis (BVH: y; Blender, C3D labs: z).")
@click.option("--forward", type=click.Choice(AXES), default=None,
              help="Target forward axis (default: kept if it is not the new up, else -y for z-up, z for y-up).")
@click.option("--from-up", type=click.Choice(UP_AXES), default=None,
              help="Source up axis if the header does not say (default y; BVH and ASF streams "
                   "say y, C3D ones their POINT:Y_SCREEN; TRC, AOA, CSV say nothing).")
@click.option("--from-forward", type=click.Choice(AXES), default=None,
              help="Source forward axis if the header does not say (default: the header's if it "
                   "is perpendicular to the source up, else z for y-up, -y for z-up).")
@click.option("--units", type=click.Choice(UNITS), default=None, help="Target length unit.")
@click.option("--from-units", type=click.Choice(UNITS), default=None,
              help="Source unit, when the header has none (or is wrong).")
@click.option("--floor", is_flag=True, help="Move the lowest foot point (or lowest point) to height 0.")
@click.option("--floor-window", type=click.FloatRange(min=0), default=2.0, show_default=True, metavar="SECONDS",
              help="Look-ahead for --floor: the first SECONDS of the take; 0 for the whole take (held in memory).")
@click.option("--root-motion", is_flag=True,
              help="Add a root joint carrying the hips' ground travel and heading (game engines).")
def normalise(input, output, force, batch, up, forward, from_up, from_forward, units, from_units,
              floor, floor_window, root_motion):
    """Convert a stream's axes and units, put it on the floor, extract root motion.

    \b
      mocapctl normalise --up z --units m walk.stream      # BVH (Y-up, cm) to Blender
      mocapctl normalise --floor --root-motion -

    A change of basis B (a rotation) takes the source up/forward axes to the
    target's. Mechanical streams stay mechanical: offsets B*o, position
    channels B*p (renamed to their new axes), rotations B*R*B^T re-expressed
    as Euler angles in each joint's own channel order; world positions B*p.
    The output header records "up" and "forward"; a later normalise reads
    them as the source axes.

    Latency: none, except --floor, which holds back the first
    --floor-window seconds (rate * SECONDS frames; 0: the whole take) to
    find the lowest point, then shifts the whole take by it.
    """
    def make(header):
        from mocapctl.filters.normalise import Normalise

        return Normalise(header, up=up, forward=forward, units=units, from_units=from_units,
                         from_up=from_up, from_forward=from_forward, floor=floor,
                         floor_window=floor_window, root_motion=root_motion)

    run_filter(input, output, force, batch, make)
