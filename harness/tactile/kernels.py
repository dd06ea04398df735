"""The tactile model's inner loops, compiled with numba.

Why compiled: a pad's markers are ~30 small array operations on a 40 x 30 grid, and on two
cores the call overhead of each (not the arithmetic) was most of the tactile model's cost.
Why these loops and not numpy: numba without fastmath does IEEE arithmetic in the order
written, so these readings do not depend on which SIMD kernels numpy, BLAS or OpenCV pick
on a given CPU (AVX-512 or not).

Each kernel is one job the tactile model used to do with several numpy calls: casting the
gel's rays into a primitive, the gel's Gaussian blur, the depth slope and the footprint
distance sampled at the markers, and the marker descriptor's sums. `cache=True`: compiled
once per machine, into the package's __pycache__.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

BOX, SPHERE, CYLINDER, CAPSULE = 0, 1, 2, 3  # shape kinds `cast` knows
_EPS = 1e-12
_INF = math.inf


# ----------------------------------------------------------------------------- raycasting
@njit(cache=True)
def _entry_box(o, d, h):
    t_near, t_far = -_INF, _INF
    for i in range(3):
        if abs(d[i]) < _EPS:  # parallel to this slab: inside it or never
            if abs(o[i]) > h[i]:
                t_near = _INF
            continue
        t1, t2 = (-h[i] - o[i]) / d[i], (h[i] - o[i]) / d[i]
        t_near = max(t_near, min(t1, t2))
        t_far = min(t_far, max(t1, t2))
    return t_near if t_near <= t_far else _INF


@njit(cache=True)
def _entry_sphere(ox, oy, oz, d, r):
    b = ox * d[0] + oy * d[1] + oz * d[2]
    disc = b * b - (ox * ox + oy * oy + oz * oz - r * r)
    return -b - math.sqrt(disc) if disc >= 0.0 else _INF


@njit(cache=True)
def _entry_cylinder(o, d, r, half):
    a = d[0] * d[0] + d[1] * d[1]
    c = o[0] * o[0] + o[1] * o[1] - r * r
    if a < _EPS:  # along the axis: inside the circle or never
        t_in, t_out = (-_INF, _INF) if c <= 0.0 else (_INF, -_INF)
    else:
        b = o[0] * d[0] + o[1] * d[1]
        disc = b * b - a * c
        if disc >= 0.0:
            sq = math.sqrt(disc)
            t_in, t_out = (-b - sq) / a, (-b + sq) / a
        else:
            t_in, t_out = _INF, -_INF
    if abs(d[2]) < _EPS:
        z_in, z_out = (-_INF, _INF) if abs(o[2]) <= half else (_INF, -_INF)
    else:
        t1, t2 = (-half - o[2]) / d[2], (half - o[2]) / d[2]
        z_in, z_out = min(t1, t2), max(t1, t2)
    entry, leave = max(t_in, z_in), min(t_out, z_out)
    return entry if entry <= leave else _INF


@njit(cache=True)
def cast(kind, dims, rot, trans, xs, ys, z0, best, hits, local_rot, local_trans):
    """Rays from the gel at (x, y, z0) for every (y in ys, x in xs), row-major, along the
    pad's +z into one primitive. rot, trans: the pad frame into the shape's frame. Where a
    ray enters it before `best` (a distance along the ray), best takes that distance and,
    when hits has rows, hits the entry point in the object's frame (local_rot, local_trans:
    the shape's frame into the object's). dims: box half extents; sphere radius;
    cylinder and capsule radius and half length."""
    d = rot[:, 2].copy()  # the pad normal in the shape's frame
    o = np.empty(3)
    keep_hits = hits.shape[0] > 0
    k = 0
    for y in ys:
        for x in xs:
            for i in range(3):
                o[i] = rot[i, 0] * x + rot[i, 1] * y + rot[i, 2] * z0 + trans[i]
            if kind == BOX:
                t = _entry_box(o, d, dims)
            elif kind == SPHERE:
                t = _entry_sphere(o[0], o[1], o[2], d, dims[0])
            elif kind == CYLINDER:
                t = _entry_cylinder(o, d, dims[0], dims[1])
            else:  # capsule: a cylinder and a sphere on each end
                t = min(_entry_cylinder(o, d, dims[0], dims[1]),
                        _entry_sphere(o[0], o[1], o[2] - dims[1], d, dims[0]),
                        _entry_sphere(o[0], o[1], o[2] + dims[1], d, dims[0]))
            if t < best[k]:
                best[k] = t
                if keep_hits:
                    px, py, pz = o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]
                    for i in range(3):
                        hits[k, i] = (local_rot[i, 0] * px + local_rot[i, 1] * py
                                      + local_rot[i, 2] * pz + local_trans[i])
            k += 1


# ----------------------------------------------------------------------------- the blur
@njit(cache=True)
def gaussian_taps(sigma):
    """OpenCV's Gaussian kernel for a float image: round(8 sigma + 1) taps made odd, summing
    to 1 (its rule, so the blur reaches as far as cv2.GaussianBlur's did)."""
    half = int(np.rint(sigma * 8.0 + 1.0)) // 2
    taps = np.empty(2 * half + 1)
    total = 0.0
    for i in range(-half, half + 1):
        taps[i + half] = math.exp(-(i * i) / (2.0 * sigma * sigma))
        total += taps[i + half]
    for i in range(taps.shape[0]):
        taps[i] /= total
    return taps


@njit(cache=True)
def _nonzero_box(img):
    """(first row, last row, first col, last col) of img's non-zero pixels; rows -1 if none."""
    h, w = img.shape
    r0, r1, c0, c1 = h, -1, w, -1
    for r in range(h):
        for c in range(w):
            if img[r, c] != 0.0:
                r0, r1, c0, c1 = min(r0, r), max(r1, r), min(c0, c), max(c1, c)
    return r0, r1, c0, c1


@njit(cache=True)
def _blur_rows(img, taps, rows, c0, c1, replicate, out):
    """out[r, c0:c1] = the taps along row r of img, for r in rows (the image's border
    repeated, or zeros beyond it). Padded first, so the inner loop runs over columns
    without a branch and compiles to SIMD: each pixel still sums its taps in order."""
    half = taps.shape[0] // 2
    w = img.shape[1]
    line = np.zeros(w + 2 * half)
    acc = np.empty(c1 - c0)
    for r in rows:
        line[half:half + w] = img[r]
        if replicate:
            line[:half] = img[r, 0]
            line[half + w:] = img[r, w - 1]
        acc[:] = 0.0
        for j in range(taps.shape[0]):
            t = taps[j]
            seg = line[c0 + j:c1 + j]
            for c in range(acc.shape[0]):
                acc[c] += t * seg[c]
        out[r, c0:c1] = acc


@njit(cache=True)
def gaussian_blur(img, sigma, replicate):
    """Separable Gaussian blur of a (H, W) float image, along rows then columns. Border:
    the edge pixel repeated (replicate) or zeros (the gel beyond the image is unpressed).
    Only the window within the kernel's reach of a non-zero pixel is computed: the rest
    stays exactly 0."""
    h, w = img.shape
    out = np.zeros((h, w))
    r0, r1, c0, c1 = _nonzero_box(img)
    if r1 < 0:
        return out
    taps = gaussian_taps(sigma)
    half = taps.shape[0] // 2
    # With replicate, an edge pixel also stands for those beyond it, so a box at the
    # border reaches as far as the border's pixel does: the window stays in the image.
    rr0, rr1 = max(r0 - half, 0), min(r1 + half, h - 1) + 1
    cc0, cc1 = max(c0 - half, 0), min(c1 + half, w - 1) + 1
    across = np.zeros((h, w))
    _blur_rows(img, taps, range(r0, r1 + 1), cc0, cc1, replicate, across)
    down = np.zeros((w, h))
    _blur_rows(across.T.copy(), taps, range(cc0, cc1), rr0, rr1, replicate, down)
    out[:, :] = down.T
    return out


# ------------------------------------------------------------------- sampled at markers
@njit(cache=True)
def _cell(h, w, r, c):
    """The pixel (i, j) whose cell with (i + 1, j + 1) holds fractional (row, col) r, c
    (clamped to the grid: the edge beyond), and the fractions (fr, fc) across it."""
    r = min(max(r, 0.0), h - 1.0)
    c = min(max(c, 0.0), w - 1.0)
    i, j = min(int(r), h - 2), min(int(c), w - 2)
    return i, j, r - i, c - j


@njit(cache=True)
def _mix(fr, fc, f00, f01, f10, f11):
    """Linear between a cell's four corner values."""
    return (1.0 - fr) * ((1.0 - fc) * f00 + fc * f01) + fr * ((1.0 - fc) * f10 + fc * f11)


@njit(cache=True)
def _bilinear(field, r, c):
    """field at fractional (row, col), linear between pixel centres, the edge beyond."""
    i, j, fr, fc = _cell(field.shape[0], field.shape[1], r, c)
    return _mix(fr, fc, field[i, j], field[i, j + 1], field[i + 1, j], field[i + 1, j + 1])


@njit(cache=True)
def _slope(f, i, j, spacing, axis):
    """numpy.gradient's central (one-sided at the edges) difference of f at (i, j)."""
    n = f.shape[axis]
    k = i if axis == 0 else j
    lo, hi = max(k - 1, 0), min(k + 1, n - 1)
    if axis == 0:
        return (f[hi, j] - f[lo, j]) / ((hi - lo) * spacing)
    return (f[i, hi] - f[i, lo]) / ((hi - lo) * spacing)


@njit(cache=True)
def slope_at(f, rows, cols, spacing):
    """(N, 2) the slope (d/dx along columns, d/dy along rows) of f, each component
    sampled bilinearly at fractional (rows, cols) from the pixels' own slopes."""
    h, w = f.shape
    out = np.zeros((rows.shape[0], 2))
    for n in range(rows.shape[0]):
        i, j, fr, fc = _cell(h, w, rows[n], cols[n])
        for axis, col in ((1, 0), (0, 1)):
            out[n, col] = _mix(fr, fc, _slope(f, i, j, spacing, axis),
                               _slope(f, i, j + 1, spacing, axis),
                               _slope(f, i + 1, j, spacing, axis),
                               _slope(f, i + 1, j + 1, spacing, axis))
    return out


@njit(cache=True)
def footprint_distance_at(mask, rows, cols):
    """(N,) Euclidean distance in pixels from each pixel centre to the nearest pixel of
    mask (0 on it), sampled bilinearly at fractional (rows, cols): an exact distance
    transform, evaluated only at the pixels the samples read. mask must have a pixel set."""
    h, w = mask.shape
    # per column, the distance along it to the nearest mask pixel (-1: none in the column)
    down = np.full((h, w), -1, np.int64)
    for c in range(w):
        last = -1
        for r in range(h):
            if mask[r, c]:
                last = r
            down[r, c] = r - last if last >= 0 else -1
        last = -1
        for r in range(h - 1, -1, -1):
            if mask[r, c]:
                last = r
            if last >= 0 and (down[r, c] < 0 or last - r < down[r, c]):
                down[r, c] = last - r
    dist = np.full((h, w), -1.0)
    out = np.empty(rows.shape[0])
    for n in range(rows.shape[0]):
        i, j, _, _ = _cell(h, w, rows[n], cols[n])
        for a in range(i, i + 2):
            for b in range(j, j + 2):
                if dist[a, b] < 0.0:
                    best = -1
                    for cc in range(w):
                        g = down[a, cc]
                        if g >= 0:
                            d2 = (b - cc) * (b - cc) + g * g
                            if best < 0 or d2 < best:
                                best = d2
                    dist[a, b] = math.sqrt(best)
        out[n] = _bilinear(dist, rows[n], cols[n])
    return out


# ------------------------------------------------------------------ the marker descriptor
@njit(cache=True)
def marker_descriptor(ref, motion, active_mm):
    """(7,) of pad_marker_descriptor and whether its affine fit was well posed: mean dx, dy
    and mean, max |motion|, the divergence and curl of the |motion|-weighted affine fit
    motion ~ A (x - c) + b, the fraction of markers moving more than active_mm. With
    c the weighted centroid the fit splits: A = S_yx S_xx^-1 (2 x 2)."""
    n = ref.shape[0]
    out = np.zeros(7)
    mag = np.empty(n)
    wsum, cx, cy, active = 0.0, 0.0, 0.0, 0
    for k in range(n):
        mag[k] = math.sqrt(motion[k, 0] * motion[k, 0] + motion[k, 1] * motion[k, 1])
        out[0] += motion[k, 0]
        out[1] += motion[k, 1]
        out[2] += mag[k]
        out[3] = max(out[3], mag[k])
        wsum += mag[k]
        cx += mag[k] * ref[k, 0]
        cy += mag[k] * ref[k, 1]
        if mag[k] > active_mm:
            active += 1
    out[0] /= n
    out[1] /= n
    out[2] /= n
    out[6] = active / n
    if wsum <= 1e-12:
        return out, True
    cx, cy = cx / wsum, cy / wsum
    sxx, sxy, syy = 0.0, 0.0, 0.0  # weighted second moments of x - c
    a00, a01, a10, a11 = 0.0, 0.0, 0.0, 0.0  # weighted motion times (x - c)
    for k in range(n):
        dx, dy = ref[k, 0] - cx, ref[k, 1] - cy
        sxx += mag[k] * dx * dx
        sxy += mag[k] * dx * dy
        syy += mag[k] * dy * dy
        a00 += mag[k] * motion[k, 0] * dx
        a01 += mag[k] * motion[k, 0] * dy
        a10 += mag[k] * motion[k, 1] * dx
        a11 += mag[k] * motion[k, 1] * dy
    det = sxx * syy - sxy * sxy
    if det <= 1e-9 * (sxx + syy) ** 2:  # the moving markers lie on a line: ill posed
        return out, False
    # A = [[a00, a01], [a10, a11]] @ inv([[sxx, sxy], [sxy, syy]])
    d00, d11 = (a00 * syy - a01 * sxy) / det, (a11 * sxx - a10 * sxy) / det
    d10, d01 = (a10 * syy - a11 * sxy) / det, (a01 * sxx - a00 * sxy) / det
    out[4] = d00 + d11
    out[5] = d10 - d01
    return out, True


# ------------------------------------------------------------------------ the gel's light
@njit(cache=True)
def phong(nx, ny, nz, lx, ly, lz, diffuse, specular, shininess):
    """One light's (l) diffuse + specular intensity at unit normal n, viewer along +z."""
    ndotl = nx * lx + ny * ly + nz * lz
    reflect_z = 2.0 * ndotl * nz - lz
    return diffuse * max(ndotl, 0.0) + specular * max(reflect_z, 0.0) ** shininess


@njit(cache=True)
def shade_pressed(depth, mm_per_px, lights, diffuse, specular, shininess, img):
    """Add to img (H, W, 3) what each light's Phong term (diffuse + specular, viewer along
    +z) gains or loses where the gel is pressed: the surface z = -depth against the flat
    gel. Only the pressed box and a pixel round it: the flat gel adds exactly nothing.
    The slopes are numpy.gradient's over that box (one-sided at its edges)."""
    h, w = depth.shape
    r0, r1, c0, c1 = _nonzero_box(depth)
    if r1 < 0:
        return
    r0, r1, c0, c1 = max(r0 - 1, 0), min(r1 + 2, h), max(c0 - 1, 0), min(c1 + 2, w)
    flat = np.empty(3)
    for k in range(3):  # the flat gel's normal is +z
        flat[k] = phong(0.0, 0.0, 1.0, lights[k, 0], lights[k, 1], lights[k, 2], diffuse,
                        specular, shininess)
    step = np.array([0.0, 1.0 / mm_per_px, 0.5 / mm_per_px])  # 1 / (pixels apart * size)
    for r in range(r0, r1):
        lo_r, hi_r = max(r - 1, r0), min(r + 1, r1 - 1)
        for c in range(c0, c1):
            lo_c, hi_c = max(c - 1, c0), min(c + 1, c1 - 1)
            gx = (depth[r, hi_c] - depth[r, lo_c]) * step[hi_c - lo_c]
            gy = (depth[hi_r, c] - depth[lo_r, c]) * step[hi_r - lo_r]
            nz = 1.0 / math.sqrt(gx * gx + gy * gy + 1.0)
            nx, ny = gx * nz, gy * nz
            for k in range(3):
                img[r, c, k] += phong(nx, ny, nz, lights[k, 0], lights[k, 1], lights[k, 2],
                                      diffuse, specular, shininess) - flat[k]
