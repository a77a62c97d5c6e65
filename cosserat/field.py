"""The heterogeneous, locally anisotropic reduced Cosserat medium of a moduli grid (2D FE).

A moduli grid that carries the stiffness tensor (``Cxxxx, Cyyyy, Cxxyy, Cxyxy`` and optionally
``Cxxxy, Cyyxy``, e.g. ``dem moduli PACK --grid W``, see :mod:`dem.fields`) makes
:class:`cosserat.fem2d.Model2D` use, per element, the energy density

    W = ½ εᵀ C ε + 2α ψ² (+ β tr ε ψ + ½ γ |∇θ|², constants of the material),
    ε = (∂x u_x, ∂y u_y, ∂y u_x + ∂x u_y),  ψ = θ − ½ curl u,

with the 3 × 3 (Voigt) tensor C = [[C_xxxx, C_xxyy, C_xxxy], [C_xxyy, C_yyyy, C_yyxy],
[C_xxxy, C_yyxy, C_xyxy]] [K_N], α [K_N], ρ [m/d_max²] and J [m] taken from the grid
window whose centre is nearest to the element's centroid (piecewise constant: the windows
are the homogenization cells; no interpolation smears a layer). The antisymmetric part of the
displacement gradient is carried by α alone (the grid's tensor is symmetrized: the DEM's
relaxes a rigid rotation by a uniform θ). For an isotropic tensor (C_xxxx = C_yyyy = C11,
C_xxyy = C11 − 2G, C_xyxy = G, no coupling terms) this is the energy of the homogeneous medium
of :mod:`cosserat.fem2d` exactly.

Every element is checked before assembly: C positive definite (smallest eigenvalue > 0),
α > 0, ρ > 0, J > 0, β² < 4α·λ_min(C); the first failing element is named in a one-line error.
"""
from __future__ import annotations

import numpy as np

from powderwaves.errors import InputError

TENSOR = ("Cxxxx", "Cyyyy", "Cxxyy", "Cxyxy")
COUPLING = ("Cxxxy", "Cyyxy")


def is_anisotropic(grid: dict | None) -> bool:
    return grid is not None and all(k in grid for k in TENSOR)


def voigt(c: dict) -> np.ndarray:
    """The Voigt tensor (3, 3, ...) of the components in ``c``."""
    z = np.zeros_like(np.asarray(c["Cxxxx"], float))
    xy1, xy2 = (np.asarray(c.get(k, z), float) for k in COUPLING)
    return np.array([[c["Cxxxx"], c["Cxxyy"], xy1], [c["Cxxyy"], c["Cyyyy"], xy2], [xy1, xy2, c["Cxyxy"]]], float)


def isotropic(C11: float, G: float) -> dict:
    """The components of an isotropic tensor [K_N]."""
    return {"Cxxxx": C11, "Cyyyy": C11, "Cxxyy": C11 - 2 * G, "Cxyxy": G, "Cxxxy": 0.0, "Cyyxy": 0.0}


def rotate(c: dict, angle: float) -> dict:
    """The components of the tensor rotated by ``angle`` [rad] (counter-clockwise):
    C'_abcd = R_ai R_bj R_ck R_dl C_ijkl."""
    V = voigt(c)
    full = np.zeros((2, 2, 2, 2))
    idx = {(0, 0): 0, (1, 1): 1, (0, 1): 2, (1, 0): 2}
    for a in range(2):
        for b in range(2):
            for cc in range(2):
                for d in range(2):
                    full[a, b, cc, d] = V[idx[a, b], idx[cc, d]]
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    r = np.einsum("ai,bj,ck,dl,ijkl->abcd", R, R, R, R, full)
    return {"Cxxxx": r[0, 0, 0, 0], "Cyyyy": r[1, 1, 1, 1], "Cxxyy": r[0, 0, 1, 1], "Cxyxy": r[0, 1, 0, 1],
            "Cxxxy": r[0, 0, 0, 1], "Cyyxy": r[1, 1, 0, 1]}


def check_positive(c: dict, where) -> None:
    """Refuse, in one line, the first entry where the medium is not positive definite.
    ``c``: arrays of one shape; ``where(k)`` describes flat entry k."""
    V = voigt(c).reshape(3, 3, -1)
    lam = np.linalg.eigvalsh(np.moveaxis(V, -1, 0))[:, 0]
    a, rho, J = (np.ravel(np.asarray(c[k], float)) for k in ("alpha", "rho", "J"))
    beta = np.ravel(np.broadcast_to(np.asarray(c.get("beta", 0.0), float), a.shape))
    bad = ~((lam > 0) & (a > 0) & np.isfinite(a) & (rho > 0) & (J > 0) & (beta**2 < 4 * a * lam))
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(f"moduli grid not positive definite at {where(k)}: smallest eigenvalue of C = {lam[k]:.4g}, "
                         f"alpha={a[k]:.4g}, rho={rho[k]:.4g}, J={J[k]:.4g} (C_xxxx={np.ravel(c['Cxxxx'])[k]:.4g}, "
                         f"C_yyyy={np.ravel(c['Cyyyy'])[k]:.4g}, C_xxyy={np.ravel(c['Cxxyy'])[k]:.4g}, "
                         f"C_xyxy={np.ravel(c['Cxyxy'])[k]:.4g})")


def validate_grid(d: dict) -> None:
    """Positive definiteness at every window of an anisotropic grid."""
    ny = d["y"].size

    def where(k):
        return f"x={d['x'][k // ny]:.4g}, y={d['y'][k % ny]:.4g}"

    check_positive(d, where)


def element_values(grid: dict, mesh) -> dict:
    """Per element (nel,): the grid's values at the window nearest to the centroid."""
    xc = mesh.p[0, mesh.t].mean(axis=0)
    yc = mesh.p[1, mesh.t].mean(axis=0)

    def nearest(centres, v):
        centres = np.asarray(centres, float)
        if centres.size == 1:
            return np.zeros(v.shape, int)
        i = np.searchsorted(centres, v)
        i = np.clip(i, 1, centres.size - 1)
        return np.where(np.abs(v - centres[i - 1]) <= np.abs(centres[i] - v), i - 1, i)

    ix, iy = nearest(grid["x"], xc), nearest(grid["y"], yc)
    keys = TENSOR + COUPLING + ("alpha", "rho", "J", "beta", "gamma")
    return {k: np.asarray(grid[k], float)[ix, iy] for k in keys if k in grid}


def coefficients(mat, grid: dict, mesh, nqp: int) -> dict:
    """Coefficients (nel, nqp) at the quadrature points, piecewise constant per element;
    every element checked (module doc). Also ``C11``, ``G`` (the isotropic part)."""
    e = element_values(grid, mesh)
    nel = mesh.t.shape[1]
    out = {}
    for k in TENSOR + COUPLING + ("alpha", "rho", "J", "beta", "gamma"):
        v = e[k] if k in e else np.full(nel, 0.0 if k in COUPLING else float(getattr(mat, k)))
        out[k] = np.repeat(np.asarray(v, float)[:, None], nqp, axis=1)
    xc = mesh.p[0, mesh.t].mean(axis=0)
    yc = mesh.p[1, mesh.t].mean(axis=0)
    check_positive({k: out[k][:, 0] for k in out}, lambda k: f"element {k} (x={xc[k]:.4g}, y={yc[k]:.4g})")
    out["C11"] = 0.5 * (out["Cxxxx"] + out["Cyyyy"])
    out["G"] = (out["Cxxxx"] + out["Cyyyy"] - 2 * out["Cxxyy"] + 4 * out["Cxyxy"]) / 8
    return out


def stiffness_form():
    """(k_uu, coefficient names): the bilinear form of the displacement block with the
    per-element anisotropic tensor (Voigt ε = (u_x,x, u_y,y, γ)) and the coefficients it reads;
    :func:`cosserat.fem2d._assemble` assembles it with the rotational and mass blocks it shares
    with the isotropic medium."""
    import skfem as fe

    from .forms2d import couple_uu

    def strain(u):
        return (u.grad[0][0], u.grad[1][1], u.grad[0][1] + u.grad[1][0])

    @fe.BilinearForm
    def k_uu(u, v, w):
        C = [[w.Cxxxx, w.Cxxyy, w.Cxxxy], [w.Cxxyy, w.Cyyyy, w.Cyyxy], [w.Cxxxy, w.Cyyxy, w.Cxyxy]]
        eu, ev = strain(u), strain(v)
        out = couple_uu(u, v, w)
        for a in range(3):
            for b in range(3):
                out = out + C[a][b] * eu[b] * ev[a]
        return out

    return k_uu, TENSOR + COUPLING + ("alpha", "beta", "gamma", "rho", "J")


def energy_tensor(c: dict) -> np.ndarray:
    """D (7, 7, n) in q = (∂x u_x, ∂y u_y, ∂y u_x, ∂x u_y, θ, ∂x θ, ∂y θ), W = ½ qᵀDq
    (the slice energies of :class:`cosserat.slices.SliceRecorder`)."""
    e = np.eye(7)
    L = np.stack([e[0], e[1], e[2] + e[3]])  # Voigt strain from q
    psi = e[4] - 0.5 * (e[3] - e[2])
    dv = e[0] + e[1]
    V = voigt(c).reshape(3, 3, -1)
    D = np.einsum("ai,abn,bj->ijn", L, V, L)
    o = np.outer
    D = D + (4 * np.ravel(c["alpha"])[None, None] * o(psi, psi)[:, :, None]
             + np.ravel(c["beta"])[None, None] * (o(dv, psi) + o(psi, dv))[:, :, None]
             + np.ravel(c["gamma"])[None, None] * (o(e[5], e[5]) + o(e[6], e[6]))[:, :, None])
    return D


class ThetaSpread:
    """The continuum's incoherent rotation: the spread of θ across the height at the same x.
    Per recorded state and slice s,

        θ_inc,s = √(∫_s ρ (θ − θ̄(x))² dA / ∫_s ρ dA) [rad],

    θ̄(x) the mass-weighted mean of θ over the points with the same x (and the same position in
    the mesh's row, so that for the periodic mesh θ̄ is exact: every row of elements is a
    y-translate of the others). Measured about θ̄(x) rather than the slice mean so that the
    wave's own gradient across the width of a slice does not count: a plane wave in a uniform
    medium has none (tested, round-off), whatever the wavelength. The DEM's ``theta_rms`` is
    the spread over a slice's grains, whose share from the gradient is of order (d/λ)², small
    beside the grain-to-grain spread. A callable ``(t, u)`` for ``run_waves(frames=...)``;
    :meth:`array` is (n_frames, n_slices)."""

    def __init__(self, model):
        rec = model.recorder(lumped=False)
        n = rec.n_qp
        self.Qt = rec.Qv[2 * n:].tocsr()
        self.S = rec.S
        self.rho = rec.dens[:n]  # mass weights, as the DEM's grain masses
        self.w = self.rho * rec.dx  # ρ dA at the points
        self.mass = rec.mass_s
        X = model.bt.mapping.F(model.bt.X)  # the points of the recorder's θ operator, in its order
        x, y = X[0].ravel(), X[1].ravel()
        h = model.height / model.ny
        key = np.stack([np.round(x / h * 1e6), np.round(np.mod(y, h) / h * 1e6) % 1e6], axis=1)
        _, self.group = np.unique(key, axis=0, return_inverse=True)
        self.group = self.group.ravel()
        self.gmass = np.bincount(self.group, weights=self.w)
        self.rows: list = []

    def __call__(self, t, u) -> None:
        th = self.Qt @ u
        mean = np.bincount(self.group, weights=self.w * th, minlength=self.gmass.size) / self.gmass
        d = th - mean[self.group]
        self.rows.append(np.sqrt(np.maximum((self.S @ (self.rho * d * d)) / self.mass, 0.0)))

    def array(self) -> np.ndarray:
        return np.array(self.rows)
