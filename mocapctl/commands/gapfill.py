"""``mocapctl gapfill``: fill short gaps in marker trajectories."""

from __future__ import annotations

import click

from mocapctl.commands.filter_options import run_filter, stream_io


@click.command("gapfill")
@stream_io
@click.option("--max-gap", type=click.IntRange(min=1), default=10, show_default=True,
              help="Longest gap (frames) filled by the spline.")
@click.option("--method", type=click.Choice(["cubic", "linear"]), default="cubic", show_default=True,
              help="cubic: through two frames either side; linear: between the neighbours.")
@click.option("--rigid", "clusters", multiple=True, metavar="auto|M1,M2,M3,M4[,...]",
              help="Markers on one rigid body (4 or more, comma-separated; repeatable): a missing one "
                   "is placed from three or more seen ones, any gap length. 'auto': find the markers "
                   "that move rigidly with each missing one from the take so far.")
@click.option("--rigid-tol", type=click.FloatRange(min=0, min_open=True), default=0.01, show_default=True,
              help="For --rigid auto: largest standard deviation of a distance, relative to its mean, "
                   "for two markers to count as rigid.")
def gapfill(input, output, force, batch, max_gap, method, clusters, rigid_tol):
    """Fill gaps in marker (or joint) positions where markers were not seen (null).

    A gap of up to --max-gap frames with seen frames on both sides is filled
    by the cubic through the two frames before and the two after (linear when
    only one is seen on a side, or with --method linear). With --rigid, a
    marker missing while three or more markers of its cluster are seen is
    first placed by the rigid transform (Kabsch) of those markers from the
    last frame where the whole cluster was seen. With --rigid auto the
    clusters are found from the take so far: markers whose distance to the
    missing one has stayed constant (within --rigid-tol), placed from the
    last frame it was seen in. Longer gaps, and gaps at the
    take's first or last frame, stay missing and are counted on stderr.

    A mechanical stream without positions is refused (run fk first).

    Latency: MAX_GAP + 3 frames of look-ahead, plus up to 16 (it works in
    steps of at least 16 frames).
    """
    groups = []
    auto = "auto" in clusters
    for spec in clusters:
        if spec == "auto":
            continue
        names = [n.strip() for n in spec.split(",") if n.strip()]
        if len(set(names)) < 4:
            raise click.BadParameter(f"{spec!r}: a rigid cluster needs at least four markers", param_hint="--rigid")
        groups.append(names)

    def make(header):
        from mocapctl.filters.gapfill import GapFill

        return GapFill(header, max_gap, method, groups, rigid_auto=auto, rigid_tol=rigid_tol)

    filt = run_filter(input, output, force, batch, make)
    rep = filt.report
    if rep.left:
        click.echo(f"gapfill: filled {rep.filled} gaps ({rep.filled_frames} marker-frames"
                   f"{f', {rep.rigid_frames} rigidly' if rep.rigid_frames else ''}); left {rep.left} missing: "
                   f"{rep.too_long} longer than {max_gap} frames, {rep.at_edges} at the take's start or end",
                   err=True)
