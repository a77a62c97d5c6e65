"""Cell list + Verlet skin neighbour list equals the brute-force list, tiny periodic boxes included."""
import numpy as np
import pytest

from dem import integrate, neighbors



pytestmark = pytest.mark.usefixtures("one_thread")

def _check(n, L, extra, seed):
    rng = np.random.default_rng(seed)
    L = np.asarray(L, float)
    pos = rng.random((n, 2)) * L
    radius = rng.uniform(0.25, 0.5, n)
    neighbors.wrap_positions(pos, L)
    cell = 2 * radius.max() + extra
    start, nbr, shx, shy = neighbors.build(pos, radius, L, extra, cell)
    got = set()
    for i in range(n):
        row = nbr[start[i]:start[i + 1]]
        assert np.all(np.diff(row) > 0)  # sorted, no duplicates
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            d = pos[j] - pos[i] + np.array([shx[k], shy[k]]) * L
            # the stored image is the minimum image
            assert np.linalg.norm(d) < radius[i] + radius[j] + extra + 1e-12
            got.add((i, int(j)))
    ref = set(neighbors.brute_force_pairs(pos, radius, L, extra))
    assert got == ref
    # stripes of the race-free scatter: every grain in one stripe, rows in increasing order,
    # S a multiple of 3 (or 1), and a listed pair never spans more than adjacent stripes, so
    # stripes of one colour (s mod 3) never write the same grain
    sstart, srows, ns = integrate.stripes(pos, L, cell)
    assert sorted(srows.tolist()) == list(range(n)) and (ns == 1 or ns % 3 == 0)
    stripe = np.empty(n, int)
    for s in range(ns):
        rows = srows[sstart[s]:sstart[s + 1]]
        assert np.all(np.diff(rows) > 0)
        stripe[rows] = s
    if ns >= 3:
        for i in range(n):
            for j in nbr[start[i]:start[i + 1]]:
                assert (stripe[j] - stripe[i]) % ns in (0, 1, ns - 1)
    return len(ref)


@pytest.mark.parametrize("n,L,extra,seed", [
    (400, (30.0, 15.0), 0.1, 0),
    (300, (12.0, 12.0), 0.3, 1),
    (12, (2.3, 2.3), 0.1, 2),  # L < 3 cutoffs: one or two list cells per direction
    (20, (2.5, 6.0), 0.2, 3),
    (30, (3.5, 2.4), 0.0, 4),
])
def test_neighbour_list_equals_brute_force(n, L, extra, seed):
    assert _check(n, L, extra, seed) > 0


def test_history_carried_over_rebuilds():
    rng = np.random.default_rng(5)
    n = 200
    L = np.array([15.0, 15.0])
    pos = rng.random((n, 2)) * L
    radius = rng.uniform(0.25, 0.5, n)
    s0, n0, *_ = neighbors.build(pos, radius, L, 0.2, 1.2)
    act0 = (rng.random(len(n0)) < 0.5).astype(np.int8)
    xi0 = rng.normal(size=len(n0)) * act0
    psi0 = rng.normal(size=len(n0)) * act0
    pos2 = pos + rng.normal(scale=0.02, size=pos.shape)
    neighbors.wrap_positions(pos2, L)
    s1, n1, *_ = neighbors.build(pos2, radius, L, 0.2, 1.2)
    act1 = np.zeros(len(n1), np.int8)
    xi1 = np.zeros(len(n1))
    psi1 = np.zeros(len(n1))
    neighbors.carry_history(s0, n0, act0, xi0, psi0, s1, n1, act1, xi1, psi1)
    old = {(i, int(n0[k])): (act0[k], xi0[k]) for i in range(n) for k in range(s0[i], s0[i + 1])}
    for i in range(n):
        for k in range(s1[i], s1[i + 1]):
            a, x = old.get((i, int(n1[k])), (0, 0.0))
            assert act1[k] == a and xi1[k] == x
