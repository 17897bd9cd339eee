"""``mocapctl smooth``: zero-phase low-pass Butterworth."""

from __future__ import annotations

import click

from mocapctl.commands.filter_options import run_filter, stream_io


@click.command("smooth")
@stream_io
@click.option("--cutoff", type=click.FloatRange(min=0, min_open=True), required=True, metavar="HZ",
              help="Cutoff frequency in Hz (below half the frame rate).")
@click.option("--order", type=click.IntRange(1, 10), default=4, show_default=True,
              help="Butterworth order of one pass (forward-backward doubles it).")
@click.option("--window", type=click.IntRange(min=1), default=256, show_default=True,
              help="Output frames computed per window.")
def smooth(input, output, force, batch, cutoff, order, window):
    """Low-pass filter a stream: Butterworth, forward and backward (zero phase).

    The filter biomechanics uses on marker and joint trajectories (scipy's
    sosfiltfilt, implemented here in numpy/numba). Gain at the cutoff is 0.5
    (-6 dB, the two passes). Positions are filtered per coordinate; a
    joint's rotation channels as a unit quaternion (no wrap-around or gimbal
    artefacts), written back as Euler angles in its own order. Missing values
    split a trajectory into segments filtered separately: gaps stay gaps.
    On a stream with both channels and positions each is filtered on its
    own; run fk after smooth for positions that match the channels.

    Latency: up to WINDOW + OVERLAP frames, where OVERLAP is the length
    after which the filter's impulse response has decayed below 1e-7: roughly
    (1.6 * order + 0.6) * rate / cutoff frames (141 frames at order 4, 6 Hz, 120 Hz:
    397 frames of latency with the default window).
    """

    def make(header):
        from mocapctl.filters.smooth import Smooth

        nyquist = header.frame_rate / 2
        if cutoff >= nyquist:
            raise click.BadParameter(f"{cutoff:g} Hz is not below the Nyquist frequency of this "
                                     f"{header.frame_rate:g} Hz stream ({nyquist:g} Hz)", param_hint="--cutoff")
        return Smooth(header, cutoff, order, window)

    run_filter(input, output, force, batch, make)
