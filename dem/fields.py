"""Moduli fields of a packing: the local stiffness tensor, couple moduli, ρ and J on windows.

Units as :mod:`dem.moduli`: moduli in K_N, ρ in m/d_max², J in m, lengths in d_max, angles in rad.

Windowed homogenization of the linear contact network (the backbone of :func:`dem.linear.analyse_floppy`):

* **Stiffness tensor.** Each of the four unit macroscopic displacement gradients E_I
  (vec(E) = xx, xy, yx, yy) is imposed on the whole periodic network and relaxed
  (non-affine fluctuations, :func:`dem.moduli.stiffness_tensor`); contact c then deforms by
  e_c(I) = (B x_I + G E_I)_c. A window w of area A_w gets

      C^w_IJ = (1/A_w) Σ_{c ∈ w} e_c(I)ᵀ Q_c e_c(J),

  its contacts' energy per unit area (a contact belongs to the window that holds the middle
  of its branch vector). C^w is symmetric and positive semidefinite. Because the relaxed
  fluctuation x_I satisfies K x_I = −K_qE,I, Σ_c e(I)ᵀQe(J) = A C_IJ: the area-weighted
  arithmetic mean of C^w over windows that tile the cell is the sample's tensor exactly
  (to round-off), and so is the mean over the overlapping windows below, which cover every
  point four times. Components, the isotropic part (C11 = B + G, G), ``anisotropy`` =
  ‖C − C_iso‖/‖C‖ (:func:`dem.moduli.tensor_summary`) and the principal orientation φ
  (the direction n = (cos φ, sin φ) of the largest directional modulus
  C_nnnn = C_abcd n_a n_b n_c n_d, φ in [0, π)) are stored per window.
* **Static couple modulus.** The sample's uniform body moment m (:func:`dem.moduli.couple_modulus`,
  fixed cell) leaves contact energy W_w per unit area in window w; a reduced Cosserat medium
  with u = 0 stores m²/(8α) there, so α_w = m²/(8 W_w). The total energy is ½ m A ⟨θ⟩, so the
  area-weighted **harmonic** mean of α_w equals the sample's α exactly (a moment is a load,
  not a strain: the compliances add).
* **Couple modulus from the local free rotation.** The backbone oscillates freely from a
  uniform rotation θ0 (as :func:`dem.moduli.free_rotation`, same step and duration); the
  mass-averaged rotation of each window's backbone grains gives ω0_w (spectral peak, leapfrog
  correction) and α_ω0,w = J_w ω0_w²/4. Not an exact decomposition of the sample's ω0 (a
  window's spectrum carries its neighbours' modes). Also α_affine,w = Σ_{c ∈ w} K_t (l_i + l_j)²/(4A_w)
  (arithmetic mean exact).
* **ρ, J**: Σ m_i/A_w and Σ I_i/A_w over every grain whose centre lies in the window.

Windows: n_x = max(1, round(L_x/w)) columns of width L_x/n_x, likewise in y (so the cell is
tiled; the widths actually used are stored). ``overlap``: windows of that width at half that
stride, 2n_x × 2n_y of them, each the union of 2 × 2 cells of the half-width grid (periodic).
A tilted cell is wrapped along its own vectors before binning (a position that crosses y = L_y
moves by −xy in x).
"""
from __future__ import annotations

import numpy as np

from powderwaves import units
from powderwaves.errors import InputError

from . import linear, moduli

FORMAT = "powderwaves-moduli-grid"
FORMAT_VERSION = 1
TENSOR = ("Cxxxx", "Cyyyy", "Cxxyy", "Cxyxy", "Cxxxy", "Cyyxy")
UNITS = {**{k: units.MODULUS for k in TENSOR},
         "C11": units.MODULUS, "G": units.MODULUS, "B": units.MODULUS, "alpha": units.MODULUS,
         "alpha_omega0": units.MODULUS, "alpha_affine": units.MODULUS, "omega0": units.OMEGA,
         "rho": units.DENSITY, "J": units.INERTIA_DENSITY, "anisotropy": units.DIMENSIONLESS,
         "orientation": units.ANGLE, "x": units.LENGTH, "y": units.LENGTH,
         "n_contacts": units.DIMENSIONLESS, "n_grains": units.DIMENSIONLESS}


def _wrap(pos: np.ndarray, lengths: np.ndarray, tilt: float) -> np.ndarray:
    """Positions wrapped into [0, L_x) × [0, L_y) along the (tilted) cell vectors."""
    p = np.array(pos, float)
    k = np.floor(p[:, 1] / lengths[1])
    p[:, 1] -= k * lengths[1]
    p[:, 0] -= k * tilt
    p[:, 0] = np.mod(p[:, 0], lengths[0])
    return p


class Windows:
    """The window layout of a cell (module doc): fine bins and their 1×1 or 2×2 unions."""

    def __init__(self, lengths, width: float, overlap: bool = False):
        if not (width > 0):
            raise InputError(f"window width must be positive, got {width}")
        L = np.asarray(lengths, float)
        n = np.maximum(1, np.rint(L / width).astype(int))
        self.lengths, self.overlap = L, bool(overlap)
        self.n_windows = n * (2 if overlap else 1)  # windows per direction
        self.fine = n * (2 if overlap else 1)  # fine bins per direction
        self.width = L / n  # window widths [d_max]
        self.stride = L / self.n_windows
        self.area = float(self.width[0] * self.width[1])
        self.x = np.arange(self.n_windows[0]) * self.stride[0] + (0.5 * self.width[0])
        self.y = np.arange(self.n_windows[1]) * self.stride[1] + (0.5 * self.width[1])

    def bin(self, pos_wrapped: np.ndarray) -> np.ndarray:
        """Flat fine-bin index of each (wrapped) position."""
        f = self.fine
        ix = np.minimum((pos_wrapped[:, 0] / self.lengths[0] * f[0]).astype(int), f[0] - 1)
        iy = np.minimum((pos_wrapped[:, 1] / self.lengths[1] * f[1]).astype(int), f[1] - 1)
        return ix * f[1] + iy

    def sum(self, idx: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Window sums (n_wx, n_wy, ...) of ``values`` (n, ...) binned by ``idx``."""
        values = np.asarray(values, float)
        tail = values.shape[1:]
        nf = int(self.fine[0] * self.fine[1])
        out = np.zeros((nf,) + tail)
        np.add.at(out, idx, values)
        out = out.reshape(tuple(self.fine) + tail)
        if self.overlap:  # window (a, b) = fine bins a, a+1 × b, b+1 (periodic)
            out = out + np.roll(out, -1, axis=0)
            out = out + np.roll(out, -1, axis=1)
        return out


def principal_orientation(Cw: np.ndarray, n_angles: int = 360) -> np.ndarray:
    """φ [rad, in [0, π)] maximizing C_nnnn(φ) for tensors Cw (..., 4, 4) over vec(E)."""
    phi = np.linspace(0.0, np.pi, n_angles, endpoint=False)
    n = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    nn = np.einsum("pa,pb->pab", n, n).reshape(n_angles, 4)
    cn = np.einsum("pi,...ij,pj->...p", nn, Cw, nn)
    return phi[np.argmax(cn, axis=-1)]


def _window_series_free_rotation(bb: linear.Network, K, win: Windows, idx_bb: np.ndarray,
                                 duration: float, theta0: float = 1e-3, safety: float = 0.25):
    """Mass-averaged θ of each window's backbone grains during the free rotation
    (leapfrog as dem.moduli.free_rotation); returns (t, series (n_wx, n_wy, n_t), dt)."""
    import scipy.sparse as sp

    from . import waves

    md = bb.mass_diag()
    sysm = waves.LinearSystem(K, md)
    dt = safety * sysm.dt_stable
    nsteps = int(np.ceil(duration / dt))
    nf = int(win.fine[0] * win.fine[1])
    # window-averaging operator on θ: (n_fine, N) with the masses, normalized after the union
    W = sp.csr_matrix((bb.mass, (idx_bb, np.arange(bb.n))), shape=(nf, bb.n))
    mw = win.sum(idx_bb, bb.mass)
    minv = 1.0 / md
    Kc = sp.csr_matrix(K)
    q = np.zeros(3 * bb.n)
    q[2::3] = theta0
    v = 0.5 * dt * minv * (Kc @ q)
    rec = np.empty((nsteps + 1, nf))
    rec[0] = W @ q[2::3]
    # one sparse product per step over the whole network (a few hundred steps): every
    # window's series comes from the same run
    for s in range(nsteps):
        v -= dt * minv * (Kc @ q)
        q += dt * v
        rec[s + 1] = W @ q[2::3]
    series = rec.T.reshape(tuple(win.fine) + (nsteps + 1,))
    if win.overlap:
        series = series + np.roll(series, -1, axis=0)
        series = series + np.roll(series, -1, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        series = series / mw[..., None]
    return dt * np.arange(nsteps + 1), series, dt


def compute_fields(pk, width: float, overlap: bool = False, geometric: bool = False, lever: str = "radius",
                   with_omega0: bool = True, omega0_duration: float = 100.0) -> dict:
    """The moduli fields of a packing on windows of ``width`` d_max (module doc).

    Returns a dict of arrays (n_wx, n_wy) named as :data:`UNITS`, ``x``, ``y`` (window
    centres), ``C_tensor`` (n_wx, n_wy, 4, 4) and ``meta`` (the layout and the sample's own
    moduli from the same solve, for the checks)."""
    net = linear.network_from_packing(pk, lever=lever)
    rep, bb, K = linear.analyse_floppy(net, geometric)
    md = bb.mass_diag()
    solver = linear.StaticSolver(K, md, rep.null_vectors)
    C, _, x = moduli.stiffness_tensor(bb, K, solver, geometric)
    win = Windows(net.lengths, width, overlap)
    Bop = linear.deformation_operator(bb)
    Q = linear.contact_matrices(bb, geometric)
    Gop = linear.strain_operator(bb)
    e = (Bop @ x + Gop).reshape(bb.n_contacts, 3, 4)
    S = np.einsum("cai,cab,cbj->cij", e, Q, e)  # contact energy bilinear form (Nc, 4, 4)
    mid = _wrap(bb.position[bb.ci] + 0.5 * bb.branch, net.lengths, net.tilt)
    ic = win.bin(mid)
    Cw = win.sum(ic, S) / win.area
    Cw = 0.5 * (Cw + np.swapaxes(Cw, -1, -2))
    # static couple modulus per window from the body-moment energy
    cm = moduli.couple_modulus(bb, solver)
    tau = bb.area * bb.mass / bb.mass.sum()
    f = np.zeros(3 * bb.n)
    f[2::3] = tau
    xm, _ = solver.solve(f)
    em = (Bop @ xm).reshape(-1, 3)
    Wc = 0.5 * np.einsum("ca,cab,cb->c", em, Q, em)
    Ww = win.sum(ic, Wc) / win.area
    with np.errstate(divide="ignore"):
        alpha = np.where(Ww > 0, 1.0 / (8.0 * Ww), np.inf)
    lev = bb.lever_i + bb.lever_j
    alpha_aff = win.sum(ic, bb.kt * lev * lev / 4.0) / win.area
    # densities over every grain (as dem.moduli: ρ, J over all grains)
    ig = win.bin(_wrap(net.position, net.lengths, net.tilt))
    rho = win.sum(ig, net.mass) / win.area
    J = win.sum(ig, net.inertia) / win.area
    out = {"x": win.x, "y": win.y, "C_tensor": Cw, "alpha": alpha, "alpha_affine": alpha_aff, "rho": rho, "J": J,
           "n_contacts": win.sum(ic, np.ones(len(ic))), "n_grains": win.sum(ig, np.ones(len(ig)))}
    ix = {k: n for n, k in enumerate(moduli.VEC)}
    for name, (a, b) in {"Cxxxx": ("xx", "xx"), "Cyyyy": ("yy", "yy"), "Cxxyy": ("xx", "yy"),
                         "Cxyxy": ("xy", "xy"), "Cxxxy": ("xx", "xy"), "Cyyxy": ("yy", "xy")}.items():
        out[name] = Cw[..., ix[a], ix[b]].copy()
    summ = [[moduli.tensor_summary(Cw[i, j]) for j in range(Cw.shape[1])] for i in range(Cw.shape[0])]
    for k in ("C11", "G", "B", "anisotropy"):
        out[k] = np.array([[s[k] for s in row] for row in summ])
    out["orientation"] = principal_orientation(Cw)
    if with_omega0:
        idx_bb = win.bin(_wrap(bb.position, net.lengths, net.tilt))
        t, series, dt = _window_series_free_rotation(bb, K, win, idx_bb, omega0_duration)
        om = np.full(tuple(win.n_windows), np.nan)
        for i in range(om.shape[0]):
            for j in range(om.shape[1]):
                if np.all(np.isfinite(series[i, j])):
                    od = moduli.spectrum_peak(t, series[i, j])
                    om[i, j] = 2 / dt * np.sin(0.5 * od * dt)
        out["omega0"] = om
        out["alpha_omega0"] = J * om**2 / 4
    A = net.area
    out["meta"] = {"width": win.width.tolist(), "stride": win.stride.tolist(), "overlap": win.overlap,
                   "n_windows": win.n_windows.tolist(), "window_area": win.area, "lengths": net.lengths.tolist(),
                   "tilt": float(net.tilt), "geometric": bool(geometric), "lever": lever,
                   "sample": {**{k: v for k, v in moduli.tensor_summary(C).items() if k in ("C11", "G", "B", "Cxxxx",
                                                                                           "Cyyyy", "C12", "C66")},
                              "C_tensor": C.tolist(), "alpha": cm["alpha"],
                              "alpha_affine": moduli.affine_couple_modulus(bb),
                              "rho": float(net.mass.sum() / A), "J": float(net.inertia.sum() / A)}}
    return out


def window_means(fields: dict) -> dict:
    """The sample-level means of the fields: arithmetic for the tensor, α_affine, ρ, J
    (strain-driven and additive quantities), harmonic for the static α (module doc).
    Every window has the same area, so area weights are uniform."""
    m = {k: float(np.mean(fields[k])) for k in TENSOR + ("alpha_affine", "rho", "J")}
    m["C_tensor"] = np.mean(fields["C_tensor"], axis=(0, 1))
    m["alpha"] = float(1.0 / np.mean(1.0 / fields["alpha"]))
    return m


def spread(field: np.ndarray, stride=(1.0, 1.0)) -> dict:
    """Relative spread std/mean and the correlation lengths [d_max] of a field along x and y:
    the lag (× the window ``stride``) where the periodic autocorrelation along that axis
    (FFT, mean removed) first drops below 1/e, linearly interpolated; half the cell when it
    never does (the field is then correlated over the whole sample). Windows narrower than
    the true correlation length resolve it; wider ones put it at about one window."""
    f = np.asarray(field, float)
    ok = np.isfinite(f)
    mean = float(np.mean(f[ok])) if ok.any() else float("nan")
    sd = float(np.std(f[ok])) if ok.any() else float("nan")
    g = np.where(ok, f - mean, 0.0)
    F = np.fft.fft2(g)
    ac = np.real(np.fft.ifft2(F * np.conj(F)))
    ac = ac / ac[0, 0] if ac[0, 0] > 0 else ac
    lags = []
    for axis in (0, 1):
        line = ac[:, 0] if axis == 0 else ac[0, :]
        full = len(line)
        line = line[: full // 2 + 1]
        below = np.nonzero(line < np.exp(-1))[0]
        if len(below) == 0:
            lags.append(0.5 * full)  # correlated over the whole half-cell
            continue
        k = below[0]
        a, b = line[k - 1], line[k]
        lags.append(float(k - 1 + (a - np.exp(-1)) / (a - b)) if k > 0 else 0.0)
    return {"mean": mean, "std_over_mean": sd / abs(mean) if mean else float("nan"),
            "corr_length_x": lags[0] * float(stride[0]), "corr_length_y": lags[1] * float(stride[1])}


def write_grid(path: str, fields: dict, source: str = "") -> None:
    """HDF5 moduli grid (atomic): root datasets ``x``, ``y`` and every field (n_wx, n_wy), each
    with a ``unit`` attribute, ``C_tensor`` (n_wx, n_wy, 4, 4); root attributes ``format``,
    ``format_version``, ``meta`` (JSON: widths, stride, overlap, the sample's moduli), ``source``.
    Read by :func:`cosserat.fem2d.load_moduli_grid` (``cosserat waves --moduli-grid``)."""
    import h5py

    from powderwaves.files import atomic_path, dumps

    with atomic_path(path, suffix=".h5") as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["format_version"] = FORMAT_VERSION
            f.attrs["meta"] = dumps(fields["meta"])
            f.attrs["source"] = str(source)
            for k, v in fields.items():
                if k == "meta":
                    continue
                d = f.create_dataset(k, data=np.asarray(v, float))
                d.attrs["unit"] = UNITS.get(k, units.MODULUS)
