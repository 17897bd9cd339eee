"""The rasteriser in plain numpy: what ``kernels.py`` is tested against.

Same signatures, same arithmetic in the same order (vectorised over the
pixels of a triangle's bounding box instead of looping), so the results are
bit for bit the same on the same input. Slow; for tests on small scenes.
"""

from __future__ import annotations

import math

import numpy as np


def project(points, matrix, near, out):
    m = matrix
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    w = m[3, 0] * x + m[3, 1] * y + m[3, 2] * z + m[3, 3]
    for k in range(3):
        out[:, k] = (m[k, 0] * x + m[k, 1] * y + m[k, 2] * z + m[k, 3]) / w
    out[~(w >= near)] = np.nan


def clip_near(vertices, normals, faces, face_rgb, matrix, near, out_screen, out_normals, out_faces, out_rgb):
    """The same clipping as the kernel: per face, in the same order of operations."""
    m = matrix
    nv = nt = 0
    for f in range(faces.shape[0]):
        idx = [int(v) for v in faces[f]]
        pts = vertices[idx]
        if not np.all(np.isfinite(pts)):
            continue
        hom = [[m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + m[r, 3] for r in range(4)] for x, y, z in pts.tolist()]
        inside = [h[3] >= near for h in hom]
        if sum(inside) in (0, 3):
            continue
        poly, pnorm = [], []
        for k in range(3):
            j = (k + 1) % 3
            a, b = idx[k], idx[j]
            if inside[k]:
                poly.append(list(hom[k]))
                pnorm.append([normals[a, r] for r in range(3)])
            if inside[k] != inside[j]:
                t = (near - hom[k][3]) / (hom[j][3] - hom[k][3])
                poly.append([hom[k][r] + t * (hom[j][r] - hom[k][r]) for r in range(3)] + [near])
                nrm = [normals[a, r] + t * (normals[b, r] - normals[a, r]) for r in range(3)]
                length = math.sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2])
                if length > 0.0:
                    nrm = [c / length for c in nrm]
                pnorm.append(nrm)
        first = nv
        for p, nrm in zip(poly, pnorm):
            out_screen[nv] = (p[0] / p[3], p[1] / p[3], max(0.0, p[2] / p[3]))
            out_normals[nv] = nrm
            nv += 1
        for i in range(1, len(poly) - 1):
            out_faces[nt] = (first, first + i, first + i + 1)
            out_rgb[nt] = face_rgb[f]
            nt += 1
    return nt


def _grow(rect, r0, r1, c0, c1):
    rect[0], rect[1] = min(rect[0], r0), max(rect[1], r1)
    rect[2], rect[3] = min(rect[2], c0), max(rect[3], c1)


def draw_triangles(screen, normals, faces, face_rgb, light, ambient, color, depth, rect):
    height, width = depth.shape
    diffuse = 1.0 - ambient
    kept = 0
    for f in range(faces.shape[0]):
        a, b, c = (int(i) for i in faces[f])
        (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = screen[a], screen[b], screen[c]
        if not np.all(np.isfinite(screen[[a, b, c]])):
            continue
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if area >= 0.0:
            continue
        kept += 1
        c0 = max(math.ceil(min(x0, x1, x2) - 0.5), 0)
        c1 = min(math.floor(max(x0, x1, x2) - 0.5), width - 1)
        r0 = max(math.ceil(min(y0, y1, y2) - 0.5), 0)
        r1 = min(math.floor(max(y0, y1, y2) - 0.5), height - 1)
        if c0 > c1 or r0 > r1:
            continue
        _grow(rect, r0, r1, c0, c1)
        inten = [ambient + diffuse * max(0.0, normals[v, 0] * light[0] + normals[v, 1] * light[1]
                                         + normals[v, 2] * light[2]) for v in (a, b, c)]
        py = (np.arange(r0, r1 + 1) + 0.5)[:, None]
        px = (np.arange(c0, c1 + 1) + 0.5)[None, :]
        w0 = (x2 - x1) * (py - y1) - (y2 - y1) * (px - x1)
        w1 = (x0 - x2) * (py - y2) - (y0 - y2) * (px - x2)
        w2 = (x1 - x0) * (py - y0) - (y1 - y0) * (px - x0)
        l0, l1, l2 = w0 / area, w1 / area, w2 / area
        z = l0 * z0 + l1 * z1 + l2 * z2
        block = depth[r0:r1 + 1, c0:c1 + 1]
        # one triangle never covers a pixel twice, so the test can be done at once
        win = (w0 <= 0.0) & (w1 <= 0.0) & (w2 <= 0.0) & (z >= 0.0) & (z < block)
        block[win] = z[win]
        s = l0 * inten[0] + l1 * inten[1] + l2 * inten[2]
        out = color[r0:r1 + 1, c0:c1 + 1]
        for k in range(3):
            v = np.minimum(255, (face_rgb[f, k] * 255.0 * s + 0.5).astype(np.int64))
            out[..., k][win] = v[win]
    return kept


def draw_ground(inv_viewproj, viewproj, eye, ground_y, center_x, center_z, checker,
                fade0, fade1, rgb0, rgb1, background, color, depth, hit):
    height, width = depth.shape
    m = inv_viewproj
    ny = (1.0 - (np.arange(height) + 0.5) * 2.0 / height)[:, None]
    nx = ((np.arange(width) + 0.5) * 2.0 / width - 1.0)[None, :]
    hx = m[0, 0] * nx + m[0, 1] * ny + m[0, 2] + m[0, 3]
    hy = m[1, 0] * nx + m[1, 1] * ny + m[1, 2] + m[1, 3]
    hz = m[2, 0] * nx + m[2, 1] * ny + m[2, 2] + m[2, 3]
    hw = m[3, 0] * nx + m[3, 1] * ny + m[3, 2] + m[3, 3]
    dx, dy, dz = hx / hw - eye[0], hy / hw - eye[1], hz / hw - eye[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dy != 0.0, (ground_y - eye[1]) / dy, -1.0)
        on = (t > 0.0) & (t <= 1.0)
        gx = np.where(on, eye[0] + t * dx, 0.0)
        gz = np.where(on, eye[2] + t * dz, 0.0)
        v = viewproj
        cz = v[2, 0] * gx + v[2, 1] * ground_y + v[2, 2] * gz + v[2, 3]
        cw = v[3, 0] * gx + v[3, 1] * ground_y + v[3, 2] * gz + v[3, 3]
        d = np.where(on, 0.5 * (cz / cw) + 0.5, 2.0)
    sky = d > 1.0
    r = np.sqrt((gx - center_x) * (gx - center_x) + (gz - center_z) * (gz - center_z))
    f = np.clip((r - fade0) / (fade1 - fade0), 0.0, 1.0)
    f = f * f * (3.0 - 2.0 * f)
    odd = ((np.floor(gx / checker).astype(np.int64) + np.floor(gz / checker).astype(np.int64)) & 1) == 1
    depth[...] = np.where(sky | (f >= 1.0), 1.0, d)
    hit[..., 0] = np.where(sky, np.nan, gx)
    hit[..., 1] = np.where(sky, np.nan, gz)
    for k in range(3):
        g = np.where(odd, rgb1[k], rgb0[k])
        ground = np.minimum(255, ((g * (1.0 - f) + background[k] * f) * 255.0 + 0.5).astype(np.int64))
        color[..., k] = np.where(sky, min(255, int(background[k] * 255.0 + 0.5)), ground)


def draw_shadows(points, ground_y, radius, fade_height, strength, screen_matrix, hit, color, rect):
    height, width = hit.shape[:2]
    m = screen_matrix
    for px, py, pz in np.asarray(points, dtype=np.float64):
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)):
            continue
        h = max(py - ground_y, 0.0)
        if h >= fade_height:
            continue
        a0 = strength * (1.0 - h / fade_height)
        rad = radius * (1.0 + h / fade_height)
        xs, ys = [], []
        behind = False
        for corner in range(4):
            qx = px + (rad if corner & 1 else -rad)
            qz = pz + (rad if corner & 2 else -rad)
            w = m[3, 0] * qx + m[3, 1] * ground_y + m[3, 2] * qz + m[3, 3]
            if w <= 0.0:
                behind = True
                break
            xs.append((m[0, 0] * qx + m[0, 1] * ground_y + m[0, 2] * qz + m[0, 3]) / w)
            ys.append((m[1, 0] * qx + m[1, 1] * ground_y + m[1, 2] * qz + m[1, 3]) / w)
        if behind:
            continue
        c0, c1 = max(0, math.floor(min(xs))), min(width - 1, math.ceil(max(xs)))
        r0, r1 = max(0, math.floor(min(ys))), min(height - 1, math.ceil(max(ys)))
        if c0 > c1 or r0 > r1:
            continue
        _grow(rect, r0, r1, c0, c1)
        g = hit[r0:r1 + 1, c0:c1 + 1]
        inv = 1.0 / (rad * rad)
        ex, ez = g[..., 0] - px, g[..., 1] - pz
        with np.errstate(invalid="ignore"):
            d2 = (ex * ex + ez * ez) * inv
            inside = d2 < 1.0  # False for NaN (no ground)
        a = a0 * (1.0 - d2) * (1.0 - d2)
        out = color[r0:r1 + 1, c0:c1 + 1]
        for k in range(3):
            v = (out[..., k] * (1.0 - a) + 0.5)
            out[..., k][inside] = v[inside].astype(np.int64)


def downsample(src, factor, dst, rect):
    r0, r1 = max(int(rect[0]), 0), min(int(rect[1]), dst.shape[0] - 1)
    c0, c1 = max(int(rect[2]), 0), min(int(rect[3]), dst.shape[1] - 1)
    if r0 > r1 or c0 > c1:
        return
    h, w = r1 - r0 + 1, c1 - c0 + 1
    n = factor * factor
    block = src[r0 * factor:(r1 + 1) * factor, c0 * factor:(c1 + 1) * factor].astype(np.int64)
    dst[r0:r1 + 1, c0:c1 + 1] = (block.reshape(h, factor, w, factor, 3).sum(axis=(1, 3)) + n // 2) // n
