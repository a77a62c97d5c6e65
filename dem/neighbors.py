"""Cell list + Verlet skin neighbour list in a periodic cell (Numba, O(N)).

The cell is spanned by a_1 = (L_x, 0) and a_2 = (xy, L_y): a rectangle for the tilt xy = 0
[d_max], a parallelogram otherwise (the shear degree of freedom of the barostat,
dem.integrate._baro_half; its tilt stays small, |xy| < L_x/2 - cutoff). Positions are wrapped
into 0 <= y < L_y, then 0 <= x < L_x (a wrap in y moves x by -xy per period).

Layout (half list, CSR by the smaller index): for grain i, slots k in
``start[i]:start[i+1]`` hold neighbours ``nbr[k] = j > i`` sorted by j, with integer image
shifts ``shx[k], shy[k]`` so that the pair vector is
r_ij = x_j − x_i + shx a_1 + shy a_2 = (x_j − x_i + shx L_x + shy xy, y_j − y_i + shy L_y)
for the whole life of the list (positions are wrapped only at rebuilds).
Forces are added pair by pair to both grains by dem.integrate.scatter_forces, race-free
through stripes of rows (dem.integrate.stripes).

A pair is listed when |r_ij| < R_i + R_j + D0 + skin. The cell must satisfy
L_a > 2 (2 R_max + D0 + skin) so that each pair has a single image; when a cell is smaller
than 3 list cells in a direction, all cells in that direction are scanned (tiny boxes). In a
tilted cell the list cells along x are widened by |xy|: a pair across the y boundary is then
still found in the neighbouring cells.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


@njit(cache=True)
def wrap_positions(pos, L, xy=0.0):
    """Wrap positions into the cell in place: 0 <= y < L_y (x moves by -xy per period of y),
    then 0 <= x < L_x."""
    n = pos.shape[0]
    for i in range(n):
        y = pos[i, 1]
        ny = math.floor(y / L[1])
        y = y - ny * L[1]
        if y < 0.0:  # y / L_y rounded up to an integer
            y += L[1]
            ny -= 1
        if y >= L[1]:  # y a hair below a multiple of L_y: rounds to the next period
            y = 0.0
            ny += 1
        pos[i, 1] = y
        x = pos[i, 0] - ny * xy
        x = x % L[0]
        if x >= L[0]:
            x = 0.0
        pos[i, 0] = x


@njit(cache=True)
def _bin(pos, L, ncx, ncy):
    n = pos.shape[0]
    cell = np.empty(n, np.int64)
    wx = L[0] / ncx
    wy = L[1] / ncy
    for i in range(n):
        cx = int(pos[i, 0] / wx)
        cy = int(pos[i, 1] / wy)
        if cx >= ncx:
            cx = ncx - 1
        if cy >= ncy:
            cy = ncy - 1
        if cx < 0:
            cx = 0
        if cy < 0:
            cy = 0
        cell[i] = cx * ncy + cy
    cstart, cpart = _counting_sort(cell, ncx * ncy)
    return cell, cstart, cpart


@njit(cache=True)
def _counting_sort(keys, nbins):
    """CSR grouping of items by key: items of bin b are order[start[b]:start[b+1]], in
    increasing item index (serial, so the order is deterministic)."""
    start = np.zeros(nbins + 1, np.int64)
    for i in range(keys.shape[0]):
        start[keys[i] + 1] += 1
    for b in range(nbins):
        start[b + 1] += start[b]
    fill = start[:-1].copy()
    order = np.empty(keys.shape[0], np.int64)
    for i in range(keys.shape[0]):
        b = keys[i]
        order[fill[b]] = i
        fill[b] += 1
    return start, order


@njit(cache=True)
def _offsets(nc):
    if nc >= 3:
        off = np.empty(3, np.int64)
        off[0] = -1
        off[1] = 0
        off[2] = 1
        return off, True
    off = np.arange(nc).astype(np.int64)
    return off, False


@njit(cache=True, inline="always")
def _min_image(d, length, half):
    """Minimum image of a coordinate difference d of wrapped positions (|d| < length) and its
    image shift in cell lengths (-1, 0, 1)."""
    if d > half:
        return d - length, -1
    if d < -half:
        return d + length, 1
    return d, 0


@njit(parallel=True, cache=True)
def _scan(pos, radius, L, xy, extra, ncx, ncy, cell, cstart, cpart, start, nbr, shx, shy, count_only, counts):
    n = pos.shape[0]
    offx, relx = _offsets(ncx)
    offy, rely = _offsets(ncy)
    hx = 0.5 * L[0]
    hy = 0.5 * L[1]
    for i in prange(n):
        ci = cell[i]
        cxi = ci // ncy
        cyi = ci % ncy
        c = 0
        base = 0 if count_only else start[i]
        for ox in offx:
            cx = (cxi + ox) % ncx if relx else ox
            for oy in offy:
                cy = (cyi + oy) % ncy if rely else oy
                cc = cx * ncy + cy
                for q in range(cstart[cc], cstart[cc + 1]):
                    j = cpart[q]
                    if j <= i:
                        continue
                    dy, sy = _min_image(pos[j, 1] - pos[i, 1], L[1], hy)
                    dx, sx = _min_image(pos[j, 0] - pos[i, 0] + sy * xy, L[0], hx)
                    rc = radius[i] + radius[j] + extra
                    if dx * dx + dy * dy < rc * rc:
                        if not count_only:
                            nbr[base + c] = j
                            shx[base + c] = sx
                            shy[base + c] = sy
                        c += 1
        if count_only:
            counts[i] = c
        else:
            # insertion sort of the row by j (rows are short)
            s = start[i]
            e = start[i + 1]
            for a in range(s + 1, e):
                vj = nbr[a]
                vx = shx[a]
                vy = shy[a]
                b = a - 1
                while b >= s and nbr[b] > vj:
                    nbr[b + 1] = nbr[b]
                    shx[b + 1] = shx[b]
                    shy[b + 1] = shy[b]
                    b -= 1
                nbr[b + 1] = vj
                shx[b + 1] = vx
                shy[b + 1] = vy


@njit(cache=True)
def build(pos, radius, L, extra, cell_size, xy=0.0):
    """Build the half neighbour list. ``extra`` = D0 + skin, ``cell_size`` >= 2 R_max + extra,
    ``xy`` the tilt of the cell [d_max].

    Positions must already be wrapped (:func:`wrap_positions`). Returns start, nbr, shx, shy.
    """
    n = pos.shape[0]
    ncx = max(1, int(L[0] / (cell_size + abs(xy))))
    ncy = max(1, int(L[1] / cell_size))
    cell, cstart, cpart = _bin(pos, L, ncx, ncy)
    counts = np.zeros(n, np.int64)
    start = np.zeros(n + 1, np.int64)
    dummy_i = np.zeros(0, np.int64)
    dummy_s = np.zeros(0, np.int8)
    _scan(pos, radius, L, xy, extra, ncx, ncy, cell, cstart, cpart, start, dummy_i, dummy_s, dummy_s, True, counts)
    for i in range(n):
        start[i + 1] = start[i] + counts[i]
    p = start[n]
    nbr = np.empty(p, np.int64)
    shx = np.empty(p, np.int8)
    shy = np.empty(p, np.int8)
    _scan(pos, radius, L, xy, extra, ncx, ncy, cell, cstart, cpart, start, nbr, shx, shy, False, counts)
    return start, nbr, shx, shy


@njit(parallel=True, cache=True)
def carry_history(ostart, onbr, oact, oxi, opsi, start, nbr, act, xi, psi):
    """Copy the contact history (active flag, tangential spring, rolling spring) of each
    pair from an old list to a new one (both CSR, rows sorted by j); pairs absent from
    the old list start with zero history. Row-parallel merge, no shared writes."""
    n = start.shape[0] - 1
    for i in prange(n):
        a = ostart[i]
        ae = ostart[i + 1]
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            while a < ae and onbr[a] < j:
                a += 1
            if a < ae and onbr[a] == j:
                act[k] = oact[a]
                xi[k] = oxi[a]
                psi[k] = opsi[a]
            else:
                act[k] = 0
                xi[k] = 0.0
                psi[k] = 0.0


def nearest_image(d, L, xy=0.0):
    """Nearest periodic image of difference vectors ``d`` (…, 2) [d_max] in the cell spanned
    by (L_x, 0) and (xy, L_y), the way the list chooses it (y first, then x; exact for pairs
    closer than half the cell): returns (d + sx a_1 + sy a_2, sx, sy) with integer shifts."""
    d = np.array(d, float)
    L = np.asarray(L, float)
    sy = -np.round(d[..., 1] / L[1])
    d[..., 1] += sy * L[1]
    d[..., 0] += sy * xy
    sx = -np.round(d[..., 0] / L[0])
    d[..., 0] += sx * L[0]
    return d, sx, sy


def csr_from_pairs(n, ci, cj):
    """CSR (start, nbr, order) of pairs (i < j) sorted by (i, j); ``order`` maps CSR slots to
    input rows."""
    ci = np.asarray(ci, np.int64)
    cj = np.asarray(cj, np.int64)
    order = np.lexsort((cj, ci))
    counts = np.bincount(ci, minlength=n) if len(ci) else np.zeros(n, np.int64)
    start = np.zeros(n + 1, np.int64)
    start[1:] = np.cumsum(counts)
    return start, cj[order].copy(), order


def brute_force_pairs(pos, radius, L, extra, xy=0.0):
    """Reference O(N²) list of pairs (i < j) closer than R_i + R_j + extra: the nearest of the
    images x_j + m a_1 + l a_2 (m, l in -2..2) of the cell spanned by a_1 = (L_x, 0),
    a_2 = (xy, L_y), found by enumeration (independent of the list's minimum image)."""
    pos = np.asarray(pos, float)
    n = len(pos)
    img = np.array([[m * L[0] + l * xy, l * L[1]] for m in range(-2, 3) for l in range(-2, 3)])
    out = []
    for i in range(n):
        d = pos[i + 1 :] - pos[i]
        r = np.sqrt((((d[:, None, :] + img[None, :, :]) ** 2).sum(2)).min(1))
        rc = radius[i] + radius[i + 1 :] + extra
        for j in np.nonzero(r < rc)[0]:
            out.append((i, i + 1 + j))
    return out
