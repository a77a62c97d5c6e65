"""Cell list + Verlet skin neighbour list in a periodic rectangular cell (Numba, O(N)).

Layout (half list, CSR by the smaller index): for grain i, slots k in
``start[i]:start[i+1]`` hold neighbours ``nbr[k] = j > i`` sorted by j, with integer image
shifts ``shx[k], shy[k]`` so that the pair vector is r_ij = x_j − x_i + (shx L_x, shy L_y)
for the whole life of the list (positions are wrapped into [0, L) only at rebuilds).
Forces are added pair by pair to both grains by dem.integrate.scatter_forces, race-free
through stripes of rows (dem.integrate.stripes).

A pair is listed when |r_ij| < R_i + R_j + D0 + skin. The cell must satisfy
L_a > 2 (2 R_max + D0 + skin) so that each pair has a single image; when a cell is smaller
than 3 list cells in a direction, all cells in that direction are scanned (tiny boxes).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True)
def wrap_positions(pos, L):
    """Wrap positions into [0, L) in place."""
    n = pos.shape[0]
    for i in range(n):
        for a in range(2):
            x = pos[i, a] % L[a]
            if x >= L[a]:
                x = 0.0
            pos[i, a] = x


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
def _scan(pos, radius, L, extra, ncx, ncy, cell, cstart, cpart, start, nbr, shx, shy, count_only, counts):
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
                    dx, sx = _min_image(pos[j, 0] - pos[i, 0], L[0], hx)
                    dy, sy = _min_image(pos[j, 1] - pos[i, 1], L[1], hy)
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
def build(pos, radius, L, extra, cell_size):
    """Build the half neighbour list. ``extra`` = D0 + skin, ``cell_size`` >= 2 R_max + extra.

    Positions must already be wrapped into [0, L). Returns start, nbr, shx, shy.
    """
    n = pos.shape[0]
    ncx = max(1, int(L[0] / cell_size))
    ncy = max(1, int(L[1] / cell_size))
    cell, cstart, cpart = _bin(pos, L, ncx, ncy)
    counts = np.zeros(n, np.int64)
    start = np.zeros(n + 1, np.int64)
    dummy_i = np.zeros(0, np.int64)
    dummy_s = np.zeros(0, np.int8)
    _scan(pos, radius, L, extra, ncx, ncy, cell, cstart, cpart, start, dummy_i, dummy_s, dummy_s, True, counts)
    for i in range(n):
        start[i + 1] = start[i] + counts[i]
    p = start[n]
    nbr = np.empty(p, np.int64)
    shx = np.empty(p, np.int8)
    shy = np.empty(p, np.int8)
    _scan(pos, radius, L, extra, ncx, ncy, cell, cstart, cpart, start, nbr, shx, shy, False, counts)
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


def brute_force_pairs(pos, radius, L, extra):
    """Reference O(N²) list of pairs (i < j) closer than R_i + R_j + extra (minimum image)."""
    pos = np.asarray(pos, float)
    n = len(pos)
    out = []
    for i in range(n):
        d = pos[i + 1 :] - pos[i]
        d -= L * np.round(d / L)
        r = np.sqrt((d**2).sum(1))
        rc = radius[i] + radius[i + 1 :] + extra
        for j in np.nonzero(r < rc)[0]:
            out.append((i, i + 1 + j))
    return out
