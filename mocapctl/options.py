"""Options shared by several subcommands, as module-level decorators (after fiona's fio/options.py).

    device_opt     --device URI     a device to open (``hal.open``): scheme:path?key=value
    frames_opt     --frames N       stop after N frames (end reason "stopped")
    realtime_opt   --realtime       pace frames at the device rate; flush every frame
    loop_opt       --loop           repeat the take endlessly
    output_opt     -o/--output FILE where the stream goes; "-" (the default) is stdout
    force_opt      -f/--force       replace an existing output file
    json_opt       --json           machine-readable output (one JSON document)
    input_arg      FILE             an input file or stream; "-" (the default) is stdin
    position_channels_opt  --position-channels replace|add   how a position channel moves its joint

Only click is imported here, so ``mocapctl --help`` stays instant.
"""

import click

from formats.conventions import POSITION_MODES

device_opt = click.option(
    "--device", "-d", "device", required=True, metavar="URI",
    help="Device to capture from: scheme:path?key=value&... "
         "(bvh:walk.bvh, aoa:take.aoa?hierarchy=m.bvh, synth:walk?frames=600). "
         "`mocapctl devices` lists schemes and options.")

frames_opt = click.option(
    "--frames", "-n", "frames", type=click.IntRange(min=0), default=None, metavar="N",
    help="Stop after N frames (the end record says reason 'stopped').")

realtime_opt = click.option(
    "--realtime", is_flag=True, default=False,
    help="Pace frames at the device's rate by the wall clock, and flush each one.")

loop_opt = click.option(
    "--loop", is_flag=True, default=False,
    help="Repeat the take endlessly (header frame_count becomes null); stop with --frames or Ctrl-C.")

output_opt = click.option(
    "--output", "-o", "output", default="-", metavar="FILE", show_default=True,
    help="Write the stream to FILE ('-': standard output).")

force_opt = click.option(
    "--force", "-f", is_flag=True, default=False, help="Replace the output file if it exists.")

json_opt = click.option(
    "--json", "as_json", is_flag=True, default=False, help="Print one JSON document instead of text.")

input_arg = click.argument("input", default="-", metavar="FILE|-")

position_channels_opt = click.option(
    "--position-channels", type=click.Choice(POSITION_MODES), default="replace", show_default=True,
    help="A position channel replaces that axis of the joint's OFFSET (Blender) or is added to "
         "it (three.js, the 2007 paper's Fig. 8); for FK and IK alike.")
