"""``mocapctl retarget --to TARGET``: a mechanical stream moved onto another skeleton."""

from __future__ import annotations

import click

from mocapctl.commands.filter_options import run_filter, stream_io

POSE_HELP = ("zero (every channel 0, the default), tpose (arms out, legs down, found by the joints' "
             "names) or frame:N")


@click.command("retarget")
@stream_io
@click.option("--to", "target", metavar="TARGET", required=True,
              help="The skeleton to move the take onto: a BVH, or any file or stream with a hierarchy.")
@click.option("--map", "bone_map", metavar="NAME|map.json",
              help="Which target joint follows which source joint. Default: through the canonical "
                   "humanoid (Unity's bone names), each side's naming scheme detected from its names "
                   "(the one finding most core bones, then most names; the same names when both sides "
                   "share more of them than bones). SCHEME or "
                   "SOURCE:TARGET names the schemes (unity, mixamo, cmu-bvh, cmu-daz, cmu-asf, "
                   "biovision, rigify, smpl, daz; auto: detect that side); names: the same names; "
                   'map.json: an object {"source joint": "target joint", ...}.')
@click.option("--source-pose", default="zero", show_default=True, metavar="POSE",
              help="The input's rest pose: " + POSE_HELP + ".")
@click.option("--target-pose", default="zero", show_default=True, metavar="POSE",
              help="TARGET's rest pose: " + POSE_HELP + " (a frame of TARGET's motion).")
def retarget(input, output, force, batch, target, bone_map, source_pose, target_pose):
    """Move a mechanical take onto the skeleton of TARGET.

    Each target joint turns in the world as the source joint it follows turns
    away from its rest pose (R_target = R_source · R_source_rest⁻¹ · R_target_rest),
    written back as local channels in the target's rotation orders; the
    target's root follows the source's, scaled by the ratio of their hip
    heights (the root's height above the lowest joint of each rest pose).
    Declare each side's rest pose: T-pose against A-pose is what makes a
    retarget look wrong (the CMU BVHs' zero pose has the legs 20 degrees apart;
    their frame 0 is a T-pose: --source-pose frame:0).

    Unmapped target joints keep their rest rotation; source joints no target
    joint follows are listed once on stderr. A bone map that leaves a core
    bone of the target (hips, spine, upper and lower arms and legs) following
    no source joint is refused, unless it is a map.json (a note names them).
    The output is a stream on the target's skeleton, in its units and axes
    (positions dropped: run fk after).

    \b
      mocapctl retarget cmu.bvh --to character.bvh --source-pose frame:0 | mocapctl fk | mocapctl render -o out.mp4
      mocapctl retarget take.bvh --to rig.bvh --map cmu-bvh:rigify -o take_on_rig.ndjson
      mocapctl retarget take.bvh --to rig.bvh --map map.json -o take_on_rig.ndjson
    """
    from formats.registry import display_name

    def make(header):
        from mocapctl.filters.retarget import Retarget, needs_frames
        from mocapctl.retarget import load_target

        def note(text):
            click.echo(f"mocapctl retarget: {text}", err=True)

        for pose, option in ((source_pose, "--source-pose"), (target_pose, "--target-pose")):
            try:
                needs_frames(pose)
            except ValueError as e:
                raise click.BadParameter(str(e), param_hint=option) from None
        goal = load_target(target, needs_frames(target_pose))
        return Retarget(header, goal, bone_map, source_pose, target_pose, name=display_name(input), on_note=note)

    run_filter(input, output, force, batch, make)
