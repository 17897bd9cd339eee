"""Make the sample data: ``data/walk.bvh`` and ``data/walk.aoa``.

    python data/make_samples.py            # (re)write both files
    python data/make_samples.py --check    # exit 1 if the committed files differ

``walk.bvh`` is the synth driver's walk (``synth:walk``) on the paper's
23-joint skeleton (``hal.skeletons.human23``), FRAMES frames at RATE Hz,
written with 6 decimals. ``walk.aoa`` is its forward kinematics
(``hal.kinematics.forward`` of the values as written in
walk.bvh): every joint, End Sites included, as one marker, 23 in all, in
joint order, so marker i is joint i as in the paper's Fig. 9, written with
3 decimals under a header spelled like Fig. 9's.
"""

from __future__ import annotations

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

FRAMES = 180  # 3 s, close to three strides
RATE = 60.0
URI = f"synth:walk?frames={FRAMES}&rate={RATE:g}"
AOA_COMMENT = "AOA File written by mocapctl data/make_samples.py from synth:walk"


def render() -> dict[str, bytes]:
    """The files' contents, by name."""
    import hal
    from formats import aoa, bvh
    from formats.model import MarkerTake
    from hal.kinematics import forward

    with hal.open(URI) as dev:
        buf = dev.create_buffer()
        for _ in dev.frames():
            pass
    bvh_text = bvh.dumps(buf.to_motion(), precision=6)
    written = bvh.loads(bvh_text, "walk.bvh")  # the markers follow the values as written
    positions = forward(written.skeleton, written.channels)
    take = MarkerTake(positions, RATE, metadata={"comment": AOA_COMMENT})
    aoa_text = aoa.dumps(take, precision=3)
    # the paper's spelling of the header (Fig. 9); formats.aoa reads it as well
    aoa_text = aoa_text.replace("\tnummarkers = ", "\tnumarkers = ", 1)
    return {"walk.bvh": bvh_text.encode(), "walk.aoa": aoa_text.encode()}


def main(argv: list[str]) -> int:
    files = render()
    if "--check" in argv:
        stale = [n for n, data in files.items()
                 if not os.path.exists(os.path.join(HERE, n))
                 or open(os.path.join(HERE, n), "rb").read() != data]
        for n in stale:
            print(f"data/{n} differs from what make_samples.py makes", file=sys.stderr)
        return 1 if stale else 0
    for name, data in files.items():
        with open(os.path.join(HERE, name), "wb") as fp:
            fp.write(data)
        print(f"wrote data/{name} ({len(data)} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
