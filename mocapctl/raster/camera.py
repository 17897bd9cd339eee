"""Camera matrices in plain numpy (OpenGL conventions, column vectors).

* ``lookat(eye, target, up)``: world -> camera; the camera looks down its -z.
* ``perspective(fovy, aspect, near, far)``: camera -> clip; NDC z in [-1, 1].
* ``viewport(width, height)``: NDC -> pixels: x right, y *down*, the pixel
  (col, row) covering [col, col+1) x [row, row+1) (its centre at +0.5), depth
  z in [0, 1] (0 at the near plane).

``follows(mode, radius, scale)`` decides ``render --camera auto``: follow the
figure when the take's path is much wider than the figure.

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


#: ``--camera`` choices: ``auto`` follows a take whose bounds are wider than TRAVEL figures
CAMERA_MODES = ("auto", "fixed", "follow")
TRAVEL = 1.0  # bounding radius of the whole take / the figure's size beyond which auto follows


def follows(mode: str, radius: float, scale: float) -> bool:
    """Whether the camera follows the figure: ``follow`` always, ``fixed`` never, ``auto``
    when the bounding sphere of everything framed (``radius``: of the whole take, bounds
    that can be gathered chunk by chunk) is more than ``TRAVEL`` times the figure's size
    (``scale``): a walk across the lab, not a figure turning on the spot."""
    if mode not in CAMERA_MODES:
        raise ValueError(f"camera mode must be one of {', '.join(CAMERA_MODES)}, not {mode!r}")
    return mode == "follow" or (mode == "auto" and radius > TRAVEL * scale)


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
