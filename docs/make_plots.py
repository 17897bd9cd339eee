"""Before/after plots for docs/filters.md, made by running the project's filters.

    python docs/make_plots.py     # writes docs/img/filters_*.png

matplotlib is needed for this script only (the docs build), not by mocapctl.
Every "after" curve comes from the filter classes in mocapctl/filters run over
an in-memory stream, the same code path as the commands.
"""

from __future__ import annotations

import io
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from formats.model import Joint, Skeleton  # noqa: E402
from hal.kinematics import forward  # noqa: E402
from formats.rotations import euler_to_matrix, matrix_to_euler  # noqa: E402
from mocapctl.filters.driver import run  # noqa: E402
from formats.stream import (Header, StreamReader, StreamWriter, channels_array, frame_records,  # noqa: E402
                             positions_array)

IMG = ROOT / "docs" / "img"
plt.rcParams.update({"figure.dpi": 80, "font.size": 9, "axes.grid": True, "grid.alpha": 0.3})

LEG = Skeleton((
    Joint("Hips", -1, (0.0, 95.0, 0.0), ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")),
    Joint("Spine", 0, (0.0, 10.0, 0.0), ("Zrotation", "Xrotation", "Yrotation")),
    Joint("Head", 1, (0.0, 50.0, 0.0), ("Zrotation", "Xrotation", "Yrotation")),
    Joint("Head_End", 2, (0.0, 15.0, 0.0), (), end_site=True),
    Joint("LeftUpLeg", 0, (9.0, 0.0, 0.0), ("Zrotation", "Xrotation", "Yrotation")),
    Joint("LeftLeg", 4, (0.0, -45.0, 0.0), ("Zrotation", "Xrotation", "Yrotation")),
    Joint("LeftFoot", 5, (0.0, -45.0, 0.0), ("Zrotation", "Xrotation", "Yrotation")),
    Joint("LeftFoot_End", 6, (0.0, -5.0, 12.0), (), end_site=True),
    Joint("RightUpLeg", 0, (-9.0, 0.0, 0.0), ("Zrotation", "Xrotation", "Yrotation")),
    Joint("RightLeg", 8, (0.0, -45.0, 0.0), ("Zrotation", "Xrotation", "Yrotation")),
    Joint("RightFoot", 9, (0.0, -45.0, 0.0), ("Zrotation", "Xrotation", "Yrotation")),
    Joint("RightFoot_End", 10, (0.0, -5.0, 12.0), (), end_site=True),
))


def stream(header, channels=None, positions=None) -> bytes:
    buf = io.BytesIO()
    w = StreamWriter(buf, header)
    for batch in frame_records(header.frame_rate, channels, positions):
        w.write_all(batch)
    w.end()
    return buf.getvalue()


def through(make, data):
    r = StreamReader(io.BytesIO(data))
    out = io.BytesIO()
    filt = make(r.header)
    run(filt, r, out)
    r2 = StreamReader(io.BytesIO(out.getvalue()))
    frames = list(r2)
    h = r2.header
    ch = channels_array(frames, h.channel_count) if frames and "channels" in frames[0] else None
    pos = positions_array(frames, h.position_count) if frames and "positions" in frames[0] else None
    return h, ch, pos, filt


def walk(frames, rate=120.0, turn=0.0):
    """A stepping figure walking at 1.1 m/s along its heading, turning ``turn`` degrees/s."""
    t = np.arange(frames) / rate
    ch = np.zeros((frames, LEG.channel_count))
    w = 2 * np.pi * 0.9 * t
    heading = turn * t  # about Y; BVH characters face +Z
    h = np.radians(heading)
    ch[:, 0] = np.cumsum(110 * np.sin(h)) / rate
    ch[:, 2] = np.cumsum(110 * np.cos(h)) / rate
    ch[:, 1] = 93 + 2 * np.cos(2 * w)
    ch[:, 5] = heading  # Hips.Yrotation
    for leg, sign in ((12, 1), (21, -1)):  # LeftUpLeg / RightUpLeg Xrotation columns (ZXY: index 1)
        ch[:, leg + 1] = 25 * sign * np.sin(w)
        ch[:, leg + 4] = 30 * (1 - np.cos(w + (0 if sign > 0 else np.pi))) / 2  # knee
    return ch


def save(fig, name):
    fig.tight_layout()
    fig.savefig(IMG / name)
    plt.close(fig)
    print("wrote", IMG / name)


def plot_trim():
    from mocapctl.filters.trim import Trim

    ch = walk(480)
    head = Header(kind="mechanical", frame_rate=120.0, frame_count=480, units="cm", skeleton=LEG)
    h, out, _, _ = through(lambda hd: Trim(hd, t_from=1.0, t_to=2.5), stream(head, ch))
    fig, ax = plt.subplots(figsize=(7, 2.6))
    t = np.arange(480) / 120
    ax.plot(t, ch[:, 13], color="0.6", label="input: LeftUpLeg.Xrotation")
    ax.plot(np.arange(len(out)) / 120 + 1.0, out[:, 13], color="C0", lw=2, label="trim --from 1s --to 2.5s")
    ax.plot(np.arange(len(out)) / 120, out[:, 13], color="C1", ls="--", label="... as written: time from 0")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("degrees")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"trim: {h.frame_count} of 480 frames kept, renumbered from 0")
    save(fig, "filters_trim.png")


def plot_resample():
    from mocapctl.filters.resample import Resample

    rate = 30.0
    t = np.arange(16) / rate
    rot = euler_to_matrix(np.stack([400 * t, 30 + 0 * t, 10 * t], -1), "ZXY")  # 400 deg/s turn
    ch = np.zeros((16, LEG.channel_count))
    ch[:, 1] = 93
    ch[:, 3:6] = matrix_to_euler(rot, "ZXY")
    head = Header(kind="mechanical", frame_rate=rate, frame_count=16, units="cm", skeleton=LEG)
    h, out, _, _ = through(lambda hd: Resample(hd, 24.0), stream(head, ch))
    h2, out2, _, _ = through(lambda hd: Resample(hd, 120.0), stream(head, ch))
    naive = np.interp(np.arange(len(out2)) / 120.0, t, ch[:, 3])
    fig, ax = plt.subplots(figsize=(7, 2.8))
    ax.plot(t, ch[:, 3], "o", color="0.3", label="input 30 Hz: Hips.Zrotation (wraps at 180)")
    ax.plot(np.arange(len(out2)) / 120.0, out2[:, 3], ".-", color="C0", ms=3, label="resample --fps 120 (slerp, continuous)")
    ax.plot(np.arange(len(out)) / 24.0, out[:, 3], "s", color="C1", ms=5, mfc="none", label="resample --fps 24")
    ax.plot(np.arange(len(out2)) / 120.0, naive, color="C3", ls=":", label="interpolating the Euler angle: wrong turn")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("degrees")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("resample: rotations by quaternion slerp, any ratio")
    save(fig, "filters_resample.png")


def plot_smooth():
    from mocapctl.filters.smooth import Smooth

    rate = 120.0
    rng = np.random.default_rng(3)
    t = np.arange(480) / rate
    truth = 200 * np.sin(2 * np.pi * 0.7 * t) + 40 * np.sin(2 * np.pi * 2.1 * t)
    noisy = truth + rng.normal(scale=6.0, size=t.shape) + 30 * np.sin(2 * np.pi * 25 * t)
    pos = np.stack([noisy, 0 * t, 0 * t], -1)[:, None]
    pos[300:320] = np.nan
    head = Header(kind="optical", frame_rate=rate, frame_count=480, units="mm", markers=["RKNE"])
    _, _, out, _ = through(lambda hd: Smooth(hd, 6.0), stream(head, positions=pos))
    rot = euler_to_matrix(np.stack([100 * t + 150, 10 * np.sin(3 * t), 0 * t], -1), "ZXY")
    ch = np.zeros((480, LEG.channel_count))
    ch[:, 1] = 93
    ch[:, 3:6] = matrix_to_euler(rot, "ZXY")
    ch[:, 3] += rng.normal(scale=1.5, size=t.shape)
    head2 = Header(kind="mechanical", frame_rate=rate, frame_count=480, units="cm", skeleton=LEG)
    _, out_ch, _, _ = through(lambda hd: Smooth(hd, 6.0), stream(head2, ch))
    from mocapctl.filters.smooth import smooth_array

    naive = smooth_array(ch[:, 3], 6.0, rate)
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 4.6))
    a.plot(t, pos[:, 0, 0], color="0.65", lw=0.8, label="marker x, noise + 25 Hz, a gap")
    a.plot(t, out[:, 0, 0], color="C0", lw=1.5, label="smooth --cutoff 6 (gap stays a gap)")
    a.set_ylabel("mm")
    a.legend(fontsize=7, loc="lower left")
    a.set_title("smooth: zero-phase Butterworth, order 4, 6 Hz")
    clean = matrix_to_euler(rot, "ZXY")[:, 0]

    def off(x):  # angular distance to the noise-free angle
        return (x - clean + 180.0) % 360.0 - 180.0

    b.plot(t, off(ch[:, 3]), color="0.65", lw=0.8, label="input Hips.Zrotation (wraps at 0.3 s, 3.9 s): its noise")
    b.plot(t, off(out_ch[:, 3]), color="C0", lw=1.5, label="smooth (as quaternions): noise gone")
    b.plot(t, off(naive), color="C3", ls=":", label="filtering the Euler angle itself: wrap artefacts")
    b.set_ylim(-60, 60)
    b.set_xlabel("time (s)")
    b.set_ylabel("error (degrees)")
    b.legend(fontsize=7, loc="lower left")
    save(fig, "filters_smooth.png")


def plot_gapfill():
    from mocapctl.filters.gapfill import GapFill

    rate = 100.0
    t = np.arange(300) / rate
    rng = np.random.default_rng(4)
    body = rng.normal(scale=60.0, size=(4, 3))
    rot = euler_to_matrix(np.stack([80 * t, 40 * np.sin(2 * t), 30 * t], -1), "ZXY")
    truth = np.einsum("fab,mb->fma", rot, body) + np.stack([400 * t, 900 + 50 * np.sin(4 * t), 0 * t], -1)[:, None]
    holes = truth.copy()
    holes[40:48, 0] = np.nan
    holes[120:135, 0] = np.nan
    holes[180:260, 0] = np.nan
    names = ["CL1", "CL2", "CL3", "CL4"]
    head = Header(kind="optical", frame_rate=rate, frame_count=300, units="mm", markers=names)
    outs = {}
    for label, make in [("cubic", lambda hd: GapFill(hd, 10, "cubic")), ("linear", lambda hd: GapFill(hd, 10, "linear")),
                        ("rigid", lambda hd: GapFill(hd, 10, "cubic", [names]))]:
        outs[label] = through(make, stream(head, positions=holes))[2]
    m = np.isnan(holes[:, 0, 1])
    fig, (a, ax) = plt.subplots(1, 2, figsize=(8, 3.0), gridspec_kw={"width_ratios": [1, 2]})
    z = slice(25, 65)
    a.plot(t[z], truth[z, 0, 1], color="0.75", lw=4, label="truth")
    a.plot(t[z], holes[z, 0, 1], "k.-", ms=3, lw=1, label="seen")
    mz = m.copy()
    mz[65:] = False
    a.plot(t[mz], outs["cubic"][mz, 0, 1], "o", ms=4, color="C0", label="cubic")
    a.plot(t[mz], outs["linear"][mz, 0, 1], "x", ms=4, color="C1", label="linear")
    a.set_title("an 8-frame gap", fontsize=8)
    a.set_xlabel("time (s)")
    a.set_ylabel("mm (y)")
    a.legend(fontsize=7)
    ax.plot(t, truth[:, 0, 1], color="0.75", lw=4, label="truth")
    ax.plot(t, holes[:, 0, 1], color="k", lw=1, label="seen (gaps of 8, 15, 80 frames)")
    rig = np.where(m, outs["rigid"][:, 0, 1], np.nan)
    ax.plot(t, rig, color="C2", lw=2, label="--rigid CL1,CL2,CL3,CL4 fills them all")
    ax.plot(t[m], outs["cubic"][m, 0, 1], "o", ms=3, color="C0", label="cubic: only the 8 (--max-gap 10)")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title("gapfill: spline for short gaps, rigid body for any", fontsize=9)
    save(fig, "filters_gapfill.png")


def plot_normalise():
    from mocapctl.filters.normalise import Normalise

    ch = walk(360, turn=80.0)
    ch[:, 1] += 7.0  # floating above the floor
    head = Header(kind="mechanical", frame_rate=120.0, frame_count=360, units="cm", skeleton=LEG)
    h, out, _, _ = through(lambda hd: Normalise(hd, up="z", units="m", floor=True, root_motion=True), stream(head, ch))
    before = forward(LEG, ch)
    after = forward(h.skeleton, out)
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(9, 3.0))
    for f in range(0, 360, 60):
        for j, p in enumerate(LEG.parents):
            if p >= 0:
                a.plot(before[f, [p, j], 0], before[f, [p, j], 1], color="C0", lw=1)
                b.plot(after[f, [p + 1, j + 1], 0], after[f, [p + 1, j + 1], 2], color="C0", lw=1)
    a.axhline(0, color="k", lw=0.8)
    b.axhline(0, color="k", lw=0.8)
    a.set_title("before: Y up, cm, feet above 0", fontsize=8)
    a.set_xlabel("x (cm)")
    a.set_ylabel("y (cm)")
    b.set_title("--up z --units m --floor", fontsize=8)
    b.set_xlabel("x (m)")
    b.set_ylabel("z (m)")
    c.plot(after[:, 1, 0], after[:, 1, 1], color="C0", lw=1, label="hips")
    c.plot(after[:, 0, 0], after[:, 0, 1], color="C3", lw=2, ls="--", label="new Root joint")
    heading = np.radians(out[:, 3])  # Root's Zrotation channel (the hips' ZXY order)
    for f in range(0, 360, 40):
        d = -0.25 * np.array([np.sin(heading[f]), -np.cos(heading[f])])  # forward (-y) turned by the heading
        c.annotate("", xy=after[f, 0, :2] - d, xytext=after[f, 0, :2],
                   arrowprops={"arrowstyle": "->", "color": "C3"})
    c.set_title("--root-motion, seen from above", fontsize=8)
    c.set_xlabel("x (m)")
    c.set_ylabel("y (m)")
    c.legend(fontsize=7)
    for ax in (a, b, c):
        ax.set_aspect("equal")
    save(fig, "filters_normalise.png")


if __name__ == "__main__":
    IMG.mkdir(parents=True, exist_ok=True)
    plot_trim()
    plot_resample()
    plot_smooth()
    plot_gapfill()
    plot_normalise()
