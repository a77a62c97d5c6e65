"""Quadrature-point operators and the slice recorder shared by the 1D and 2D solvers.

The DEM records mass-averaged displacements and rotations and the kinetic and elastic
energy in slices of width d_max parallel to y (slice centres at 0.5, 1.5, … d_max from
the driven wall). Here the same quantities are integrals of finite-element fields over
the elements of each slice (meshes are built with element edges on the slice
boundaries, so every element belongs to one slice):

* slice field:   ⟨f⟩_s = ∫_s ρ f dA / ∫_s ρ dA          (mass average, as in the DEM)
* kinetic:       E_k,s = ∫_s ½(ρ |u̇|² + J θ̇²) dA       (consistent mass), or, for a
  lumped (diagonal) mass, Σ_i ½ m_i v_i² w_is with w_is the share of dof i's mass that
  lies in slice s, so that Σ_s E_k,s = ½ vᵀ M_lumped v exactly;
* elastic:       E_e,s = ∫_s W(∇u, θ, ∇θ) dA, and Σ_s E_e,s = ½ uᵀ K u exactly.

Everything is evaluated through sparse matrices mapping the dof vector to values at
the quadrature points, built once from scikit-fem's local basis evaluations
(``basis.basis[i][0]``, ``basis.element_dofs``, ``basis.dx``), so recording a frame is a
few sparse mat-vecs, with no Python loop over elements.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def qp_operator(basis, offset: int, n_dofs: int, kind: str = "value", comp: int | None = None,
                dcomp: int | None = None) -> sp.csr_matrix:
    """Sparse (n_elem·n_qp, n_dofs) matrix evaluating a field of ``basis`` (its dofs at
    ``offset`` in the global vector) at the quadrature points.

    kind="value" (component ``comp`` for vector elements) or "grad" (derivative along
    ``dcomp`` of component ``comp``)."""
    nel, nqp = basis.dx.shape
    rows = (np.arange(nel)[:, None] * nqp + np.arange(nqp)[None, :]).ravel()
    R, C, D = [], [], []
    for i in range(basis.Nbfun):
        f = basis.basis[i][0]
        if kind == "value":
            fv = np.asarray(f)
            val = fv if comp is None else fv[comp]
        elif kind == "grad":
            g = f.grad if comp is None else f.grad[comp]
            val = g[dcomp]
        else:  # pragma: no cover
            raise ValueError(kind)
        val = np.broadcast_to(val, (nel, nqp))
        R.append(rows)
        C.append(np.repeat(basis.element_dofs[i] + offset, nqp))
        D.append(val.ravel())
    Q = sp.coo_matrix((np.concatenate(D), (np.concatenate(R), np.concatenate(C))),
                      shape=(nel * nqp, n_dofs)).tocsr()
    Q.sum_duplicates()
    return Q


def hrz_lump(M: sp.spmatrix, groups: list[np.ndarray]) -> np.ndarray:
    """Diagonal (HRZ) lumped mass: diag(M) scaled per dof group so that each group keeps
    its total mass 1ᵀM1. For P1 (and 1D P2) this equals the row-sum lumping; unlike the
    row sum it stays positive for 2D P2 (vertex weights would vanish)."""
    d = np.asarray(M.diagonal()).copy()
    for g in groups:
        one = np.zeros(M.shape[0])
        one[g] = 1.0
        tot = float(one @ (M @ one))
        d[g] *= tot / d[g].sum()
    return d


class SliceRecorder:
    """Records slice-averaged fields and slice energies of FE states.

    Parameters
    ----------
    x_qp : (n_qp_total,) x coordinate of each quadrature point [d_max]
    dx : (n_qp_total,) quadrature weight × Jacobian [d_max^dim] (times the model's
        out-of-plane thickness, so that energies are per sample)
    elem_slice : (n_qp_total,) slice index of the element owning each point
    n_slices : number of slices
    Qvals : dict name -> operator for "ux", "uy", "theta" values at the points
    strain_ops : list of operators q_a (n_qp_total × N), the energy W = ½ Σ D_ab q_a q_b
    D : (n_a, n_a) or (n_a, n_a, n_qp_total) energy coefficients
    rho, J : scalars or (n_qp_total,) densities [m/d_max²], [m]
    m_lumped : optional lumped mass diagonal (N,) to record the kinetic energy of a
        lumped-mass scheme; NaN entries mark dofs whose mass stays consistent (a
        discontinuous θ, element-block-diagonal), recorded by quadrature
    T : optional (N_full × N_reduced) constraint matrix: states are reduced vectors
        and full = T @ reduced (periodicity)
    """

    def __init__(self, x_qp, dx, elem_slice, n_slices, Qvals, strain_ops, D, rho, J,
                 m_lumped=None, T=None):
        self.n_slices = int(n_slices)
        n_qp = dx.size
        self.dx = np.asarray(dx, float)
        self.qp_slice = np.asarray(elem_slice, np.int64)
        self.S = sp.csr_matrix((dx, (elem_slice, np.arange(n_qp))), shape=(self.n_slices, n_qp))
        rho_q = np.broadcast_to(np.asarray(rho, float), (n_qp,))
        J_q = np.broadcast_to(np.asarray(J, float), (n_qp,))
        self.T = T
        self.Qv = sp.vstack([Qvals["ux"], Qvals["uy"], Qvals["theta"]]).tocsr()
        if T is not None:
            self.Qv = (self.Qv @ T).tocsr()
        self.n_qp = n_qp
        self.dens = np.concatenate([rho_q, rho_q, J_q])  # kinetic densities of (ux, uy, θ)
        self.mass_s = self.S @ rho_q  # ∫_s ρ
        Qs = sp.vstack(strain_ops).tocsr()
        self.Qs = (Qs @ T).tocsr() if T is not None else Qs
        self.n_a = len(strain_ops)
        D = np.asarray(D, float)
        self.D = D  # (n_a, n_a) constant or (n_a, n_a, n_qp) per point
        self.share = None
        if m_lumped is not None:
            # share of each dof's (lumped) mass in each slice, from diag(M_s) = ∫_s dens φ_i²
            Q2 = self.Qv.multiply(self.Qv)  # (3 n_qp, N) squared values
            S3 = sp.hstack([self.S.multiply(self.dens[i * n_qp:(i + 1) * n_qp][None, :]) for i in range(3)]).tocsr()
            W = (S3 @ Q2).tocsr()  # (n_slices, N)
            col = np.asarray(W.sum(axis=0)).ravel()
            col[col == 0] = 1.0
            self.share = (W @ sp.diags(1.0 / col)).tocsr()
            m = np.asarray(m_lumped, float)
            self.theta_consistent = bool(np.isnan(m).any())
            self.Qt = self.Qv[2 * n_qp:].tocsr()
            self.m_lumped = np.nan_to_num(m, nan=0.0)

    def compiled_ops(self):
        """The recorder as CSR arrays for :func:`cosserat.kernels.explicit_steps` (lumped
        mass only): F (3 n_slices × N) with F u = the slice means (u_x; u_y; θ), and the
        slice-split quadratic forms of the kinetic and elastic energies, each as
        (indptr, indices, data, row_dof, slice_ptr) of a matrix B with one row per
        (slice s, dof i) pair, sorted by slice, such that E_s = ½ Σ_{rows of s} x_i (B x)_row.
        The elastic B is Σ_{points of s} Qsᵀ D dx Qs split by slice, i.e. the stiffness
        of the slice's elements; the kinetic one holds the lumped masses shared between
        slices as in :meth:`kinetic` (plus the consistent θ blocks of a DG θ). Both equal
        :meth:`kinetic` and :meth:`elastic` up to round-off (tested). Made once per recorder
        (read only: a model's runs at several ω and polarizations share them)."""
        if self.share is None:
            raise ValueError("the compiled recorder needs the lumped-mass recorder")
        if getattr(self, "_compiled", None) is not None:
            return self._compiled
        n_qp, N, ns = self.n_qp, self.Qv.shape[1], self.n_slices
        rho_q = self.dens[:n_qp]
        w = (self.S @ sp.diags(rho_q)).tocsr()
        F = sp.vstack([sp.diags(1.0 / self.mass_s) @ w @ self.Qv[i * n_qp:(i + 1) * n_qp] for i in range(3)]).tocsr()
        F.sort_indices()
        # elastic: Dbig (n_a n_qp square) holds D_ab(q) dx_q at (a n_qp + q, b n_qp + q)
        na = self.n_a
        q = np.arange(n_qp)
        R, C, V = [], [], []
        for a in range(na):
            for b in range(na):
                dab = self.D[a, b] if self.D.ndim == 3 else np.full(n_qp, self.D[a, b])
                dab = np.broadcast_to(dab, (n_qp,)) * self.dx
                nz = dab != 0
                R.append(a * n_qp + q[nz])
                C.append(b * n_qp + q[nz])
                V.append(dab[nz])
        Dbig = sp.csr_matrix((np.concatenate(V), (np.concatenate(R), np.concatenate(C))), shape=(na * n_qp,) * 2)
        row_slice = np.tile(self.qp_slice, na)
        Ee = _slice_split([(self.Qs, row_slice, (Dbig @ self.Qs).tocsr())], N, ns)
        parts = []
        m = self.m_lumped
        sh = self.share.tocoo()
        keep = m[sh.col] > 0
        parts.append(("diag", sh.row[keep], sh.col[keep], sh.data[keep] * m[sh.col[keep]]))
        if self.theta_consistent:
            Jdx = self.dens[2 * n_qp:] * self.dx
            parts.append((self.Qt, self.qp_slice, (sp.diags(Jdx) @ self.Qt).tocsr()))
        Ek = _slice_split(parts, N, ns)
        self._compiled = ((F.indptr.astype(np.int64), F.indices.astype(np.int64), F.data), Ek, Ee)
        return self._compiled

    def fields(self, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mass-averaged slice means of u_x, u_y [d_max] and θ [rad]."""
        q = (self.Qv @ u).reshape(3, self.n_qp)
        rho_q = self.dens[: self.n_qp]
        out = [(self.S @ (rho_q * q[i])) / self.mass_s for i in range(3)]
        return out[0], out[1], out[2]

    def kinetic(self, v) -> np.ndarray:
        """Kinetic energy per slice [K_N d_max²]."""
        if self.share is not None:
            ek = self.share @ (0.5 * self.m_lumped * v * v)
            if self.theta_consistent:
                qt = self.Qt @ v
                ek = ek + self.S @ (0.5 * self.dens[2 * self.n_qp:] * qt * qt)
            return ek
        q = (self.Qv @ v).reshape(3, self.n_qp)
        dens = self.dens.reshape(3, self.n_qp)
        return self.S @ (0.5 * np.sum(dens * q * q, axis=0))

    def elastic(self, u) -> np.ndarray:
        """Elastic energy per slice [K_N d_max²]."""
        q = (self.Qs @ u).reshape(self.n_a, self.n_qp)
        if self.D.ndim == 2:
            W = 0.5 * np.sum(q * (self.D @ q), axis=0)
        else:
            W = 0.5 * np.einsum("abq,aq,bq->q", self.D, q, q)
        return self.S @ W


def _slice_split(parts, N: int, n_slices: int):
    """Rows keyed by (slice s, dof i), sorted, of Σ over parts. A part is either
    (Q, slice of each row of Q, C): B[(s, i), :] += Σ_{rows p of Q in slice s} Q[p, i] C[p, :],
    or ("diag", s, i, value): B[(s, i), i] += value."""
    pieces = []
    for part in parts:
        if isinstance(part[0], str):
            _, s, i, val = part
            keys = s.astype(np.int64) * N + i
            pieces.append((keys, sp.coo_matrix((val, (np.arange(keys.size), i)), shape=(keys.size, N)).tocsr()))
        else:
            Q, qsl, Cm = part
            Qc = Q.tocoo()
            keys = qsl[Qc.row].astype(np.int64) * N + Qc.col
            uk, inv = np.unique(keys, return_inverse=True)
            Z = sp.csr_matrix((Qc.data, (inv, Qc.row)), shape=(uk.size, Q.shape[0]))
            pieces.append((uk, (Z @ Cm).tocsr()))
    allk = np.unique(np.concatenate([k for k, _ in pieces]))
    B = None
    for k, Bp in pieces:
        pos = np.searchsorted(allk, k)
        P = sp.csr_matrix((np.ones(k.size), (pos, np.arange(k.size))), shape=(allk.size, k.size))
        term = (P @ Bp).tocsr()
        B = term if B is None else B + term
    B = B.tocsr()
    B.sum_duplicates()
    B.sort_indices()
    row_dof = (allk % N).astype(np.int64)
    row_s = allk // N
    slice_ptr = np.searchsorted(row_s, np.arange(n_slices + 1)).astype(np.int64)
    return (B.indptr.astype(np.int64), B.indices.astype(np.int64), B.data, row_dof, slice_ptr)


class FrameBuffer:
    """Collects recorded frames (time, slice fields, slice energies)."""

    def __init__(self, recorder: SliceRecorder):
        self.rec = recorder
        self.t, self.ux, self.uy, self.th, self.ek, self.ee, self.total = [], [], [], [], [], [], []

    def __call__(self, t, u, v, energy_total=None):
        ux, uy, th = self.rec.fields(u)
        self.t.append(float(t))
        self.ux.append(ux)
        self.uy.append(uy)
        self.th.append(th)
        ek = self.rec.kinetic(v)
        ee = self.rec.elastic(u)
        self.ek.append(ek)
        self.ee.append(ee)
        self.total.append(float(ek.sum() + ee.sum()) if energy_total is None else float(energy_total))

    def arrays(self) -> dict:
        return {
            "time": np.array(self.t),
            "ux": np.array(self.ux),
            "uy": np.array(self.uy),
            "theta": np.array(self.th),
            "kinetic": np.array(self.ek),
            "elastic": np.array(self.ee),
            "total": np.array(self.total),
        }
