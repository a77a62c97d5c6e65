"""scikit-fem, 1D: plane waves along x of the reduced Cosserat medium.

Weak form
---------
Unknowns u_x(x), u_y(x) [d_max] and θ(x) [rad] on an interval; with e = u_x', g = u_y',
h = θ' and q = (e, g, θ, h) the energy density is W = ½ qᵀ D q (see
:mod:`cosserat.dispersion`) with the symmetric 4×4 matrix::

            e        g          θ        h
    D = [[ C11,    −β/2,       β,       0 ],
         [ −β/2,   μ + α,     −2α,      0 ],
         [ β,      −2α,        4α,      0 ],
         [ 0,       0,         0,       γ ]]

The stiffness is a(w, w̃) = ∫ q(w)ᵀ D q(w̃) dx and the mass m(w, w̃) = ∫ ρ(u·ũ) + J θθ̃ dx.
They are assembled block by block (``BilinearForm`` per pair of fields, joined with
``scipy.sparse.bmat``, as in scikit-fem's mixed examples ex18/ex37); dofs are ordered
[u_x | u_y | θ].

Choice of the θ element
-----------------------
In the reduced medium (γ = 0) θ carries no derivative: the θ equation is local,
J θ̈ = −4α(θ − ½u_y') − β u_x', so θ ∈ L² and needs no inter-element continuity. With
u in continuous P_p, u_y' lies in discontinuous P_{p−1}; taking **θ in discontinuous
P_{p−1}** (P0 for P1, DG-P1 for P2; the default "dg") makes the discrete rotation space
contain ½ u_y' exactly, so that

* the constraint ψ = θ − ½u_y' = 0 is representable: as α/μ → ∞ (or ω ≪ ω0, where
  the exact solution has ψ → 0) the discrete problem does not lock, exactly as the
  Timoshenko-beam pair (w ∈ P_p, rotation ∈ dP_{p−1}) — the inf-sup condition of the
  mixed (u, θ) problem with multiplier 4αψ holds with a constant independent of h;
* the error is balanced: θ's L² error O(h^p) matches u's H¹ error O(h^p), so the
  eigenvalues converge as O(h^{2p}) (rates 2 and 4), as measured in the tests;
* the θ mass is element-diagonal (exactly diagonal for P0), cheap for explicit steps.

Same-order continuous Lagrange θ ("cg") converges at the same asymptotic rate for a
fixed α, but ½u_y' ∉ CG-P_p: for P1 the only ψ = 0 fields are linear, the P1/P1 pair
locks as α/μ grows (shown in tests/test_cosserat_fem1d.py). With a couple stress
(γ > 0) θ ∈ H¹ and must be continuous: "cg" is then required (chosen automatically).

Bloch dispersion
----------------
On a uniform mesh of element size h the discrete plane waves are Bloch waves of one
cell [0, h]: the dofs at x = h equal e^{ikh} × those at x = 0. With the complex
constraint matrix T (full = T·reduced) the cell gives the Hermitian pencil
(Tᴴ K T, Tᴴ M T), whose lowest three eigenvalues are the FE branches (P2 adds FE
"optical" branches at ω ~ c/h, above the physical ones on resolved meshes). The
independent check uses a long periodic mesh (``MeshLine1DG.init_tensor(..., periodic=[0])``,
scikit-fem ex42) whose eigenfrequencies are the Bloch ones at k = 2πn/L.

Lumped mass: HRZ (diag(M) scaled to conserve each field's mass); for P1 and P2 in 1D
this equals row-sum lumping (P2: Simpson weights h/6, 2h/3, h/6).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .material import Material


def theta_element(order: int, theta: str):
    """The scikit-fem element for θ: "dg" → discontinuous P_{p−1}, "cg" → Lagrange P_p."""
    import skfem as fe

    if theta == "dg":
        return fe.ElementLineP0() if order == 1 else fe.ElementDG(fe.ElementLineP1())
    if theta == "cg":
        return fe.ElementLineP1() if order == 1 else fe.ElementLineP2()
    raise ValueError(f"theta element must be 'dg' or 'cg', got {theta!r}")


def u_element(order: int):
    import skfem as fe

    if order == 1:
        return fe.ElementLineP1()
    if order == 2:
        return fe.ElementLineP2()
    raise ValueError(f"order must be 1 or 2, got {order!r}")


def resolve_theta(mat: Material, theta: str) -> str:
    """"auto" → "dg" for the reduced medium, "cg" when γ > 0 (θ ∈ H¹)."""
    if theta == "auto":
        return "cg" if mat.gamma > 0 else "dg"
    if theta == "dg" and mat.gamma > 0:
        raise ValueError("a couple stress (gamma > 0) needs a continuous theta element ('cg')")
    return theta


def energy_matrix(mat: Material) -> np.ndarray:
    """D in the variables (u_x', u_y', θ, θ') [K_N; γ in K_N d_max²]."""
    C11, mu, a, b, g = mat.C11, mat.G, mat.alpha, mat.beta, mat.gamma
    return np.array([
        [C11, -b / 2, b, 0.0],
        [-b / 2, mu + a, -2 * a, 0.0],
        [b, -2 * a, 4 * a, 0.0],
        [0.0, 0.0, 0.0, g],
    ])


@dataclass
class Assembled:
    """Assembled 1D (or 2D) system: K, M (csr), dof ranges and bases."""

    K: sp.csr_matrix
    M: sp.csr_matrix
    bu: object  # basis of u_x and u_y (same scalar element)
    bt: object  # basis of θ
    off: dict  # offsets {"ux", "uy", "theta"}
    N: int

    def groups(self):
        nu, nt = self.bu.N, self.bt.N
        return [np.arange(0, nu), np.arange(nu, 2 * nu), np.arange(2 * nu, 2 * nu + nt)]

    theta_dg: bool = True

    def lumped(self) -> sp.csr_matrix:
        """The "lumped" mass of the explicit scheme: HRZ-diagonal for the continuous u
        fields (and a continuous θ); for a discontinuous θ its consistent mass, which is
        element-block-diagonal (diagonal for P0) and exact, so lumping loses nothing
        there (nodal lumping of DG-P1 θ would cost an O(h²) dispersion error)."""
        from .slices import hrz_lump

        d = hrz_lump(self.M, self.groups())
        g = self.groups()
        if not self.theta_dg:
            return sp.diags(d).tocsr()
        nu2 = 2 * self.bu.N
        Mt = self.M[nu2:, nu2:]
        return sp.block_diag([sp.diags(d[:nu2]), Mt], format="csr")

    def lumped_inverse(self) -> sp.csr_matrix:
        """Inverse of :meth:`lumped` (diagonal, plus element blocks for a DG θ)."""
        Ml = self.lumped()
        nu2 = 2 * self.bu.N
        if not self.theta_dg:
            return sp.diags(1.0 / Ml.diagonal()).tocsr()
        return sp.block_diag([sp.diags(1.0 / Ml.diagonal()[:nu2]), block_inverse(Ml[nu2:, nu2:], self.bt)],
                             format="csr")


def block_inverse(Mt: sp.spmatrix, bt) -> sp.csr_matrix:
    """Inverse of an element-block-diagonal (DG) mass matrix, element by element (vectorized)."""
    dofs = bt.element_dofs  # (nloc, nel)
    nloc, nel = dofs.shape
    Md = Mt.tocsr()
    blocks = np.empty((nel, nloc, nloc))
    for i in range(nloc):
        for j in range(nloc):
            blocks[:, i, j] = np.asarray(Md[dofs[i], dofs[j]]).ravel()
    inv = np.linalg.inv(blocks)
    rows = np.repeat(dofs.T[:, :, None], nloc, axis=2)
    cols = np.repeat(dofs.T[:, None, :], nloc, axis=1)
    return sp.csr_matrix((inv.ravel(), (rows.ravel(), cols.ravel())), shape=Mt.shape)


def assemble(mat: Material, mesh, order: int = 1, theta: str = "auto", intorder: int | None = None,
             D: np.ndarray | None = None) -> Assembled:
    """Assemble K and M on a 1D mesh (MeshLine or MeshLine1DG) for (u_x, u_y, θ).
    ``D`` overrides the energy matrix (used to split K by powers of h)."""
    import skfem as fe

    theta = resolve_theta(mat, theta)
    io = intorder if intorder is not None else 2 * order
    bu = fe.Basis(mesh, u_element(order), intorder=io)
    bt = fe.Basis(mesh, theta_element(order, theta), intorder=io)
    D = energy_matrix(mat) if D is None else D

    def dd(c):  # bilinear form c·u'v'
        @fe.BilinearForm
        def f(u, v, w):
            return c * u.grad[0] * v.grad[0]
        return f

    def dv(c):  # c·u'·v (trial derivative, test value)
        @fe.BilinearForm
        def f(u, v, w):
            return c * u.grad[0] * v
        return f

    def vv(c):
        @fe.BilinearForm
        def f(u, v, w):
            return c * u * v
        return f

    Kuu = fe.asm(dd(1.0), bu)
    Kxx = D[0, 0] * Kuu
    Kxy = D[0, 1] * Kuu
    Kyy = D[1, 1] * Kuu
    Bt = fe.asm(dv(1.0), bu, bt)  # rows θ-test, cols u-trial: ∫ u' η
    Kxt = D[0, 2] * Bt.T  # rows u_x test (v'), cols θ trial
    Kyt = D[1, 2] * Bt.T
    Ktt = fe.asm(vv(D[2, 2]), bt)
    if D[3, 3] != 0:
        Ktt = Ktt + fe.asm(dd(D[3, 3]), bt)
    K = sp.bmat([[Kxx, Kxy, Kxt], [Kxy.T, Kyy, Kyt], [Kxt.T, Kyt.T, Ktt]], format="csr")
    Mu = fe.asm(vv(mat.rho), bu)
    Mt = fe.asm(vv(mat.J), bt)
    M = sp.block_diag([Mu, Mu, Mt], format="csr")
    off = {"ux": 0, "uy": bu.N, "theta": 2 * bu.N}
    return Assembled(K=K, M=M, bu=bu, bt=bt, off=off, N=2 * bu.N + bt.N, theta_dg=(theta == "dg"))


# ---------------------------------------------------------------------------------------
# Bloch dispersion
# ---------------------------------------------------------------------------------------
def _cell_scaled(mat: Material, order: int, theta: str):
    """Cell matrices split by their power of h: K(h) = K₋₁/h + K₀ + K₁ h, M(h) = M₁ h
    (derivative–derivative, derivative–value, value–value terms), assembled once on [0, 1]."""
    D = energy_matrix(mat)
    dmask = np.zeros((4, 4), bool)
    dmask[np.ix_([0, 1, 3], [0, 1, 3])] = True
    vmask = np.zeros((4, 4), bool)
    vmask[2, 2] = True
    gmask = ~(dmask | vmask)
    A, a, pairs = _cell(mat, 1.0, order, theta)
    import skfem as fe

    mesh = fe.MeshLine(np.array([0.0, 1.0]))
    parts = [assemble(mat, mesh, order, theta, D=np.where(m, D, 0.0)).K.toarray() for m in (dmask, gmask, vmask)]
    return A, pairs, parts


@functools.lru_cache(maxsize=32)
def _bloch_cell(mat: Material, order: int, theta: str, mass: str) -> dict:
    """The unit Bloch cell of :func:`bloch_dispersion` (its matrices split by powers of h, the
    mass, the quadrature-point operators), assembled once per medium and element (read only)."""
    from .slices import qp_operator

    A1, pairs, (Km, K0, Kp) = _cell_scaled(mat, order, theta)
    M1 = A1.lumped().toarray() if mass == "lumped" else A1.M.toarray()
    Q = [qp_operator(A1.bu, A1.off["ux"], A1.N).toarray(), qp_operator(A1.bu, A1.off["uy"], A1.N).toarray(),
         qp_operator(A1.bt, A1.off["theta"], A1.N).toarray()]
    x1 = A1.bu.mapping.F(A1.bu.X)[0].ravel()
    dx1 = A1.bu.dx.ravel()
    return {"A": A1, "pairs": pairs, "K": (Km, K0, Kp), "M": M1, "Q": Q, "x": x1, "dx": dx1}


def _cell(mat: Material, h: float, order: int, theta: str, n_cell: int = 1):
    import skfem as fe

    mesh = fe.MeshLine(np.linspace(0.0, h * n_cell, n_cell + 1))
    A = assemble(mat, mesh, order, theta)
    theta = resolve_theta(mat, theta)
    a = h * n_cell
    left = [A.bu.get_dofs(lambda x: np.isclose(x[0], 0.0)).all()]
    right = [A.bu.get_dofs(lambda x: np.isclose(x[0], a)).all()]
    pairs = []
    for name in ("ux", "uy"):
        pairs += [(A.off[name] + int(r), A.off[name] + int(l)) for l, r in zip(left[0], right[0])]
    if theta == "cg":
        lt = A.bt.get_dofs(lambda x: np.isclose(x[0], 0.0)).all()
        rt = A.bt.get_dofs(lambda x: np.isclose(x[0], a)).all()
        pairs += [(A.off["theta"] + int(r), A.off["theta"] + int(l)) for l, r in zip(lt, rt)]
    return A, a, pairs


def _bloch_T(N: int, pairs, phase: complex) -> np.ndarray:
    slave = {s: m for s, m in pairs}
    keep = [i for i in range(N) if i not in slave]
    col = {d: j for j, d in enumerate(keep)}
    T = np.zeros((N, len(keep)), dtype=complex)
    for d in keep:
        T[d, col[d]] = 1.0
    for s, m in pairs:
        T[s, col[m]] = phase
    return T


def bloch_dispersion(mat: Material, k, order: int = 1, elements_per_wavelength: float | None = 20.0,
                     h: float | None = None, theta: str = "auto", mass: str = "consistent",
                     n_modes: int = 3) -> dict:
    """FE dispersion ω(k) [ω*] of the infinite uniform mesh, from one Bloch cell.

    The element size is ``h`` [d_max] if given (a scalar, or one per k), else λ/``elements_per_wavelength`` with
    λ = 2π/k (so the relative error depends on the resolution, not on k). Returns
    {"k", "L", "T_acoustic", "T_optical", "sorted", "h"}: the lowest ``n_modes`` sorted
    frequencies and the labels as in :func:`cosserat.dispersion.branches` (L = largest
    u_x share of the kinetic energy)."""
    k = np.atleast_1d(np.asarray(k, float))
    out = {"k": k, "L": np.empty_like(k), "T_acoustic": np.empty_like(k), "T_optical": np.empty_like(k),
           "sorted": np.empty((k.size, 3)), "h": np.empty_like(k)}
    cache = {}
    hs = None if h is None else np.broadcast_to(np.asarray(h, float), k.shape)
    for n, kk in enumerate(k):
        hh = float(hs[n]) if hs is not None else 2 * math.pi / (abs(kk) * elements_per_wavelength)
        if not cache:
            cache = _bloch_cell(mat, order, theta, mass)
        A, pairs, Q = cache["A"], cache["pairs"], cache["Q"]
        Km, K0, Kp = cache["K"]
        Kd = Km / hh + K0 + Kp * hh
        Md = cache["M"] * hh
        xq, dxq, a = cache["x"] * hh, cache["dx"] * hh, hh
        T = _bloch_T(A.N, pairs, np.exp(1j * kk * a))
        Kr = T.conj().T @ Kd @ T
        Mr = T.conj().T @ Md @ T
        Kr = 0.5 * (Kr + Kr.conj().T)
        Mr = 0.5 * (Mr + Mr.conj().T)
        w2, V = sla.eigh(Kr, Mr)
        w = np.sqrt(np.maximum(w2, 0.0))
        Vf = T @ V
        # Bloch content: a cell mode is e^{ikx} p(x) with p h-periodic; the share of its
        # (ρ, ρ, J)-weighted norm carried by the mean of p (wavenumber k itself, not
        # k + 2πm/h) is ≈ 1 for the physical branches and small for the FE-only ones
        # (P2: FE optical branches; DG-P1 θ: intra-element rotation modes).
        ph = np.exp(-1j * kk * xq) * dxq
        num = np.zeros(V.shape[1])
        den = np.zeros(V.shape[1])
        kin = np.zeros(V.shape[1])
        for f, dens in zip(Q, (mat.rho, mat.rho, mat.J)):
            vals = f @ Vf  # (nqp, modes)
            num += dens * np.abs(ph @ vals) ** 2 / a
            den += dens * (dxq @ np.abs(vals) ** 2)
            if f is Q[0]:
                kin = dens * (dxq @ np.abs(vals) ** 2)
        content = num / den
        phys = np.sort(np.argsort(-content)[:3])  # three physical modes, ascending ω
        share = kin[phys] / den[phys]
        iL = int(np.argmax(share))
        rest = [i for i in range(3) if i != iL]
        out["L"][n], out["T_acoustic"][n], out["T_optical"][n] = (w[phys[iL]], w[phys[rest[0]]], w[phys[rest[1]]])
        out["sorted"][n] = w[phys]
        out["h"][n] = hh
    return out


def periodic_modes(mat: Material, length: float, n_elements: int, order: int = 1, theta: str = "auto",
                   mass: str = "consistent") -> np.ndarray:
    """All eigenfrequencies [ω*] of a periodic cell [0, L] meshed with ``MeshLine1DG``
    (scikit-fem's periodic mesh). They are the Bloch frequencies at k = 2πn/L."""
    import skfem as fe

    mesh = fe.MeshLine1DG.init_tensor(np.linspace(0.0, length, n_elements + 1), periodic=[0])
    A = assemble(mat, mesh, order, theta)
    Kd = A.K.toarray()
    Md = A.lumped().toarray() if mass == "lumped" else A.M.toarray()
    w2 = sla.eigh(Kd, Md, eigvals_only=True)
    return np.sqrt(np.maximum(w2, 0.0))


# ---------------------------------------------------------------------------------------
# The wall-driven sample [0, L]
# ---------------------------------------------------------------------------------------
class Model1D:
    """The 1D sample [0, L] for the wall-driven experiment.

    Mesh: uniform, ``n_per_slice`` elements per slice of width d_max (slice boundaries
    on element edges). ``height`` [d_max] is the sample height the 1D plane-wave model
    stands for: slice energies are per slice of the whole sample (∫ over y), as in the
    DEM. Dirichlet dofs: u_x, u_y at x = 0 (driven) and x = L (fixed); θ is free (no
    boundary condition exists for θ when γ = 0; with γ > 0 the walls hold θ = 0)."""

    dim = 1

    def __init__(self, mat: Material, length: float, order: int = 1, n_per_slice: int = 8,
                 theta: str = "auto", height: float = 1.0):
        import skfem as fe

        from .slices import SliceRecorder, qp_operator

        self.mat = mat
        self.length = float(length)
        self.order = int(order)
        self.theta = resolve_theta(mat, theta)
        self.n_per_slice = int(n_per_slice)
        self.height = float(height)
        h = 1.0 / self.n_per_slice
        nfull = int(math.floor(self.length / h + 1e-9))
        nodes = np.arange(nfull + 1) * h
        if self.length - nodes[-1] > 1e-9 * max(1.0, self.length):
            nodes = np.append(nodes, self.length)
        self.mesh = fe.MeshLine(nodes)
        self.h = h
        A = assemble(mat, self.mesh, self.order, self.theta)
        self.A = A
        self.K, self.M, self.N = A.K, A.M, A.N
        self.M_lumped = A.lumped()
        self.M_lumped_inv = A.lumped_inverse()
        bu, bt = A.bu, A.bt
        L0 = bu.get_dofs(lambda x: np.isclose(x[0], 0.0)).all()
        L1 = bu.get_dofs(lambda x: np.isclose(x[0], self.length)).all()
        self.drive_dofs = {"P": A.off["ux"] + L0, "S": A.off["uy"] + L0}
        fixed = [A.off["ux"] + L1, A.off["uy"] + L1]
        if self.theta == "cg" and mat.gamma > 0:
            fixed += [A.off["theta"] + bt.get_dofs(lambda x: np.isclose(x[0], 0.0)).all(),
                      A.off["theta"] + bt.get_dofs(lambda x: np.isclose(x[0], self.length)).all()]
        self.fixed_dofs = np.concatenate(fixed)
        # slices
        self.n_slices = int(math.ceil(self.length - 1e-9))
        self.slice_x = np.arange(self.n_slices) + 0.5
        nel, nqp = bu.dx.shape
        xq = bu.mapping.F(bu.X)[0]  # (nel, nqp)
        xc = self.mesh.p[0, self.mesh.t].mean(axis=0)
        es = np.minimum((xc // 1.0).astype(int), self.n_slices - 1)
        dx = (bu.dx * self.height).ravel()
        Qv = {"ux": qp_operator(bu, A.off["ux"], A.N), "uy": qp_operator(bu, A.off["uy"], A.N),
              "theta": qp_operator(bt, A.off["theta"], A.N)}
        strain = [qp_operator(bu, A.off["ux"], A.N, "grad", dcomp=0),
                  qp_operator(bu, A.off["uy"], A.N, "grad", dcomp=0),
                  Qv["theta"],
                  qp_operator(bt, A.off["theta"], A.N, "grad", dcomp=0)]
        self.x_qp = xq.ravel()
        self.recorder_args = dict(x_qp=self.x_qp, dx=dx, elem_slice=np.repeat(es, nqp), n_slices=self.n_slices,
                                  Qvals=Qv, strain_ops=strain, D=energy_matrix(mat), rho=mat.rho, J=mat.J)
        self._SliceRecorder = SliceRecorder
        # out-of-plane thickness enters the matrices too, so that ½uᵀKu is the sample energy
        self.K = self.K * self.height
        self.M = self.M * self.height
        self.M_lumped = self.M_lumped * self.height
        self.M_lumped_inv = self.M_lumped_inv / self.height
        md = self.M_lumped.diagonal().copy()
        if self.order == 1 and A.theta_dg:
            md = self._short_column(md, nodes, xc)
        elif A.theta_dg:
            md[A.off["theta"]:] = np.nan
        self.m_lumped = md

    def _short_column(self, md, nodes, xc):
        """P1 (all masses diagonal: HRZ u, P0 θ): the lumped masses of the last, shorter
        element (when L is not a whole number of elements) raised to the interior's
        Gershgorin frequency (:func:`cosserat.timestep.short_column_mass`); a P0 θ's mass,
        exact as lumped, is recorded with the u masses."""
        from .timestep import short_column_mass

        A = self.A
        x_full = nodes[-1] if nodes[-1] - nodes[-2] >= self.h * (1 - 1e-9) else nodes[-2]
        xu = A.bu.doflocs[0]
        short = np.zeros(self.N, bool)
        nu = A.bu.N
        for f in ("ux", "uy"):
            short[A.off[f]:A.off[f] + nu] = xu >= x_full - 1e-9 * self.h
        short[A.off["theta"]:] = xc > x_full
        groups = [np.arange(A.off[f], A.off[f] + nu) for f in ("ux", "uy")] + [np.arange(A.off["theta"], self.N)]
        md = short_column_mass(self.K, md, short, groups)
        self.M_lumped = sp.diags(md).tocsr()
        self.M_lumped_inv = sp.diags(1.0 / md).tocsr()
        return md

    def recorder(self, lumped: bool):
        return self._SliceRecorder(**self.recorder_args, m_lumped=self.m_lumped if lumped else None)

    def describe(self) -> dict:
        return {"dim": 1, "order": self.order, "theta_element": self.theta, "elements": int(self.mesh.t.shape[1]),
                "h": self.h, "n_per_slice": self.n_per_slice, "dofs": int(self.N), "length": self.length,
                "height": self.height}
