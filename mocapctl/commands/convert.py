"""``mocapctl convert INPUT OUTPUT``: between motion files, marker files and streams."""

from __future__ import annotations

import click

from formats.conventions import ORDERS as _ORDERS  # light modules: no numpy
from formats.units import UNITS as _UNITS
from mocapctl.options import force_opt, position_channels_opt


@click.command("convert")
@click.argument("input_path", metavar="INPUT")
@click.argument("output_path", metavar="OUTPUT")
@click.option("--from", "from_format", metavar="FORMAT",
              help="Input format (bvh, aoa, stream, ...) instead of INPUT's extension or contents.")
@click.option("--to", "to_format", metavar="FORMAT",
              help="Output format instead of OUTPUT's extension.")
@click.option("--hierarchy", metavar="FILE",
              help="Skeleton the input markers belong to (any file or stream that has one: BVH, "
                   "ASF, a stream): marker i is joint i.")
@click.option("--map", "marker_map", metavar="FILE", type=click.Path(exists=True, dir_okay=False),
              help="Which marker is which joint: one 'MARKER JOINT' per line (marker index from 0, "
                   "or marker name); '#' comments.")
@click.option("--markers", type=click.Choice(["all", "joints"]), default="all", show_default=True,
              help="Motion to markers: a marker per joint and End Site, or per joint only.")
@click.option("--rotation-order", type=click.Choice(_ORDERS, case_sensitive=False), metavar="ORDER",
              help="Write every joint's rotation in this order, one of " + ", ".join(_ORDERS)
                   + " (the pose is unchanged).")
@click.option("--scale", type=float, help="Multiply lengths (offsets, positions) by this.")
@click.option("--units", type=click.Choice(_UNITS), metavar="UNIT",
              help="Output unit of length (" + ", ".join(_UNITS) + "): converts from the input's "
                   "declared units (or --from-units); with --scale it only labels the output.")
@click.option("--from-units", type=click.Choice(_UNITS), metavar="UNIT",
              help="The input's unit of length, for inputs that do not declare one (BVH, AOA).")
@click.option("--fps", type=click.FloatRange(min=0, min_open=True), metavar="RATE",
              help="Resample to RATE frames per second (as `mocapctl resample`: slerp for "
                   "rotations, linear for positions).")
@position_channels_opt
@click.option("--precision", type=click.IntRange(0, 17), help="Decimals in text output files.")
@click.option("--partial", is_flag=True,
              help="An input cut short (a stream before its end record, a C3D file with fewer "
                   "frames than its header promises): convert the frames there (a note says how "
                   "many of how many) instead of failing with no output.")
@force_opt
def convert(input_path, output_path, from_format, to_format, hierarchy, marker_map, markers,
            rotation_order, scale, units, from_units, fps, position_channels, precision, partial,
            force):
    """Convert INPUT to OUTPUT; formats from the extensions ('-' is a stream).

    \b
    Motion (BVH) to markers (AOA): forward kinematics, a marker per joint.
    Markers to motion: inverse kinematics against --hierarchy (or the
    skeleton in an input stream's header).
    Notes (markers filled, bone lengths off) go to stderr, one line each.

    \b
    Memory stays flat however long the take: frames are read, converted and
    written 4096 at a time (BVH, C3D, TRC, AOA, CSV and streams read a block at
    a time; ASF/AMC inputs are read whole), --fps (one input frame held back)
    and --rotation-order included. Markers to motion (inverse kinematics)
    reads the input twice: a first pass finds which markers are ever seen and
    where each gap ends, so gaps are filled however long without holding
    frames. These take the whole take: --partial (a cut input's frame count),
    a stream as OUTPUT, and inverse kinematics of a stream on stdin (it cannot
    be read twice).

    \b
      mocapctl convert walk.bvh walk.aoa
      mocapctl convert walk.aoa walk.bvh --hierarchy walk.bvh
      mocapctl capture --device bvh:walk.bvh | mocapctl convert - walk.aoa
    """
    from mocapctl.convert import Options, convert as run

    opts = Options(hierarchy=hierarchy, marker_map=marker_map, markers=markers,
                   rotation_order=rotation_order.upper() if rotation_order else None,
                   scale=scale, units=units, from_units=from_units, precision=precision, force=force,
                   fps=fps, position_channels=position_channels, partial=partial)
    run(input_path, output_path, opts, from_format, to_format)
    for note in opts.notes:
        click.echo(f"mocapctl convert: {note}", err=True)
