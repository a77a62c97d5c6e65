"""scikit-fem, 2D: the rectangular sample [0, L] × [0, H], walls in x, periodic in y.

Weak form
---------
u ∈ [P_p]² (``ElementVector(ElementTriP1/P2)`` or quadrilateral Q1/Q2), θ discontinuous
P_{p−1} (P0 / DG-P1 on triangles, Q0 on quadrilaterals; the argument of
:mod:`cosserat.fem1d` carries over: curl u of a P_p field lies in dP_{p−1}, so ψ = 0 is
representable and the pair does not lock). With ψ(u, θ) = θ − ½ curl u,
curl u = ∂x u_y − ∂y u_x::

    a((u,θ),(v,η)) = ∫ λ div u div v + 2μ ε(u):ε(v) + 4α ψ(u,θ) ψ(v,η)
                     + β (div u ψ(v,η) + div v ψ(u,θ)) + γ ∇θ·∇η
    m((u,θ),(v,η)) = ∫ ρ u·v + J θη

The moduli may vary in space: they are given on a regular grid (e.g. coarse-grained
from a DEM sample) and interpolated bilinearly to the quadrature points (each grid
point is checked for positive definiteness). Blocks K_uu, K_uθ, K_θθ are assembled with
``BilinearForm`` on the two bases (shared quadrature) and joined with ``bmat``.

Periodicity in y is a multipoint constraint: the dofs on y = H are identified with
those on y = 0 at the same x (full = T·reduced, K_r = TᵀKT, M_r = TᵀMT). Walls: u = drive
at x = 0 (all nodes of the wall move together, like the DEM's rigid wall), u = 0 at x = L.

A y-independent field of a structured mesh is exactly the 1D finite-element field (P1
triangles/quads restricted to y-independent functions span 1D P1, curl u per element
is the 1D u_y'), so a homogeneous 2D run reproduces the 1D one up to round-off and the
CFL-limit difference; tested within 1 %.
"""
from __future__ import annotations

import math
import os

import numpy as np
import scipy.sparse as sp

from powderwaves.errors import InputError

from .material import Material

FIELDS = ("C11", "G", "alpha", "rho", "J")


def load_moduli_grid(path: str, wall_width: float = 0.0) -> dict:
    """Read a moduli grid: HDF5 or NPZ with ``x`` (nx,), ``y`` (ny,) [d_max] and
    ``C11, G, alpha, rho, J`` (and optionally ``beta, gamma``) of shape (nx, ny), in the
    units of :mod:`cosserat.material`; or an anisotropic grid (:mod:`cosserat.field`). Every
    grid point is validated. A packing's grid (``dem moduli --grid``, root attribute
    ``format = "powderwaves-moduli-grid"``) is in the periodic cell's x: it is moved by
    −``wall_width`` so that x = 0 is the driven wall of the sample (as ``dem waves``)."""
    if not os.path.exists(path):
        raise InputError(f"moduli grid not found: {path}")
    try:
        if path.endswith(".npz"):
            with np.load(path) as f:
                d = {k: np.asarray(f[k], float) for k in f.files}
        else:
            from powderwaves.files import open_h5_read

            with open_h5_read(path) as f:
                d = {k: np.asarray(f[k][()], float) for k in f.keys()}
                if f.attrs.get("format") == "powderwaves-moduli-grid":
                    d["x"] = d["x"] - float(wall_width)
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: cannot read moduli grid ({e})")
    from . import field

    need = ("x", "y") + (field.TENSOR + ("alpha", "rho", "J") if field.is_anisotropic(d) else FIELDS)
    for k in need:
        if k not in d:
            raise InputError(f"{path}: moduli grid lacks {k!r}")
    shape = (d["x"].size, d["y"].size)
    for k in FIELDS + field.TENSOR + field.COUPLING + ("beta", "gamma"):
        if k in d and d[k].shape != shape:
            raise InputError(f"{path}: {k} has shape {d[k].shape}, expected (nx, ny) = {shape}")
    validate_grid(d)
    return d


def validate_grid(d: dict) -> None:
    """Positive definiteness at every grid point (same conditions as Material.validate;
    an anisotropic grid: :func:`cosserat.field.validate_grid`)."""
    from . import field

    if field.is_anisotropic(d):
        return field.validate_grid(d)
    C11, G, a, rho, J = (d[k] for k in FIELDS)
    beta = d.get("beta", np.zeros_like(C11))
    bad = ~((rho > 0) & (J > 0) & (G > 0) & (C11 > G) & (a > 0) & (beta**2 < 4 * a * (C11 - G)))
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise InputError(f"moduli grid not positive definite at x={d['x'][i]:.4g}, y={d['y'][j]:.4g} "
                         f"(C11={C11[i, j]:.4g}, G={G[i, j]:.4g}, alpha={a[i, j]:.4g}, rho={rho[i, j]:.4g}, "
                         f"J={J[i, j]:.4g})")


def field_is_anisotropic(grid) -> bool:
    from .field import is_anisotropic

    return is_anisotropic(grid)


def _coefficients(mat: Material, grid: dict | None, xq: np.ndarray, yq: np.ndarray) -> dict:
    """Moduli at quadrature points: constants of ``mat`` or bilinear interpolation of the grid."""
    names = FIELDS + ("beta", "gamma")
    if grid is None:
        return {k: np.full(xq.shape, float(getattr(mat, k))) for k in names}
    from scipy.interpolate import RegularGridInterpolator

    pts = np.stack([xq.ravel(), yq.ravel()], axis=1)
    out = {}
    for k in names:
        if k in grid:
            f = RegularGridInterpolator((grid["x"], grid["y"]), grid[k], bounds_error=False, fill_value=None)
            out[k] = f(pts).reshape(xq.shape)
        else:
            out[k] = np.full(xq.shape, float(getattr(mat, k)))
    return out


def energy_tensor(c: dict) -> np.ndarray:
    """D (7, 7, n) in q = (∂x u_x, ∂y u_y, ∂y u_x, ∂x u_y, θ, ∂x θ, ∂y θ), W = ½ qᵀDq."""
    e = np.eye(7)
    dv = e[0] + e[1]
    s = 0.5 * (e[2] + e[3])
    psi = e[4] - 0.5 * (e[3] - e[2])
    lam = c["C11"] - 2 * c["G"]
    o = np.outer
    D = (lam[None, None] * o(dv, dv)[:, :, None]
         + 2 * c["G"][None, None] * (o(e[0], e[0]) + o(e[1], e[1]) + 2 * o(s, s))[:, :, None]
         + 4 * c["alpha"][None, None] * o(psi, psi)[:, :, None]
         + c["beta"][None, None] * (o(dv, psi) + o(psi, dv))[:, :, None]
         + c["gamma"][None, None] * (o(e[5], e[5]) + o(e[6], e[6]))[:, :, None])
    return D


def _tensor_mesh(length: float, height: float, h: float, ny: int, shape: str, order: int, theta: str):
    """(mesh, u element, θ element): a tensor mesh of the sample with edges every ``h`` along x
    (on the slice boundaries; a last, shorter column up to ``length``) and ``ny`` rows."""
    import skfem as fe

    nfull = int(math.floor(length / h + 1e-9))
    xs = np.arange(nfull + 1) * h
    if length - xs[-1] > 1e-9 * max(1.0, length):
        xs = np.append(xs, length)
    ys = np.linspace(0.0, height, ny + 1)
    if shape == "tri":
        mesh = fe.MeshTri.init_tensor(xs, ys)
        eu = fe.ElementTriP1() if order == 1 else fe.ElementTriP2()
        et = (fe.ElementTriP0() if order == 1 else fe.ElementDG(fe.ElementTriP1())) if theta == "dg" else eu
    elif shape == "quad":
        mesh = fe.MeshQuad.init_tensor(xs, ys)
        eu = fe.ElementQuad1() if order == 1 else fe.ElementQuad2()
        et = (fe.ElementQuad0() if order == 1 else fe.ElementDG(fe.ElementQuad1())) if theta == "dg" else eu
    else:
        raise InputError(f"mesh shape must be tri or quad, got {shape!r}")
    return mesh, eu, et


def _assemble(bu, bt, c: dict, theta: str, k_uu_form=None, names=None):
    """(K, M) of (u, θ) on the full (not yet periodic) dofs, u first: the energy of
    :mod:`cosserat.material` with the coefficients ``c`` at the quadrature points. ``k_uu_form``
    and ``names`` replace the isotropic displacement block and the coefficients it reads (an
    anisotropic field: :func:`cosserat.field.stiffness_form`); the rotational and mass blocks
    are the same."""
    import skfem as fe
    from skfem.helpers import ddot, sym_grad

    from .forms2d import couple_uu, curl, div

    @fe.BilinearForm
    def k_uu(u, v, w):
        lam = w.C11 - 2 * w.G
        return lam * div(u) * div(v) + 2 * w.G * ddot(sym_grad(u), sym_grad(v)) + couple_uu(u, v, w)

    @fe.BilinearForm
    def k_tu(t, v, w):  # θ trial, v test: −2α θ curl v + β θ div v
        return -2 * w.alpha * t * curl(v) + w.beta * t * div(v)

    @fe.BilinearForm
    def k_tt(t, s, w):
        out = 4 * w.alpha * t * s
        if theta == "cg":
            out = out + w.gamma * (t.grad[0] * s.grad[0] + t.grad[1] * s.grad[1])
        return out

    @fe.BilinearForm
    def m_uu(u, v, w):
        return w.rho * (u[0] * v[0] + u[1] * v[1])

    @fe.BilinearForm
    def m_tt(t, s, w):
        return w.J * t * s

    kw = {k: c[k] for k in (names or ("C11", "G", "alpha", "beta", "gamma", "rho", "J"))}
    Kuu = fe.asm(k_uu_form or k_uu, bu, **kw)
    Kut = fe.asm(k_tu, bt, bu, **kw)  # rows u-test, cols θ-trial
    Ktt = fe.asm(k_tt, bt, **kw)
    Kf = sp.bmat([[Kuu, Kut], [Kut.T, Ktt]], format="csr")
    Mf = sp.block_diag([fe.asm(m_uu, bu, **kw), fe.asm(m_tt, bt, **kw)], format="csr")
    return Kf, Mf


def _periodic_y(bu, bt, height: float, theta: str):
    """Periodicity in y: the dofs on y = H identified with those on y = 0 (a discontinuous θ
    shares none). Returns (dof locations, kept full dofs, full → reduced column (−1 for an
    identified dof), {identified dof: its partner}, T) with full = T @ reduced."""
    Nu, Nt = bu.N, bt.N
    Nf = Nu + Nt
    loc = np.hstack([bu.doflocs, bt.doflocs])
    comp = np.empty(Nf, int)
    for ci, idx in enumerate(bu.split_indices()):
        comp[idx] = ci
    comp[Nu:] = 2
    top = np.where(np.isclose(loc[1], height))[0]
    bot = np.where(np.isclose(loc[1], 0.0))[0]
    if theta == "dg":  # discontinuous θ: no shared dofs
        top = top[top < Nu]
        bot = bot[bot < Nu]
    key = {(round(float(loc[0, i]), 9), int(comp[i])): i for i in bot}
    slave = {}
    for i in top:
        kk = (round(float(loc[0, i]), 9), int(comp[i]))
        if kk not in key:
            raise RuntimeError("periodic dof matching failed")  # pragma: no cover
        slave[i] = key[kk]
    keep = np.setdiff1d(np.arange(Nf), np.fromiter(slave.keys(), int, len(slave)))
    col = -np.ones(Nf, int)
    col[keep] = np.arange(keep.size)
    rows = np.concatenate([keep, np.fromiter(slave.keys(), int, len(slave))])
    cols = np.concatenate([col[keep], col[np.fromiter(slave.values(), int, len(slave))]])
    T = sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(Nf, keep.size))
    return loc, keep, col, slave, T


class Model2D:
    """The 2D sample for the wall-driven experiment (see module docstring).

    ``n_per_slice`` elements per d_max along x (edges on the slice boundaries), ``ny``
    elements along y; ``shape`` "tri" (each square cut in two) or "quad"; ``grid`` an
    optional moduli grid (:func:`load_moduli_grid`)."""

    dim = 2

    def __init__(self, mat: Material, length: float, height: float, order: int = 1, n_per_slice: int = 4,
                 ny: int | None = None, grid: dict | None = None, shape: str = "tri", theta: str = "auto"):
        import skfem as fe

        from .fem1d import resolve_theta

        self.mat, self.length, self.height = mat, float(length), float(height)
        self.order, self.n_per_slice, self.shape = int(order), int(n_per_slice), shape
        self.theta = resolve_theta(mat, theta)
        self.grid = grid
        h = 1.0 / self.n_per_slice
        self.ny = int(ny) if ny else max(1, int(math.ceil(self.height / h)))
        mesh, eu, et = _tensor_mesh(self.length, self.height, h, self.ny, shape, order, self.theta)
        self.mesh, self.h = mesh, h
        io = 2 * order + (1 if grid is not None else 0)
        bu = fe.Basis(mesh, fe.ElementVector(eu), intorder=io)
        bt = fe.Basis(mesh, et, intorder=io)
        self.bu, self.bt = bu, bt
        X = bu.mapping.F(bu.X)  # (2, nel, nqp)
        from . import field

        aniso = field.is_anisotropic(grid)  # per-element tensor of a moduli field (cosserat.field)
        c = field.coefficients(mat, grid, mesh, X.shape[2]) if aniso else _coefficients(mat, grid, X[0], X[1])
        self.coef = c
        Kf, Mf = _assemble(bu, bt, c, self.theta, *(field.stiffness_form() if aniso else ()))
        loc, keep, col, slave, T = _periodic_y(bu, bt, self.height, self.theta)
        self.T, self.Nf, self.N = T, bu.N + bt.N, keep.size
        self.K = (T.T @ Kf @ T).tocsr()
        self.M = (T.T @ Mf @ T).tocsr()
        self._lump(Mf, keep)
        if self.order == 1 and self.theta == "dg":
            self._short_column(loc, keep)
        self._walls(loc, col, slave)
        self._slices(X, c)

    def _lump(self, Mf, keep) -> None:
        """The lumped mass of the explicit scheme (HRZ-diagonal u; θ block-diagonal when
        discontinuous) on the reduced dofs, its inverse and its diagonal for the recorder."""
        from .slices import hrz_lump

        bu, bt, T = self.bu, self.bt, self.T
        Nu, Nt = bu.N, bt.N
        Nf = Nu + Nt
        groups = [np.asarray(i) for i in bu.split_indices()] + [np.arange(Nu, Nf)]
        dfull = hrz_lump(Mf, groups)
        if self.theta == "dg":
            from .fem1d import block_inverse

            du = T.T[:, :Nu] @ dfull[:Nu]  # masses of identified nodes add up
            nu_r = int(np.count_nonzero(keep < Nu))
            du = du[:nu_r]
            Mt = Mf[Nu:, Nu:]
            self.M_lumped = sp.block_diag([sp.diags(du), Mt], format="csr")
            self.M_lumped_inv = sp.block_diag([sp.diags(1 / du), block_inverse(Mt, bt)], format="csr")
            md = np.concatenate([du, np.full(Nt, np.nan)])
        else:
            md = T.T @ dfull
            self.M_lumped = sp.diags(md).tocsr()
            self.M_lumped_inv = sp.diags(1 / md).tocsr()
        self.m_lumped = md

    def _short_column(self, loc, keep) -> None:
        """P1/Q1 with a P0/Q0 θ (every lumped mass diagonal): the masses of the last, shorter
        element column (the length is rarely a whole number of elements) raised to the
        interior's Gershgorin frequency, as in 1D (:func:`cosserat.timestep.short_column_mass`);
        the θ masses, exact as lumped, are then recorded with the u masses."""
        from .timestep import short_column_mass

        h, L, Nu = self.h, self.length, self.bu.N
        x_full = math.floor(L / h + 1e-9) * h
        if L - x_full <= 1e-9 * max(1.0, L):
            x_full = L
        comp = np.full(self.Nf, 2)
        for ci, idx in enumerate(self.bu.split_indices()):
            comp[idx] = ci
        x, c = loc[0][keep], comp[keep]
        short = np.where(c < 2, x >= x_full - 1e-9 * h, x > x_full)
        d = self.M_lumped.diagonal().copy()
        d = short_column_mass(self.K, d, short, [np.where(c == k)[0] for k in range(3)])
        self.M_lumped = sp.diags(d).tocsr()
        self.M_lumped_inv = sp.diags(1.0 / d).tocsr()
        self.m_lumped = d

    def _walls(self, loc, col, slave) -> None:
        """The reduced dofs of the driven wall (x = 0: u_x for P, u_y for S) and of the fixed
        wall (x = L; θ too on both walls for a continuous θ with γ > 0)."""
        bu = self.bu
        Nu, Nf = bu.N, self.Nf
        sx, sy = bu.split_indices()
        x0 = np.isclose(loc[0], 0.0)
        x1 = np.isclose(loc[0], self.length)

        def red(idx):
            r = []
            for i in idx:
                r.append(col[slave.get(int(i), int(i))])
            return np.unique(np.array(r, int))

        self.drive_dofs = {"P": red(sx[x0[sx]]), "S": red(sy[x0[sy]])}
        fixed = [red(sx[x1[sx]]), red(sy[x1[sy]])]
        if self.theta == "cg" and self.mat.gamma > 0:
            it = np.arange(Nu, Nf)
            fixed += [red(it[x0[it]]), red(it[x1[it]])]
        self.fixed_dofs = np.unique(np.concatenate(fixed))

    def _slices(self, X, c) -> None:
        """The slices of width d_max from the driven wall and the recorder's operators."""
        from . import field
        from .slices import SliceRecorder, qp_operator

        aniso = field.is_anisotropic(self.grid)
        bu, bt, mesh = self.bu, self.bt, self.mesh
        Nu, Nf = bu.N, self.Nf
        self.n_slices = int(math.ceil(self.length - 1e-9))
        self.slice_x = np.arange(self.n_slices) + 0.5
        nel, nqp = bu.dx.shape
        xc = mesh.p[0, mesh.t].mean(axis=0)
        es = np.minimum((xc // 1.0).astype(int), self.n_slices - 1)
        Qv = {"ux": qp_operator(bu, 0, Nf, "value", comp=0), "uy": qp_operator(bu, 0, Nf, "value", comp=1),
              "theta": qp_operator(bt, Nu, Nf)}
        strain = [qp_operator(bu, 0, Nf, "grad", comp=0, dcomp=0), qp_operator(bu, 0, Nf, "grad", comp=1, dcomp=1),
                  qp_operator(bu, 0, Nf, "grad", comp=0, dcomp=1), qp_operator(bu, 0, Nf, "grad", comp=1, dcomp=0),
                  Qv["theta"], qp_operator(bt, Nu, Nf, "grad", dcomp=0), qp_operator(bt, Nu, Nf, "grad", dcomp=1)]
        self._rec_args = dict(x_qp=X[0].ravel(), dx=bu.dx.ravel(), elem_slice=np.repeat(es, nqp),
                              n_slices=self.n_slices, Qvals=Qv, strain_ops=strain,
                              D=(field.energy_tensor if aniso else energy_tensor)({k: v.ravel() for k, v in c.items()}),
                              rho=c["rho"].ravel(), J=c["J"].ravel(), T=self.T)
        self._SliceRecorder = SliceRecorder

    def recorder(self, lumped: bool):
        return self._SliceRecorder(**self._rec_args, m_lumped=self.m_lumped if lumped else None)

    def describe(self) -> dict:
        return {"dim": 2, "order": self.order, "shape": self.shape, "theta_element": self.theta,
                "elements": int(self.mesh.t.shape[1]), "h": self.h, "n_per_slice": self.n_per_slice,
                "ny": self.ny, "dofs": int(self.N), "length": self.length, "height": self.height,
                "heterogeneous": self.grid is not None, "anisotropic": field_is_anisotropic(self.grid)}

    # ---- XDMF export (meshio) ------------------------------------------------------------
    def xdmf_collector(self, max_frames: int = 100):
        """A callable (t, u_reduced) that keeps every state (decimated on writing)."""
        frames = []

        def collect(t, u):
            full = self.T @ u
            ux = full[self.bu.nodal_dofs[0]]
            uy = full[self.bu.nodal_dofs[1]]
            th = full[self.bu.N:]
            if self.bt.N != self.mesh.t.shape[1]:  # DG-P1 / CG θ: element means
                th = (self.bt.probes_mean(th) if hasattr(self.bt, "probes_mean")
                      else th[self.bt.element_dofs].mean(axis=0))
            frames.append((float(t), np.stack([ux, uy, 0 * ux], axis=1), np.asarray(th)))

        collect.frames = frames
        collect.max_frames = max_frames
        return collect

    def write_xdmf(self, path: str, collector) -> str:
        """Write the collected frames (at most ``max_frames``, evenly spaced) with meshio:
        point data ``u`` [d_max] (vertex values), cell data ``theta`` [rad]."""
        import meshio

        frames = collector.frames
        step = max(1, int(math.ceil(len(frames) / collector.max_frames)))
        cell = "triangle" if self.shape == "tri" else "quad"
        pts = self.mesh.p.T
        cells = [(cell, self.mesh.t.T)]
        # meshio writes a companion .h5 named after the .xdmf: write both into a private
        # temporary folder beside the target, then move them into place (atomic per file)
        import shutil
        import tempfile

        d = os.path.dirname(os.path.abspath(path))
        os.makedirs(d, exist_ok=True)
        tmpd = tempfile.mkdtemp(prefix=".xdmf.", dir=d)
        try:
            tmp = os.path.join(tmpd, os.path.basename(path))
            import contextlib

            # meshio 5 writes the .h5 into the *current* directory: write from inside tmpd
            with contextlib.chdir(tmpd), meshio.xdmf.TimeSeriesWriter(os.path.basename(path)) as w:
                w.write_points_cells(pts, cells)
                for t, u, th in frames[::step]:
                    w.write_data(t, point_data={"u": u}, cell_data={"theta": [th]})
            for f in os.listdir(tmpd):
                if f != os.path.basename(path):
                    os.replace(os.path.join(tmpd, f), os.path.join(d, f))
            os.replace(tmp, path)
        finally:
            shutil.rmtree(tmpd, ignore_errors=True)
        return path
