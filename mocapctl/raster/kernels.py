"""The rasteriser's numba kernels; ``reference.py`` holds the same in plain numpy.

Every kernel writes into buffers passed in (allocated once by the caller and
reused for every frame) and takes everything else as arguments: no globals,
so numba's cache stays valid. Buffers: ``color`` ``(H, W, 3)`` uint8,
``depth`` ``(H, W)`` float32 (1.0 = nothing drawn), ``hit`` ``(H, W, 2)``
float64 world (x, z) of the ground seen through each pixel (NaN: none).

Screen coordinates come from ``camera.Camera.project``: x right, y down,
pixel (col, row) centred at (col + 0.5, row + 0.5), depth in [0, 1].
A pixel belongs to a triangle when its centre is inside or on an edge.
Front faces are counter-clockwise as seen from the camera (trimesh's winding),
which in y-down pixel coordinates is a negative signed area; the others are culled.

The arithmetic is written once per pixel in a fixed order (no incremental
stepping, no fastmath), so the numpy reference gives the same bits.
"""

from __future__ import annotations

import math

import numpy as np

from formats.jit import jit


@jit(nogil=True)
def project(points, matrix, near, out):
    """``(V, 3)`` world points -> ``out`` ``(V, 3)`` screen x, y, depth through the 4×4
    ``matrix`` (viewport · projection · view); NaN for points with w < ``near``."""
    m = matrix
    for i in range(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        w = m[3, 0] * x + m[3, 1] * y + m[3, 2] * z + m[3, 3]
        if not w >= near:
            out[i, 0] = np.nan
            out[i, 1] = np.nan
            out[i, 2] = np.nan
            continue
        out[i, 0] = (m[0, 0] * x + m[0, 1] * y + m[0, 2] * z + m[0, 3]) / w
        out[i, 1] = (m[1, 0] * x + m[1, 1] * y + m[1, 2] * z + m[1, 3]) / w
        out[i, 2] = (m[2, 0] * x + m[2, 1] * y + m[2, 2] * z + m[2, 3]) / w


@jit(nogil=True)
def clip_near(vertices, normals, faces, face_rgb, matrix, near, out_screen, out_normals, out_faces,
              out_rgb):
    """Triangles that cross the near plane (``w = near`` through ``matrix``, as in
    :func:`project`), clipped to the part in front of it: up to two triangles each, their
    vertices in ``out_screen`` (x, y, depth), ``out_normals``, faces in ``out_faces`` and
    colours in ``out_rgb`` (sized ``4F``, ``4F``, ``2F``, ``2F`` for ``F`` faces); returns how
    many triangles were written. Triangles wholly in front are left to ``draw_triangles``
    (their vertices project finite), those wholly behind are dropped. A new vertex is
    interpolated along its edge in homogeneous coordinates (exact for the projection), at
    ``w = near``; its normal is the normalised interpolation of the edge's normals.
    """
    m = matrix
    nv = 0
    nt = 0
    hom = np.empty((3, 4))
    inside = np.empty(3, np.bool_)
    poly = np.empty((4, 4))  # x, y, z, w of the clipped polygon
    pnorm = np.empty((4, 3))
    for f in range(faces.shape[0]):
        count = 0
        finite = True
        for k in range(3):
            v = faces[f, k]
            x, y, z = vertices[v, 0], vertices[v, 1], vertices[v, 2]
            if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
                finite = False
            for r in range(4):
                hom[k, r] = m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + m[r, 3]
            inside[k] = hom[k, 3] >= near
            if inside[k]:
                count += 1
        if not finite or count == 0 or count == 3:
            continue
        n = 0
        for k in range(3):
            j = (k + 1) % 3
            a, b = faces[f, k], faces[f, j]
            if inside[k]:
                for r in range(4):
                    poly[n, r] = hom[k, r]
                for r in range(3):
                    pnorm[n, r] = normals[a, r]
                n += 1
            if inside[k] != inside[j]:
                t = (near - hom[k, 3]) / (hom[j, 3] - hom[k, 3])
                for r in range(3):
                    poly[n, r] = hom[k, r] + t * (hom[j, r] - hom[k, r])
                poly[n, 3] = near
                nx = normals[a, 0] + t * (normals[b, 0] - normals[a, 0])
                ny = normals[a, 1] + t * (normals[b, 1] - normals[a, 1])
                nz = normals[a, 2] + t * (normals[b, 2] - normals[a, 2])
                length = math.sqrt(nx * nx + ny * ny + nz * nz)
                if length > 0.0:
                    nx, ny, nz = nx / length, ny / length, nz / length
                pnorm[n, 0], pnorm[n, 1], pnorm[n, 2] = nx, ny, nz
                n += 1
        first = nv
        for i in range(n):
            w = poly[i, 3]
            out_screen[nv, 0] = poly[i, 0] / w
            out_screen[nv, 1] = poly[i, 1] / w
            out_screen[nv, 2] = max(0.0, poly[i, 2] / w)
            for r in range(3):
                out_normals[nv, r] = pnorm[i, r]
            nv += 1
        for i in range(1, n - 1):  # a fan: the winding, and so culling, is the triangle's
            out_faces[nt, 0] = first
            out_faces[nt, 1] = first + i
            out_faces[nt, 2] = first + i + 1
            for r in range(3):
                out_rgb[nt, r] = face_rgb[f, r]
            nt += 1
    return nt


@jit(nogil=True)
def _grow(rect, r0, r1, c0, c1):
    """Grow the dirty rectangle ``rect`` (row0, row1, col0, col1) to hold another box."""
    if r0 < rect[0]:
        rect[0] = r0
    if r1 > rect[1]:
        rect[1] = r1
    if c0 < rect[2]:
        rect[2] = c0
    if c1 > rect[3]:
        rect[3] = c1


@jit(nogil=True, inline="always")
def _finite(x, y, z):
    return math.isfinite(x) and math.isfinite(y) and math.isfinite(z)


@jit(nogil=True, inline="always")
def _box(x0, y0, x1, y1, x2, y2, height, width):
    """The pixels whose centres may lie in the triangle, clamped to the image:
    ``(r0, r1, c0, c1)``, inclusive; empty when ``r0 > r1`` or ``c0 > c1``."""
    c0 = math.ceil(min(x0, x1, x2) - 0.5)
    c1 = math.floor(max(x0, x1, x2) - 0.5)
    r0 = math.ceil(min(y0, y1, y2) - 0.5)
    r1 = math.floor(max(y0, y1, y2) - 0.5)
    if c0 < 0:
        c0 = 0
    if r0 < 0:
        r0 = 0
    if c1 > width - 1:
        c1 = width - 1
    if r1 > height - 1:
        r1 = height - 1
    return r0, r1, c0, c1


@jit(nogil=True, inline="always")
def _row_span(x0, y0, x1, y1, x2, y2, py, c0, c1):
    """``(lo, hi)``: the columns (floats) where all three edge functions can be <= 0 on the
    row through ``py``, within ``c0..c1`` and one pixel wider on each side than computed
    (the exact test per pixel decides, as in the reference); ``lo > hi``: none."""
    lo = c0 * 1.0
    hi = c1 * 1.0
    for e in range(3):
        if e == 0:
            xa, ya, ex, ey = x1, y1, x2 - x1, y2 - y1
        elif e == 1:
            xa, ya, ex, ey = x2, y2, x0 - x2, y0 - y2
        else:
            xa, ya, ex, ey = x0, y0, x1 - x0, y1 - y0
        if ey == 0.0:
            if ex * (py - ya) > 0.0:
                return 1.0, 0.0
            continue
        bound = xa + ex * (py - ya) / ey - 0.5  # the column (as a float) where w = 0
        if ey > 0.0:
            lo = max(lo, math.ceil(bound) - 1.0)
        else:
            hi = min(hi, math.floor(bound) + 1.0)
    return lo, hi


@jit(nogil=True)
def draw_triangles(screen, normals, faces, face_rgb, light, ambient, color, depth, rect):
    """Fill triangles with a z-buffer test, back-face culling and Gouraud-interpolated
    Lambert + ambient shading; returns how many triangles were not culled.

    ``screen`` ``(V, 3)`` x, y, depth per vertex (NaN: skip its triangles),
    ``normals`` ``(V, 3)`` unit world normals, ``faces`` ``(F, 3)`` vertex
    indices, ``face_rgb`` ``(F, 3)`` base colour in [0, 1], ``light`` ``(3,)``
    unit vector towards the light. A vertex's intensity is
    ``ambient + (1 - ambient) * max(0, n · light)``. ``rect`` ``(4,)`` int64
    (row0, row1, col0, col1, inclusive) grows to hold every bounding box drawn in.
    """
    height, width = depth.shape
    diffuse = 1.0 - ambient
    kept = 0
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        x0, y0, z0 = screen[a, 0], screen[a, 1], screen[a, 2]
        x1, y1, z1 = screen[b, 0], screen[b, 1], screen[b, 2]
        x2, y2, z2 = screen[c, 0], screen[c, 1], screen[c, 2]
        if not (_finite(x0, y0, z0) and _finite(x1, y1, z1) and _finite(x2, y2, z2)):
            continue
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if area >= 0.0:  # back face (or degenerate): front faces have area < 0 with y down
            continue
        kept += 1
        r0, r1, c0, c1 = _box(x0, y0, x1, y1, x2, y2, height, width)
        if c0 > c1 or r0 > r1:
            continue
        _grow(rect, r0, r1, c0, c1)
        i0 = ambient + diffuse * max(0.0, normals[a, 0] * light[0] + normals[a, 1] * light[1]
                                     + normals[a, 2] * light[2])
        i1 = ambient + diffuse * max(0.0, normals[b, 0] * light[0] + normals[b, 1] * light[1]
                                     + normals[b, 2] * light[2])
        i2 = ambient + diffuse * max(0.0, normals[c, 0] * light[0] + normals[c, 1] * light[1]
                                     + normals[c, 2] * light[2])
        cr, cg, cb = face_rgb[f, 0] * 255.0, face_rgb[f, 1] * 255.0, face_rgb[f, 2] * 255.0
        for row in range(int(r0), int(r1) + 1):
            py = row + 0.5
            lo, hi = _row_span(x0, y0, x1, y1, x2, y2, py, c0, c1)
            if lo > hi:
                continue
            for col in range(int(lo), int(hi) + 1):
                px = col + 0.5
                w0 = (x2 - x1) * (py - y1) - (y2 - y1) * (px - x1)
                w1 = (x0 - x2) * (py - y2) - (y0 - y2) * (px - x2)
                w2 = (x1 - x0) * (py - y0) - (y1 - y0) * (px - x0)
                if w0 > 0.0 or w1 > 0.0 or w2 > 0.0:
                    continue
                l0 = w0 / area
                l1 = w1 / area
                l2 = w2 / area
                z = l0 * z0 + l1 * z1 + l2 * z2
                if z < 0.0 or z >= depth[row, col]:
                    continue
                depth[row, col] = z
                s = l0 * i0 + l1 * i1 + l2 * i2
                color[row, col, 0] = min(255, int(cr * s + 0.5))
                color[row, col, 1] = min(255, int(cg * s + 0.5))
                color[row, col, 2] = min(255, int(cb * s + 0.5))
    return kept


@jit(nogil=True)
def draw_ground(inv_viewproj, viewproj, eye, ground_y, center_x, center_z, checker,
                fade0, fade1, rgb0, rgb1, background, color, depth, hit):
    """The background: a checkered plane ``y = ground_y`` fading into ``background``
    between ``fade0`` and ``fade1`` from (center_x, center_z); sky elsewhere.

    Casts a ray through every pixel centre; fills ``color``, ``depth`` and the
    ground point ``hit`` (NaN where the ray misses the ground).
    """
    height, width = depth.shape
    span = fade1 - fade0
    for row in range(height):
        ny = 1.0 - (row + 0.5) * 2.0 / height
        for col in range(width):
            nx = (col + 0.5) * 2.0 / width - 1.0
            # the pixel's point on the far plane, back in world coordinates
            hx = inv_viewproj[0, 0] * nx + inv_viewproj[0, 1] * ny + inv_viewproj[0, 2] + inv_viewproj[0, 3]
            hy = inv_viewproj[1, 0] * nx + inv_viewproj[1, 1] * ny + inv_viewproj[1, 2] + inv_viewproj[1, 3]
            hz = inv_viewproj[2, 0] * nx + inv_viewproj[2, 1] * ny + inv_viewproj[2, 2] + inv_viewproj[2, 3]
            hw = inv_viewproj[3, 0] * nx + inv_viewproj[3, 1] * ny + inv_viewproj[3, 2] + inv_viewproj[3, 3]
            dx = hx / hw - eye[0]
            dy = hy / hw - eye[1]
            dz = hz / hw - eye[2]
            t = (ground_y - eye[1]) / dy if dy != 0.0 else -1.0
            d = 2.0
            gx = 0.0
            gz = 0.0
            if t > 0.0 and t <= 1.0:
                gx = eye[0] + t * dx
                gz = eye[2] + t * dz
                cz = viewproj[2, 0] * gx + viewproj[2, 1] * ground_y + viewproj[2, 2] * gz + viewproj[2, 3]
                cw = viewproj[3, 0] * gx + viewproj[3, 1] * ground_y + viewproj[3, 2] * gz + viewproj[3, 3]
                d = 0.5 * (cz / cw) + 0.5
            if d > 1.0:
                hit[row, col, 0] = np.nan
                hit[row, col, 1] = np.nan
                depth[row, col] = 1.0
                for k in range(3):
                    color[row, col, k] = min(255, int(background[k] * 255.0 + 0.5))
                continue
            hit[row, col, 0] = gx
            hit[row, col, 1] = gz
            r = math.sqrt((gx - center_x) * (gx - center_x) + (gz - center_z) * (gz - center_z))
            f = (r - fade0) / span
            if f < 0.0:
                f = 0.0
            if f > 1.0:
                f = 1.0
            f = f * f * (3.0 - 2.0 * f)
            odd = (int(math.floor(gx / checker)) + int(math.floor(gz / checker))) & 1
            depth[row, col] = d if f < 1.0 else 1.0
            for k in range(3):
                g = rgb1[k] if odd else rgb0[k]
                color[row, col, k] = min(255, int((g * (1.0 - f) + background[k] * f) * 255.0 + 0.5))


@jit(nogil=True)
def draw_shadows(points, ground_y, radius, fade_height, strength, screen_matrix, hit, color, rect):
    """Soft contact shadows: a dark disc on the ground under each point, darkening
    ``color`` by ``a = a0 * (1 - d²)²`` (d: distance / disc radius), where
    ``a0 = strength * (1 - h / fade_height)`` falls with the point's height h
    and the disc widens with it. Uses ``hit`` from :func:`draw_ground`;
    grows ``rect`` like :func:`draw_triangles`.
    """
    height, width = hit.shape[0], hit.shape[1]
    m = screen_matrix
    for p in range(points.shape[0]):
        px, py, pz = points[p, 0], points[p, 1], points[p, 2]
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)):
            continue
        h = py - ground_y
        if h < 0.0:
            h = 0.0
        if h >= fade_height:
            continue
        a0 = strength * (1.0 - h / fade_height)
        rad = radius * (1.0 + h / fade_height)
        cmin, cmax, rmin, rmax = 1e30, -1e30, 1e30, -1e30
        behind = False
        for corner in range(4):
            qx = px + (rad if corner & 1 else -rad)
            qz = pz + (rad if corner & 2 else -rad)
            w = m[3, 0] * qx + m[3, 1] * ground_y + m[3, 2] * qz + m[3, 3]
            if w <= 0.0:
                behind = True
                break
            sx = (m[0, 0] * qx + m[0, 1] * ground_y + m[0, 2] * qz + m[0, 3]) / w
            sy = (m[1, 0] * qx + m[1, 1] * ground_y + m[1, 2] * qz + m[1, 3]) / w
            cmin, cmax = min(cmin, sx), max(cmax, sx)
            rmin, rmax = min(rmin, sy), max(rmax, sy)
        if behind:
            continue
        c0 = max(0, int(math.floor(cmin)))
        c1 = min(width - 1, int(math.ceil(cmax)))
        r0 = max(0, int(math.floor(rmin)))
        r1 = min(height - 1, int(math.ceil(rmax)))
        if c0 > c1 or r0 > r1:
            continue
        _grow(rect, r0, r1, c0, c1)
        inv = 1.0 / (rad * rad)
        for row in range(r0, r1 + 1):
            for col in range(c0, c1 + 1):
                gx = hit[row, col, 0]
                if gx != gx:
                    continue
                ex = gx - px
                ez = hit[row, col, 1] - pz
                d2 = (ex * ex + ez * ez) * inv
                if d2 >= 1.0:
                    continue
                a = a0 * (1.0 - d2) * (1.0 - d2)
                for k in range(3):
                    color[row, col, k] = int(color[row, col, k] * (1.0 - a) + 0.5)


@jit(nogil=True)
def downsample(src, factor, dst, rect):
    """Box filter over the ``dst`` pixels in ``rect`` (row0, row1, col0, col1, inclusive):
    each is the rounded mean of a ``factor``×``factor`` block of ``src``."""
    n = factor * factor
    half = n // 2
    r0 = max(rect[0], 0)
    r1 = min(rect[1], dst.shape[0] - 1)
    c0 = max(rect[2], 0)
    c1 = min(rect[3], dst.shape[1] - 1)
    if factor == 2:  # the common case, unrolled
        for row in range(r0, r1 + 1):
            a = src[2 * row]
            b = src[2 * row + 1]
            for col in range(c0, c1 + 1):
                for k in range(3):
                    s = (np.int32(a[2 * col, k]) + np.int32(a[2 * col + 1, k])
                         + np.int32(b[2 * col, k]) + np.int32(b[2 * col + 1, k]))
                    dst[row, col, k] = (s + 2) >> 2
        return
    for row in range(r0, r1 + 1):
        for col in range(c0, c1 + 1):
            for k in range(3):
                s = 0
                for i in range(factor):
                    for j in range(factor):
                        s += np.int32(src[row * factor + i, col * factor + j, k])
                dst[row, col, k] = (s + half) // n
