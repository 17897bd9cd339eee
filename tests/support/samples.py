"""Small files in the formats' own text, shared by the format tests, the fuzz targets and the benches.

``ASF`` and ``AMC``: a two-bone leg (femur, tibia) and two frames of it.
``chain_bvh``: a BVH whose hierarchy is one chain as deep as asked.
"""

from __future__ import annotations

ASF = """# a two-bone leg
:version 1.10
:name TEST
:units
  mass 1.0
  length 0.45
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name femur
     direction 0.34202 -0.939693 0
     length 7.0
     axis 0 0 20  XYZ
    dof rx ry rz
    limits (-160.0 20.0)
           (-70.0 70.0)
           (-60.0 70.0)
  end
  begin
     id 2
     name tibia
     direction 0 -1 0
     length 7.5
     axis -90 10 20  XYZ
    dof rx rz
  end
:hierarchy
  begin
    root femur
    femur tibia
  end
"""

AMC = """:FULLY-SPECIFIED
:DEGREES
1
root 1 2 3 10 -20 30
femur 15 -5 40
tibia 60 -12
2
root 1.5 2 3 12 -22 31
femur 17 -4 35
tibia 65 -10
"""


def chain_bvh(depth: int, frames: int = 2, declared: int | None = None) -> bytes:
    """A BVH whose hierarchy is one chain ``depth`` joints deep (each 1 unit above its parent)."""
    out = ["HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\n"
           "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"]
    for i in range(1, depth):
        out.append(f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n")
    out.append("End Site\n{\nOFFSET 0 1 0\n}\n")
    out.append("}\n" * depth)
    out.append(f"MOTION\nFrames: {frames if declared is None else declared}\nFrame Time: 0.01\n")
    line = " ".join(["0"] * (6 + 3 * (depth - 1))) + "\n"
    out.append(line * frames)
    return "".join(out).encode()
