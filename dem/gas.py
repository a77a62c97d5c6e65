"""Stage 1 of the assembly (dem.assemble): the granular gas.

N disks (diameters uniform in [d_min, d_max]) placed at random without overlap (random
sequential addition) at solid fraction ``phi_gas`` in a periodic cell of aspect ratio
``aspect`` (L_x/L_y); random Gaussian velocities of rms ``v0`` [d_max/t0] per component, zero
total momentum.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from powderwaves.errors import InputError
from dem.io import Packing
from dem.params import AssemblyParams, ContactParams, SizeParams


@njit(cache=True)
def _rsa(radius, L, cand, cell_size):
    """Random sequential addition: grain i takes the first candidate point not overlapping
    the grains already placed (grid of cells of size >= d_max). Returns positions, ok."""
    n = radius.shape[0]
    ncx = max(1, int(L[0] / cell_size))
    ncy = max(1, int(L[1] / cell_size))
    cap = 16
    grid = -np.ones((ncx, ncy, cap), np.int64)
    cnt = np.zeros((ncx, ncy), np.int64)
    pos = np.zeros((n, 2))
    c = 0
    for i in range(n):
        placed = False
        while c < cand.shape[0]:
            x = cand[c, 0] * L[0]
            y = cand[c, 1] * L[1]
            c += 1
            cx = min(int(x / L[0] * ncx), ncx - 1)
            cy = min(int(y / L[1] * ncy), ncy - 1)
            ok = True
            for ox in range(-1, 2):
                for oy in range(-1, 2):
                    gx = (cx + ox) % ncx
                    gy = (cy + oy) % ncy
                    for q in range(cnt[gx, gy]):
                        j = grid[gx, gy, q]
                        dx = pos[j, 0] - x
                        dy = pos[j, 1] - y
                        dx -= L[0] * round(dx / L[0])
                        dy -= L[1] * round(dy / L[1])
                        rr = radius[i] + radius[j]
                        if dx * dx + dy * dy < rr * rr:
                            ok = False
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok and cnt[cx, cy] < cap:
                pos[i, 0] = x
                pos[i, 1] = y
                grid[cx, cy, cnt[cx, cy]] = i
                cnt[cx, cy] += 1
                placed = True
                break
        if not placed:
            return pos, False
    return pos, True


def make_gas(ap: AssemblyParams, sp: SizeParams, cp: ContactParams, rng):
    """The initial granular gas as a Packing (see module docstring)."""
    radius = sp.sample(ap.n, rng) / sp.d_max * 1.0 if sp.d_max != 1.0 else sp.sample(ap.n, rng)
    area = float(np.pi * np.sum(radius**2)) / ap.phi_gas
    Ly = math.sqrt(area / ap.aspect)
    Lx = ap.aspect * Ly
    L = np.array([Lx, Ly])
    if L.min() < 2 * (2 * radius.max() + cp.D0) * 1.05:
        raise InputError(f"n = {ap.n} too small for a periodic cell at phi_gas = {ap.phi_gas} "
                         f"(cell {Lx:.2f} x {Ly:.2f} must exceed 2 (d_max + D0))")
    cand = rng.random((200 * ap.n + 1000, 2))
    pos, ok = _rsa(radius, L, cand, float(2 * radius.max()))
    if not ok:
        raise InputError(f"could not place {ap.n} grains at phi_gas = {ap.phi_gas}")
    # number the grains by x (a relabelling, physically nothing): the stripes of the force
    # scatter (dem.integrate.stripes) are then nearly contiguous index ranges and a grain's
    # neighbours are near it in memory; the cohesive assembly moves grains little relative to
    # their neighbours, so the order survives into the packing (about an eighth of the step
    # time at N = 6400 against a random numbering, more at large N)
    order = np.argsort(pos[:, 0], kind="stable")
    pos = np.ascontiguousarray(pos[order])
    radius = np.ascontiguousarray(radius[order])
    vel = rng.normal(0.0, ap.v0, size=(ap.n, 2))
    m = 4 * radius**2
    vel -= (m[:, None] * vel).sum(0) / m.sum()
    return Packing(lengths=L, position=pos, radius=radius, params=cp.as_dict(), velocity=vel)
