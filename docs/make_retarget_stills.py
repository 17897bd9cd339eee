"""The stills of docs/retarget.md, made by running mocapctl retarget and mocapctl render.

    python docs/make_retarget_stills.py    # writes docs/img/retarget_*.png; needs ../shared/corpus

Each still is the source (left) and the retargeted take (right) at the same
frame, each rendered by `mocapctl render --camera follow`, put side by side.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
IMG = ROOT / "docs" / "img"
sys.path.insert(0, str(ROOT))

from tests.support.paths import CORPUS  # noqa: E402

CMU = CORPUS / "cmu_01_01_cgspeed_mb.bvh"
MIXAMO = CORPUS / "mixamo_mixamorig_freebvh.bvh"
FRAME = 1500
RENDER = ["--frame", str(FRAME), "--size", "480x400", "--ssaa", "2", "--camera", "follow", "-q", "--force"]


def mocapctl(*args) -> None:
    print("mocapctl", *args, file=sys.stderr)
    subprocess.run([sys.executable, "-m", "mocapctl", *map(str, args)], check=True, cwd=ROOT)


def side_by_side(left: Path, right: Path, out: Path) -> None:
    import imageio.v3 as iio
    import numpy as np

    iio.imwrite(out, np.concatenate([iio.imread(left), iio.imread(right)], axis=1))


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        mocapctl("render", CMU, "-o", tmp / "source.png", *RENDER)
        for name, pose in (("cmu_mixamo", "frame:0"), ("zero_pose", "zero")):
            take = tmp / f"{name}.ndjson"
            mocapctl("retarget", CMU, "--to", MIXAMO, "--source-pose", pose, "-o", take)  # bone map detected
            mocapctl("render", take, "-o", tmp / f"{name}.png", *RENDER)
            side_by_side(tmp / "source.png", tmp / f"{name}.png", IMG / f"retarget_{name}.png")


if __name__ == "__main__":
    main()
