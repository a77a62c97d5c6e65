"""The linearized contact network of a packing: stiffness and mass matrices, floppy modes.

Units (everything in this module): lengths d_max, masses m (mass of a d_max disk),
stiffnesses in units of K_N (so the normal spring of a contact is 1 and the tangential one
K_t/K_N), time t0 = 1/ω* = sqrt(m/K_N), frequencies ω*, energies K_N d_max².

Degrees of freedom: 3 per grain, ordered ``q[3i] = u_x, q[3i+1] = u_y, q[3i+2] = θ`` (u in
d_max, θ in rad). The mass matrix is diagonal, ``M = diag(m_i, m_i, I_i)``.

Contact kinematics (seed Eq. 1, the conventions of dem.contact): contact c = (i, j), n = unit vector
from i to j (minimum image), t = ẑ × n, Δ = u_j − u_i,

    e1 = n·Δ                   (normal relative displacement δ_n)
    e2 = t·Δ                   (tangential translation)
    e3 = −(R_i θ_i + R_j θ_j)  (rolling/rotation part; δ_t = e2 + e3)

with the grain radii R as lever arms, exactly as in seed Eq. (1) (optionally the distances
to the middle of the overlap, see :func:`network_from_packing`). The contact energy is
½ eᵀ Q e with

    Q = [[k_n,        −T/(2ℓ)·g, 0  ],
         [−T/(2ℓ)·g,  k_t − N/ℓ·g, k_t],
         [0,           k_t,     k_t]]

i.e. ½ k_n δ_n² + ½ k_t δ_t², plus, when the geometric (prestress) term is switched on
(g = 1, ``geometric=True``; off by default as in the seed), ½ G Δ·Δ with

    G = −(N/ℓ) t⊗t − (T/(2ℓ)) (n⊗t + t⊗n).

Derivation and sign convention: N > 0 is repulsive (force on j = N n − T t, on i = −N n + T t,
dem.contact). When Δ changes by dΔ the branch direction turns by dφ = t·dΔ/ℓ, so n → n + dφ t,
t → t − dφ n, and a force that keeps its magnitudes N, T but turns with the branch changes
the force on j by N dφ t + T dφ n. Writing df_j = −G dΔ gives G = −(N/ℓ) t⊗t − (T/ℓ) n⊗t.
The central part −(N/ℓ)(I − n⊗n) = −(N/ℓ) t⊗t is the exact second variation of a central
pair potential (destabilizing for N > 0, stabilizing for tensile contacts, N < 0). The
tangential part is not symmetric (a tangential spring force is not the gradient of a
potential of positions alone); we keep its symmetric part and drop the antisymmetric
½(T/ℓ)(t⊗n − n⊗t). Relative to the contact stiffness both are of order |N|/(K_N ℓ) ~ P*/κ
with κ = K_N d_max/F0 = 10⁵.

Floppy modes and rattlers (never regularized silently):

* :func:`backbone` removes, iteratively, every grain with fewer than 2 contacts (0 contacts:
  a rattler, 3 zero modes; 1 contact: a dangling grain, 3 dofs against 2 constraints, ≥ 1
  zero mode; removing it may leave a neighbour with < 2 contacts, so chains are peeled).
  The removed grains form trees hanging on the backbone (or isolated pieces); each removed
  grain adds 3 dofs and each removed contact 2 independent constraints, so the full
  stiffness matrix has ``2 + 3 n_removed − 2 n_removed_contacts`` zero modes if the backbone
  is rigid (2 = the rigid translations of the periodic cell).
* On the backbone the null space is measured numerically (:func:`null_space`: dense
  eigen-decomposition for small systems, shift-invert Lanczos otherwise). Anything beyond the
  2 translations is reported as ``n_floppy_backbone`` (a mechanism the local counting
  missed, e.g. a chain of 2-contact grains) and handled explicitly by the static solver
  (Lagrange multipliers on the null vectors, :class:`StaticSolver`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from powderwaves.errors import InputError
from dem.contact import normal_force as contact_normal_force
from dem.io import GrainsInCell, Packing
from dem.neighbors import nearest_image
from dem.params import KN_DEFAULT, ContactParams

ZERO_TOL = 1e-9  # eigenvalue counted as zero if |λ| < ZERO_TOL · λ_max (generalized, M-weighted)


@dataclass
class Network(GrainsInCell):
    """A fixed contact network with everything needed for the linear problem (units above)."""

    lengths: np.ndarray  # (2,) periodic cell [d_max]
    position: np.ndarray  # (N, 2) [d_max]
    radius: np.ndarray  # (N,) [d_max]
    mass: np.ndarray  # (N,) [m]
    inertia: np.ndarray  # (N,) [m d_max²]
    ci: np.ndarray  # (Nc,) int64
    cj: np.ndarray  # (Nc,) int64
    normal: np.ndarray  # (Nc, 2) unit vector from i to j
    branch: np.ndarray  # (Nc, 2) r_j − r_i, minimum image [d_max]
    normal_force: np.ndarray  # (Nc,) N [F0], > 0 repulsive
    tangential_force: np.ndarray  # (Nc,) T [F0]
    Kn: float  # [F0/d_max]
    Kt: float  # [F0/d_max]
    F0: float = 1.0
    info: dict = field(default_factory=dict)
    lever_i: np.ndarray | None = None  # (Nc,) lever arm of grain i [d_max] (default R_i)
    lever_j: np.ndarray | None = None  # (Nc,) lever arm of grain j [d_max] (default R_j)
    tilt: float = 0.0  # xy of the periodic cell [d_max] (dem.neighbors): a_2 = (xy, L_y)

    def __post_init__(self):
        if self.lever_i is None:
            self.lever_i = self.radius[self.ci].copy()
        if self.lever_j is None:
            self.lever_j = self.radius[self.cj].copy()

    @property
    def kt(self) -> float:
        """Tangential stiffness in units of K_N."""
        return self.Kt / self.Kn

    @property
    def tangent(self) -> np.ndarray:
        """t = ẑ × n, (Nc, 2)."""
        return np.stack([-self.normal[:, 1], self.normal[:, 0]], axis=1)

    @property
    def ell(self) -> np.ndarray:
        """Branch lengths ℓ = |r_j − r_i| [d_max]."""
        return np.hypot(self.branch[:, 0], self.branch[:, 1])

    def mass_diag(self) -> np.ndarray:
        """Diagonal of M over the 3N dofs: (m_i, m_i, I_i) [m, m, m d_max²]."""
        return np.stack([self.mass, self.mass, self.inertia], axis=1).reshape(-1)

    def subset(self, keep: np.ndarray) -> "Network":
        """The network restricted to grains ``keep`` (bool mask); contacts with both ends kept."""
        keep = np.asarray(keep, bool)
        new = -np.ones(self.n, np.int64)
        new[keep] = np.arange(int(keep.sum()))
        cm = keep[self.ci] & keep[self.cj]
        return Network(
            lengths=self.lengths.copy(), position=self.position[keep], radius=self.radius[keep],
            mass=self.mass[keep], inertia=self.inertia[keep], ci=new[self.ci[cm]], cj=new[self.cj[cm]],
            normal=self.normal[cm], branch=self.branch[cm], normal_force=self.normal_force[cm],
            tangential_force=self.tangential_force[cm], Kn=self.Kn, Kt=self.Kt, F0=self.F0,
            info=dict(self.info), lever_i=self.lever_i[cm], lever_j=self.lever_j[cm], tilt=self.tilt,
        )


def network_from_packing(pk, cut_x_seam: bool = False, lever: str = "radius") -> Network:
    """The contact network of a :class:`dem.io.Packing`.

    ``lever``: the lever arms in e3 = −(l_i θ_i + l_j θ_j). "radius" (default): l = R, seed
    Eq. (1). "contact": l_i = R_i − h/2, l_j = R_j − h/2 (h = R_i + R_j − ℓ), the distances
    from the centres to the middle of the overlap, so that l_i + l_j = ℓ and a rigid rotation
    of any cluster costs exactly no energy. The two differ by h/2 ~ F0/K_N = 1e-5 d_max in
    the packings of the seed; they differ visibly only in test systems with large overlaps.

    ``cut_x_seam``: drop the contacts that cross the periodic boundary at x = 0 ≡ L_x (for the
    wall-driven waves, where x-periodicity is replaced by walls). InputError if the packing
    has no contacts.
    """
    if pk.n_contacts == 0:
        raise InputError("packing has no contacts: the linearized network is empty")
    cp = ContactParams.from_dict(pk.params, "packing")  # refuses a missing Kn; Kt defaults to Kn
    Kn, Kt = cp.Kn, cp.Kt
    L = np.asarray(pk.lengths, float)
    pos = np.asarray(pk.position, float)
    ci = np.asarray(pk.ci, np.int64)
    cj = np.asarray(pk.cj, np.int64)
    if ci.min() < 0 or cj.max() >= pk.n or ci.max() >= pk.n or cj.min() < 0:
        raise InputError("packing contact indices out of range")
    tilt = float(getattr(pk, "tilt", 0.0))
    br, sx, _ = nearest_image(pos[cj] - pos[ci], L, tilt)
    ell = np.hypot(br[:, 0], br[:, 1])
    if np.any(ell <= 0):
        raise InputError("packing has a contact between coincident grains")
    nrm = br / ell[:, None]
    stored = np.asarray(pk.normal, float).reshape(-1, 2)
    if stored.shape == nrm.shape and np.any(np.sum(stored * nrm, axis=1) < 0.99):
        raise InputError("packing contact normals disagree with the grain positions")
    if lever not in ("radius", "contact"):
        raise InputError(f"unknown lever arm convention {lever!r} (radius or contact)")
    R = np.asarray(pk.radius, float)
    if lever == "radius":
        li, lj = R[ci], R[cj]
    else:
        h = R[ci] + R[cj] - ell
        li, lj = R[ci] - 0.5 * h, R[cj] - 0.5 * h
    keep = np.ones(len(ci), bool)
    if cut_x_seam:
        keep = sx == 0
    net = Network(
        lengths=L.copy(), position=pos.copy(), radius=np.asarray(pk.radius, float).copy(),
        mass=np.asarray(pk.mass, float).copy(), inertia=np.asarray(pk.inertia, float).copy(),
        ci=ci[keep], cj=cj[keep], normal=nrm[keep], branch=br[keep],
        normal_force=np.asarray(pk.normal_force, float)[keep],
        tangential_force=np.asarray(pk.tangential_force, float)[keep],
        Kn=Kn, Kt=Kt, F0=cp.F0,
        info={"n_cut_seam": int((~keep).sum()), "lever": lever},
        lever_i=li[keep], lever_j=lj[keep], tilt=tilt,
    )
    return net


# --------------------------------------------------------------------------- operators

def deformation_operator(net: Network) -> sp.csr_matrix:
    """B (3 Nc × 3N): e = B q, rows [3c, 3c+1, 3c+2] = (e1, e2, e3) of contact c (see module doc)."""
    nc, n = net.n_contacts, net.n
    nn, tt = net.normal, net.tangent
    i3, j3 = 3 * net.ci, 3 * net.cj
    c = np.arange(nc)
    rows = np.concatenate([
        np.repeat(3 * c, 4), np.repeat(3 * c + 1, 4), np.repeat(3 * c + 2, 2),
    ])
    cols_n = np.stack([i3, i3 + 1, j3, j3 + 1], axis=1).reshape(-1)
    vals_n = np.stack([-nn[:, 0], -nn[:, 1], nn[:, 0], nn[:, 1]], axis=1).reshape(-1)
    vals_t = np.stack([-tt[:, 0], -tt[:, 1], tt[:, 0], tt[:, 1]], axis=1).reshape(-1)
    cols_r = np.stack([i3 + 2, j3 + 2], axis=1).reshape(-1)
    vals_r = np.stack([-net.lever_i, -net.lever_j], axis=1).reshape(-1)
    cols = np.concatenate([cols_n, cols_n, cols_r])
    vals = np.concatenate([vals_n, vals_t, vals_r])
    return sp.csr_matrix((vals, (rows, cols)), shape=(3 * nc, 3 * n))


def contact_matrices(net: Network, geometric: bool = False) -> np.ndarray:
    """Q per contact, (Nc, 3, 3), in units of K_N (see module doc)."""
    nc = net.n_contacts
    kt = net.kt
    Q = np.zeros((nc, 3, 3))
    Q[:, 0, 0] = 1.0
    Q[:, 1, 1] = kt
    Q[:, 1, 2] = Q[:, 2, 1] = kt
    Q[:, 2, 2] = kt
    if geometric:
        ell = net.ell
        gN = net.normal_force / (net.Kn * ell)  # N/(K_N ℓ), dimensionless
        gT = net.tangential_force / (net.Kn * ell)
        Q[:, 1, 1] -= gN
        Q[:, 0, 1] -= 0.5 * gT
        Q[:, 1, 0] -= 0.5 * gT
    return Q


def block_diag_Q(Q: np.ndarray) -> sp.csr_matrix:
    nc = len(Q)
    base = 3 * np.arange(nc)
    r = (base[:, None, None] + np.arange(3)[None, :, None]) * np.ones((1, 1, 3), np.int64)
    c = (base[:, None, None] + np.arange(3)[None, None, :]) * np.ones((1, 3, 1), np.int64)
    return sp.csr_matrix((Q.reshape(-1), (r.reshape(-1), c.reshape(-1))), shape=(3 * nc, 3 * nc))


def stiffness(net: Network, geometric: bool = False) -> sp.csr_matrix:
    """The stiffness matrix K = Bᵀ Q B (3N × 3N, CSR, sorted int32 indices) [K_N, K_N d_max, K_N d_max²]."""
    B = deformation_operator(net)
    K = (B.T @ block_diag_Q(contact_matrices(net, geometric)) @ B).tocsr()
    K = 0.5 * (K + K.T)  # exact symmetry (the product is symmetric up to round-off)
    K = K.tocsr()
    K.sum_duplicates()
    K.sort_indices()
    if K.nnz < 2**31 - 1:
        K.indices = K.indices.astype(np.int32)
        K.indptr = K.indptr.astype(np.int32)
    return K


def strain_operator(net: Network) -> np.ndarray:
    """G (3 Nc × 4): e^E = G vec(E) for a macroscopic displacement gradient E (u_a = E_ab x_b),
    vec(E) = (E_xx, E_xy, E_yx, E_yy). e1 = n·E·b, e2 = t·E·b, e3 = 0 (b = branch vector)."""
    nc = net.n_contacts
    b, nn, tt = net.branch, net.normal, net.tangent
    G = np.zeros((3 * nc, 4))
    for a in range(2):
        for c in range(2):
            G[0::3, 2 * a + c] = nn[:, a] * b[:, c]
            G[1::3, 2 * a + c] = tt[:, a] * b[:, c]
    return G


def contact_energy(net: Network, q: np.ndarray, B=None, Q=None) -> np.ndarray:
    """Elastic energy ½ eᵀ Q e of each contact for displacements q (3N,) [K_N d_max²]."""
    if B is None:
        B = deformation_operator(net)
    if Q is None:
        Q = contact_matrices(net)
    e = (B @ q).reshape(-1, 3)
    return 0.5 * np.einsum("ca,cab,cb->c", e, Q, e)


# --------------------------------------------------------------------------- floppy modes

def backbone(n: int, ci: np.ndarray, cj: np.ndarray) -> tuple[np.ndarray, dict]:
    """Iteratively remove grains with < 2 contacts. Returns (keep mask, info).

    info: n_rattlers (grains with no contact at all in the input), n_removed (all removed
    grains, rattlers included), n_removed_contacts, expected_zero_modes (of the full K,
    ``2 + 3 n_removed − 2 n_removed_contacts`` assuming the backbone is rigid apart from the
    two periodic translations), rounds (peeling iterations).
    """
    ci = np.asarray(ci, np.int64)
    cj = np.asarray(cj, np.int64)
    from .measure import peel

    deg0 = np.bincount(ci, minlength=n) + np.bincount(cj, minlength=n)
    keep, active, rounds = peel(n, ci, cj)
    n_removed = int((~keep).sum())
    n_removed_contacts = int((~active).sum())
    info = {
        "n_rattlers": int((deg0 == 0).sum()),
        "n_removed": n_removed,
        "n_removed_contacts": n_removed_contacts,
        "n_backbone": int(keep.sum()),
        "rounds": rounds,
        "expected_zero_modes": (2 if keep.any() else 0) + 3 * n_removed - 2 * n_removed_contacts,
    }
    return keep, info


def null_space(K: sp.spmatrix, mdiag: np.ndarray, k: int = 24, tol: float = ZERO_TOL,
               dense_max: int = 900) -> tuple[np.ndarray, np.ndarray, float]:
    """Zero modes of the generalized problem K φ = λ M φ (M = diag(mdiag)).

    Returns (eigenvalues of the zero modes, their M-orthonormal vectors (ndof × n0), λ_max).
    Small systems: dense eigh of M^{-1/2} K M^{-1/2}. Larger ones: λ_max by Lanczos, the
    smallest by shift-invert Lanczos at σ = −1e-6 λ_max·(scale), doubling k until a nonzero
    eigenvalue is found (so the count is complete).
    """
    import scipy.linalg as sla
    import scipy.sparse.linalg as spl

    ndof = K.shape[0]
    s = 1.0 / np.sqrt(mdiag)
    A = sp.diags(s) @ K @ sp.diags(s)
    if ndof <= dense_max:
        w, V = sla.eigh(A.toarray())
        lmax = float(w[-1])
        z = np.abs(w) < tol * lmax
        return w[z], (V[:, z] * s[:, None]), lmax
    lmax = float(spl.eigsh(A, k=1, which="LA", return_eigenvectors=False, tol=1e-6)[0])
    sigma = -1e-7 * lmax
    lu = spl.splu((A - sigma * sp.identity(ndof)).tocsc())
    op = spl.LinearOperator((ndof, ndof), matvec=lu.solve, dtype=float)
    kk = k
    while True:
        kk = min(kk, ndof - 2)
        w, V = spl.eigsh(A, k=kk, sigma=sigma, which="LM", OPinv=op, tol=1e-10)
        order = np.argsort(w)
        w, V = w[order], V[:, order]
        z = np.abs(w) < tol * lmax
        if (~z).any() or kk >= ndof - 2:
            break
        kk *= 2
    return w[z], (V[:, z] * s[:, None]), lmax


def translations(n: int, mdiag: np.ndarray) -> np.ndarray:
    """The two rigid translations (3n × 2), M-orthonormal."""
    T = np.zeros((3 * n, 2))
    T[0::3, 0] = 1.0
    T[1::3, 1] = 1.0
    for a in range(2):
        T[:, a] /= np.sqrt(T[:, a] @ (mdiag * T[:, a]))
    return T


@dataclass
class FloppyReport:
    keep: np.ndarray  # backbone mask (N,)
    info: dict  # from backbone()
    n_zero_backbone: int  # measured zero modes of the backbone K
    n_floppy_backbone: int  # beyond the 2 translations
    lambda_max: float  # largest generalized eigenvalue of the backbone [ω*²]
    null_vectors: np.ndarray  # backbone null space (3 N_bb × n0), M-orthonormal

    def as_dict(self) -> dict:
        d = dict(self.info)
        d.update(n_zero_backbone=self.n_zero_backbone, n_floppy_backbone=self.n_floppy_backbone,
                 lambda_max_backbone=self.lambda_max)
        return d


def analyse_floppy(net: Network, geometric: bool = False) -> tuple[FloppyReport, Network, sp.csr_matrix]:
    """Backbone by peeling, then the measured null space of the backbone stiffness.

    Returns (report, backbone network, backbone K)."""
    keep, info = backbone(net.n, net.ci, net.cj)
    if not keep.any():
        raise InputError("the contact network has no rigid backbone (every grain has < 2 contacts)")
    bb = net.subset(keep)
    K = stiffness(bb, geometric)
    md = bb.mass_diag()
    w, V, lmax = null_space(K, md)
    # make the translations exact members of the basis: project them out and re-orthonormalize
    T = translations(bb.n, md)
    if V.shape[1]:
        R = V - T @ (T.T @ (md[:, None] * V))
        # M-orthonormalize the remainder, drop what was translation
        Gm = R.T @ (md[:, None] * R)
        ev, U = np.linalg.eigh(Gm)
        good = ev > 0.5
        R = R @ (U[:, good] / np.sqrt(ev[good]))
        null = np.concatenate([T, R], axis=1)
    else:
        null = T
    n0 = len(w)
    rep = FloppyReport(keep=keep, info=info, n_zero_backbone=n0, n_floppy_backbone=max(n0 - 2, 0),
                       lambda_max=lmax, null_vectors=null)
    return rep, bb, K


class StaticSolver:
    """Solve K x = f on a network with a known null space Φ (M-orthonormal columns, n × k).

    The null space is removed by pinning k dofs chosen by a column-pivoted QR of Φᵀ (so that
    the k × k block Φ_p is well conditioned): the reduced matrix K_uu over the other dofs is
    nonsingular and sparse, and for a load f orthogonal to the null space the solution with
    x_p = 0 also satisfies the pinned rows exactly (the residual r is zero off p and Φᵀ r =
    Φ_pᵀ r_p = 0). The load is first projected, f ← f − MΦ Φᵀ f; the removed part, relative
    to |f|, is returned as ``unbalanced`` (zero for strain loading, which never works on a
    mechanism; nonzero when a body moment acts on a mechanism that has rotations). The
    solution is finally made M-orthogonal to the null space, x ← x − Φ Φᵀ M x.
    """

    def __init__(self, K: sp.spmatrix, mdiag: np.ndarray, null: np.ndarray):
        import scipy.linalg as sla
        import scipy.sparse.linalg as spl

        self.n = K.shape[0]
        self.k = null.shape[1]
        self.null = null
        self.md = mdiag
        if self.k:
            _, _, piv = sla.qr(null.T, mode="economic", pivoting=True)
            self.pinned = np.sort(piv[: self.k])
        else:
            self.pinned = np.zeros(0, np.int64)
        free = np.ones(self.n, bool)
        free[self.pinned] = False
        self.free = np.nonzero(free)[0]
        K = sp.csr_matrix(K)
        self.lu = spl.splu(K[self.free][:, self.free].tocsc())

    def solve(self, f: np.ndarray) -> tuple[np.ndarray, float]:
        f = np.asarray(f, float)
        one = f.ndim == 1
        F = f.reshape(self.n, -1)
        Phi, md = self.null, self.md
        Fp = F - (md[:, None] * Phi) @ (Phi.T @ F)
        unb = float(np.linalg.norm(F - Fp) / max(np.linalg.norm(F), 1e-300))
        X = np.zeros_like(F)
        X[self.free] = self.lu.solve(np.ascontiguousarray(Fp[self.free]))
        X -= Phi @ (Phi.T @ (md[:, None] * X))
        return (X[:, 0] if one else X), unb


# --------------------------------------------------------------------------- test systems

def contacts_geometric(position, radius, lengths, gap: float = 0.0):
    """All pairs i < j with |r_j − r_i| < R_i + R_j + gap (minimum image), as arrays (ci, cj)."""
    from scipy.spatial import cKDTree

    L = np.asarray(lengths, float)
    pos = np.mod(np.asarray(position, float), L)
    tree = cKDTree(pos, boxsize=L)
    pairs = tree.query_pairs(2.0 * float(np.max(radius)) + gap, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    d = pos[j] - pos[i]
    d -= np.round(d / L) * L
    r = np.hypot(d[:, 0], d[:, 1])
    ok = r < radius[i] + radius[j] + gap
    i, j = i[ok], j[ok]
    o = np.lexsort((j, i))
    return np.minimum(i, j)[o], np.maximum(i, j)[o]


def packing_from_contacts(position, radius, lengths, ci, cj, Kn=KN_DEFAULT, Kt=None, F0=1.0, mu=0.3, **kw):
    """A :class:`dem.io.Packing` with the given geometric contacts; N from the contact law
    (dem.contact.normal_force, D0 = 0), T = 0. ``Kt`` None: K_t = K_n."""
    Kt = Kn if Kt is None else Kt
    L = np.asarray(lengths, float)
    pos = np.mod(np.asarray(position, float), L)
    d = pos[cj] - pos[ci]
    d -= np.round(d / L) * L
    r = np.hypot(d[:, 0], d[:, 1])
    h = radius[ci] + radius[cj] - r
    return Packing(lengths=L, position=pos, radius=np.asarray(radius, float),
                   params={"Kn": Kn, "Kt": Kt, "mu": mu, "F0": F0, "D0": 0.0},
                   ci=np.asarray(ci, np.int64), cj=np.asarray(cj, np.int64), normal=d / r[:, None],
                   overlap=h, normal_force=contact_normal_force(h, Kn, F0, 0.0), tangential_force=np.zeros(len(ci)),
                   tangential_spring=np.zeros(len(ci)), **kw)


def triangular_lattice(nx: int, ny: int, d: float = 1.0, Kn=KN_DEFAULT, Kt=None, F0=1.0):
    """Perfect cohesive triangular lattice of equal disks (diameter d) at its zero-load spacing
    a = d − F0/K_n (every contact force N = K_n h − F0 = 0), periodic nx × ny (ny even)."""
    if ny % 2:
        raise InputError("triangular lattice needs an even number of rows")
    a = d - F0 / Kn
    j, i = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    x = a * (i + 0.5 * (j % 2))
    y = a * np.sqrt(3) / 2 * j
    pos = np.stack([x.ravel(), y.ravel()], axis=1) + np.array([0.25 * a, 0.25 * a])
    L = np.array([nx * a, ny * a * np.sqrt(3) / 2])
    R = np.full(len(pos), d / 2)
    ci, cj = contacts_geometric(pos, R, L, gap=0.5 * F0 / Kn)
    return packing_from_contacts(pos, R, L, ci, cj, Kn=Kn, Kt=Kt, F0=F0)


def disordered_test_packing(nx: int, ny: int, rng: np.random.Generator, jitter: float = 0.06,
                            spacing: float = 0.86, Kn=KN_DEFAULT, Kt=None, F0=1.0):
    """A small disordered test network: a triangular arrangement of polydisperse disks
    (d uniform in [0.5·?, 1]: radii uniform in [0.4, 0.5]) with jittered centres and the
    geometric contacts (overlapping pairs). Not an equilibrium state (its forces do not
    balance); meant for structural tests of the linear operators. Coordination ≈ 4."""
    if ny % 2:
        raise InputError("needs an even number of rows")
    a = spacing
    j, i = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    x = a * (i + 0.5 * (j % 2))
    y = a * np.sqrt(3) / 2 * j
    pos = np.stack([x.ravel(), y.ravel()], axis=1)
    pos = pos + rng.uniform(-jitter, jitter, pos.shape)
    L = np.array([nx * a, ny * a * np.sqrt(3) / 2])
    R = rng.uniform(0.4, 0.5, len(pos))
    ci, cj = contacts_geometric(pos, R, L)
    return packing_from_contacts(pos, R, L, ci, cj, Kn=Kn, Kt=Kt, F0=F0)
