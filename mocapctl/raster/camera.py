"""Camera matrices in plain numpy (OpenGL conventions, column vectors).

* ``lookat(eye, target, up)``: world -> camera; the camera looks down its -z.
* ``perspective(fovy, aspect, near, far)``: camera -> clip; NDC z in [-1, 1].
* ``viewport(width, height)``: NDC -> pixels: x right, y *down*, the pixel
  (col, row) covering [col, col+1) x [row, row+1) (its centre at +0.5), depth
  z in [0, 1] (0 at the near plane).

``fit_box_distance`` backs an orbit camera off until a box (the whole take's
bounds) fits the picture, each corner within its width and height;
``follows(mode, still, following)`` decides ``render --camera auto``: follow the
figure when that fixed view would show it smaller than ``FILL`` of the picture's
height and following it would show it bigger (``fill_at``: how big).

``Camera`` bundles an orbit camera (azimuth about the world's +Y from +Z,
elevation above the ground plane, distance from the target) with its image
size, and projects points to screen coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

UP = np.array([0.0, 1.0, 0.0])


def normalize(v):
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v)
    if not n > 0:
        raise ValueError("cannot normalize a zero vector")
    return v / n


def lookat(eye, target, up=UP) -> np.ndarray:
    """4×4 view matrix: ``eye`` to the origin, ``target`` on the -z axis, ``up`` towards +y."""
    eye = np.asarray(eye, dtype=np.float64)
    f = normalize(np.asarray(target, dtype=np.float64) - eye)  # forward
    s = np.cross(f, up)
    if np.linalg.norm(s) < 1e-12:  # looking straight up or down: any side vector will do
        s = np.cross(f, [0.0, 0.0, 1.0])
    s = normalize(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fovy_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """4×4 projection (``gluPerspective``): vertical field of view in degrees."""
    f = 1.0 / math.tan(math.radians(fovy_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def viewport(width: int, height: int) -> np.ndarray:
    """4×4 NDC -> screen: x in [0, width], y in [0, height] downwards, z in [0, 1]."""
    m = np.eye(4)
    m[0, 0], m[0, 3] = width / 2.0, width / 2.0
    m[1, 1], m[1, 3] = -height / 2.0, height / 2.0
    m[2, 2], m[2, 3] = 0.5, 0.5
    return m


def orbit_eye(target, azimuth_deg: float, elevation_deg: float, distance: float) -> np.ndarray:
    """Where an orbit camera sits: azimuth about +Y from +Z towards +X, elevation above XZ."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    d = np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)])
    return np.asarray(target, dtype=np.float64) + distance * d


#: ``--camera`` choices: ``auto`` follows a take whose whole path, framed, leaves the figure small
CAMERA_MODES = ("auto", "fixed", "follow")
FILL = 0.55  # the share of the picture's height below which auto follows (the figure at the path's centre)
GAIN = 1.15  # ... if following shows the figure at least this much bigger (a camera kept still otherwise)


def follows(mode: str, still: float = 0.0, following: float = 1.0) -> bool:
    """Whether the camera follows the figure: ``follow`` always, ``fixed`` never, ``auto``
    when the fixed camera that frames the whole take (a file: all of it; a stream: its first
    second) would show the figure at ``still`` of the picture's height, less than ``FILL``,
    and a camera that follows it would show it ``GAIN`` times bigger or more (at
    ``following``): a walk across the lab, not a figure turning on the spot, which stays
    in a still frame."""
    if mode not in CAMERA_MODES:
        raise ValueError(f"camera mode must be one of {', '.join(CAMERA_MODES)}, not {mode!r}")
    return mode == "follow" or (mode == "auto" and still < FILL and following >= GAIN * still)


def fill_at(height: float, distance: float, fovy_deg: float) -> float:
    """The share of the picture's height an upright figure ``height`` tall takes at ``distance``."""
    return height / (2.0 * distance * math.tan(math.radians(fovy_deg) / 2.0))


def fit_box_distance(lo, hi, target, azimuth_deg: float, elevation_deg: float, fovy_deg: float,
                     aspect: float, margin: float = 1.15) -> float:
    """The distance at which an orbit camera aimed at ``target`` sees every corner of the box
    ``lo``..``hi`` inside the picture, ``margin`` times inside its edges: a take's path framed
    by the width a wide picture has, not by the bounding sphere fitted to its height."""
    view = lookat(orbit_eye(np.zeros(3), azimuth_deg, elevation_deg, 1.0), np.zeros(3))
    side, up, back = view[0, :3], view[1, :3], view[2, :3]  # the picture's right, up, and to the eye
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    corners = np.array([[(lo, hi)[i >> k & 1][k] for k in range(3)] for i in range(8)]) - target
    tan_v = math.tan(math.radians(fovy_deg) / 2.0) / margin
    tan_h = tan_v * aspect
    toward = corners @ back  # how much nearer the camera each corner is than the target
    need = np.maximum(np.abs(corners @ side) / tan_h, np.abs(corners @ up) / tan_v) + toward
    return float(max(need.max(), 1e-9))


def fit_distance(radius: float, fovy_deg: float, aspect: float, margin: float = 1.08) -> float:
    """Distance at which a sphere of ``radius`` fills the narrower field of view."""
    half_v = math.radians(fovy_deg) / 2.0
    half_h = math.atan(math.tan(half_v) * aspect)
    return margin * radius / math.sin(min(half_v, half_h))


@dataclass
class Camera:
    """An orbit camera and the image it makes; ``matrix`` maps world points to screen (x, y, depth, w)."""

    width: int
    height: int
    target: np.ndarray
    distance: float
    azimuth: float = 30.0
    elevation: float = 15.0
    fovy: float = 40.0

    def __post_init__(self):
        self.target = np.asarray(self.target, dtype=np.float64)
        self.update()

    def update(self) -> None:
        """Recompute the matrices (after changing ``target`` or another field)."""
        self.eye = orbit_eye(self.target, self.azimuth, self.elevation, self.distance)
        self.near = max(self.distance * 1e-2, 1e-9)
        self.far = self.distance * 50.0
        self.view = lookat(self.eye, self.target)
        self.proj = perspective(self.fovy, self.width / self.height, self.near, self.far)
        self.viewproj = self.proj @ self.view
        self.screen = viewport(self.width, self.height) @ self.viewproj

    def scaled(self, factor: int) -> "Camera":
        """The same view at ``factor`` times the resolution (for supersampling)."""
        return Camera(self.width * factor, self.height * factor, self.target.copy(), self.distance,
                      self.azimuth, self.elevation, self.fovy)

    def project(self, points) -> np.ndarray:
        """``(..., 3)`` world points -> ``(..., 3)`` screen x, y (pixels) and depth z in [0, 1].

        Points at or behind the near plane come out as NaN.
        """
        p = np.asarray(points, dtype=np.float64)
        m = self.screen
        x = p[..., 0:1] * m[:, 0] + p[..., 1:2] * m[:, 1] + p[..., 2:3] * m[:, 2] + m[:, 3]
        w = x[..., 3:4]
        with np.errstate(invalid="ignore", divide="ignore"):
            out = x[..., :3] / w
        out[(w[..., 0] < self.near)] = np.nan
        return out
