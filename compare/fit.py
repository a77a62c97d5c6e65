"""Reduced Cosserat parameters fitted to a DEM dispersion by weighted least squares.

Data: one or more dispersions in the shape of ``compare dispersion --json`` (or
``Dispersion(...).compute(packing).as_dict()``)::

    {"k": [...], "L": {"omega": [...], "width": [...]}, "T": {...}, "R": {...}}

k in 1/d_max, ω and the half widths in ω* (NaN or null where a branch has no peak).
Model: the plane-wave branches of :mod:`cosserat.dispersion` (the 3×3 pencil
K(k) − ω² diag(ρ, ρ, J)); DEM branch L is fitted by the continuum branch whose eigenvector
carries the largest u_x share, T by the lower transverse (acoustic) one, R by the upper
transverse (optical, cut-off ω0 = √(4α/J) at k = 0) one (``BRANCH_MAP``).

Weights: the residual of a point is (ω_model − ω_DEM)/σ with σ = max(width, floor·ω_DEM,
1e-12): the spectral half width of the DEM peak as its uncertainty, floored at ``floor``
(relative, default 1 %) so that a sharp peak does not dominate the fit.

Parameters: α [K_N], J [m], β [K_N] (and γ [K_N d_max²] on request) are free; C11, G
[K_N] and ρ [m/d_max²] come from the DEM moduli (``dem moduli --json``); C11 and G may be
freed too. The dispersion depends on β only through β² (flipping u_x maps β → −β), so
|β| is fitted (β ≥ 0). Starting values: the moduli's J, α = J ω_R(k_min)²/4 (the R branch
at its lowest k, else the static α), β = 0.3 √(4α(C11 − G)) (β = 0 is a stationary
point of χ²: no gradient there).

Uncertainties: ``stderr`` from the covariance (Jᵀ W J)⁻¹ · χ²/(n − p) at the optimum
(J the Jacobian of the model branches, W = diag(1/σ²)); ``bootstrap``: with several
dispersions (samples), the spread (std) of the parameters refitted to samples drawn from
them with replacement; with one dispersion, the points are resampled instead
(method "points"). The two estimate the same thing only when the samples differ by
noise alone: a spread of the samples' moduli shows in the bootstrap, not in the covariance.

α conventions: this project's α is defined by m = 4α⟨θ⟩ (a uniform body moment m in the
fixed cell) and ω0² = 4α/J; the seed's α may be m/⟨θ⟩ = 4α. ``alphas`` reports, in both,
the fitted α, the static and affine α of the moduli and the α implied by the measured ω0
(α = J ω0²/4).
"""
from __future__ import annotations

import math
import os

import numpy as np

from cosserat.material import Material, make_material
from powderwaves.errors import InputError
from powderwaves.moduli import ModuliRecord, last_json_object, read_moduli

KEYS = ("L", "T", "R")
BRANCH_MAP = {"L": "L", "T": "T_acoustic", "R": "T_optical"}
PARAMS = ("C11", "G", "alpha", "J", "beta", "gamma")
UNITS = {"C11": "K_N", "G": "K_N", "alpha": "K_N", "J": "m", "beta": "K_N", "gamma": "K_N d_max^2",
         "rho": "m/d_max^2", "k": "1/d_max", "omega": "omega*", "width": "omega*"}


# ---------------------------------------------------------------------------------------
def _last_json(text: str, where: str) -> dict:
    obj = last_json_object(text)
    if obj is None:
        raise InputError(f"{where}: no JSON object found")
    return obj


def load_dispersion(src) -> dict:
    """A dispersion as ``{"k": array, key: {"omega": array, "width": array}}`` for the keys
    present among L, T, R. ``src``: a JSON file path (a plain object or a CLI's stdout whose
    last JSON line is the object; a ``dispersion.json`` folder entry works too), a dict of
    that shape, or an object with ``as_dict()``."""
    where = "dispersion"
    if isinstance(src, (str, os.PathLike)):
        path = os.fspath(src)
        if os.path.isdir(path):
            path = os.path.join(path, "dispersion.json")
        if not os.path.exists(path):
            raise InputError(f"dispersion file not found: {path}")
        with open(path) as f:
            d = _last_json(f.read(), path)
        where = path
    elif hasattr(src, "as_dict"):
        d = src.as_dict()
    elif isinstance(src, dict):
        d = src
    else:
        raise InputError(f"a dispersion must be a JSON path, a dict or a Dispersion, got {type(src).__name__}")
    if "k" not in d:
        raise InputError(f"{where}: dispersion lacks the list 'k'")
    try:
        k = np.asarray([np.nan if v is None else v for v in d["k"]], float)
    except (TypeError, ValueError):
        raise InputError(f"{where}: 'k' must be a list of numbers")
    out = {"k": k}
    for key in KEYS:
        b = d.get(key)
        if b is None:
            continue
        if not isinstance(b, dict) or "omega" not in b:
            raise InputError(f"{where}: branch {key!r} must be an object with a list 'omega'")
        try:
            w = np.asarray([np.nan if v is None else v for v in b["omega"]], float)
            wd = b.get("width")
            wd = np.zeros_like(w) if wd is None else np.asarray([np.nan if v is None else v for v in wd], float)
        except (TypeError, ValueError):
            raise InputError(f"{where}: branch {key!r}: omega and width must be lists of numbers")
        if w.shape != k.shape or wd.shape != k.shape:
            raise InputError(f"{where}: branch {key!r}: omega and width must have the length of k ({k.size})")
        out[key] = {"omega": w, "width": wd}
    if not any(key in out for key in KEYS):
        raise InputError(f"{where}: no branch among L, T, R")
    return out


def load_moduli(src) -> dict:
    """The DEM moduli as a plain dict: from a moduli record (``dem moduli --out``, its
    ``area`` = L_x L_y added), the JSON line of ``dem moduli --json`` (a path), a
    :class:`powderwaves.moduli.ModuliRecord`, or a dict passed through."""
    if isinstance(src, (str, os.PathLike)):
        src = read_moduli(src)
    if isinstance(src, ModuliRecord):
        d = {**(src.extra or {}), **src.to_dict(), "area": src.area}
    elif isinstance(src, dict):
        d = src
    else:
        raise InputError(f"moduli must be a JSON path, a record or a dict, got {type(src).__name__}")
    for key in ("C11", "rho", "J"):
        if d.get(key) is None:
            raise InputError(f"moduli lack {key!r}")
    if d.get("G") is None and d.get("mu") is None:
        raise InputError("moduli lack 'G'")
    d = dict(d)
    for key in ("C11", "G", "mu", "rho", "J"):
        if d.get(key) is None:
            continue
        try:
            v = float(d[key])
        except (TypeError, ValueError):
            raise InputError(f"moduli: {key!r} must be a number, got {d[key]!r}")
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"moduli: {key!r} must be a positive number, got {d[key]!r}")
        d[key] = v
    return d


# ---------------------------------------------------------------------------------------
def model_branches(C11, G, alpha, rho, J, beta, gamma, k) -> dict:
    """ω(k) [ω*] of the labelled branches of the reduced Cosserat medium, vectorized over k.

    The same pencil as :func:`cosserat.dispersion.branches` (batched symmetric eigensolver;
    no Newton polish, absolute accuracy ~1e-15 of the largest ω²): "L" the branch of
    largest u_x share, "T_acoustic" and "T_optical" the other two, ascending. No validation:
    a non positive-definite set gives ω = 0 where ω² < 0, so a fit can cross it."""
    k = np.abs(np.asarray(k, float))
    n = k.size
    k2 = k * k
    K = np.zeros((n, 3, 3))
    K[:, 0, 0] = C11 * k2
    K[:, 0, 1] = K[:, 1, 0] = -beta * k2 / 2
    K[:, 0, 2] = K[:, 2, 0] = beta * k
    K[:, 1, 1] = (G + alpha) * k2
    K[:, 1, 2] = K[:, 2, 1] = -2 * alpha * k
    K[:, 2, 2] = 4 * alpha + gamma * k2
    s = np.array([1 / math.sqrt(rho), 1 / math.sqrt(rho), 1 / math.sqrt(J)])
    A = K * s[None, :, None] * s[None, None, :]
    w2, v = np.linalg.eigh(A)
    w = np.sqrt(np.maximum(w2, 0.0))
    ux = v[:, 0, :] ** 2
    iL = np.argmax(ux, axis=1)
    iL = np.where(k > 0, iL, 0)
    rest = np.array([[j for j in range(3) if j != i] for i in range(3)])[iL]
    rows = np.arange(n)
    return {"L": w[rows, iL], "T_acoustic": w[rows, rest[:, 0]], "T_optical": w[rows, rest[:, 1]]}


def _pool(dispersions, keys):
    """Stack the finite points of several dispersions: (k, ω, σ-width, branch index, sample index)."""
    ks, ws, wd, br, sm = [], [], [], [], []
    for s, d in enumerate(dispersions):
        for b, key in enumerate(keys):
            if key not in d:
                continue
            w = d[key]["omega"]
            ok = np.isfinite(d["k"]) & np.isfinite(w) & (d["k"] > 0)
            ks.append(d["k"][ok])
            ws.append(w[ok])
            wd.append(np.nan_to_num(d[key]["width"][ok], nan=0.0))
            br.append(np.full(ok.sum(), b))
            sm.append(np.full(ok.sum(), s))
    if not ks:
        return None
    return tuple(np.concatenate(a) for a in (ks, ws, wd, br, sm))


class CosseratFit:
    """Weighted least-squares fit of the reduced Cosserat medium to DEM dispersions.

    ``free``: the parameters fitted, from C11, G, alpha, J, beta, gamma (default alpha, J,
    beta); the others are held at the moduli's values (β = γ = 0 unless ``initial`` sets
    them). ``branches``: the DEM branches used (default L, T, R). ``floor``: the relative
    floor of σ (default 0.01). ``n_boot``: bootstrap refits (default 200; 0 for none),
    ``seed``: its numpy Generator seed. ``initial``: starting/held values overriding the
    defaults (module doc). ``kmax``: drop points above this k [1/d_max] (default none).

    ``compute(dispersions, moduli)`` (a dispersion or a list of them, see
    :func:`load_dispersion`; moduli a path or dict, :func:`load_moduli`) sets:
    ``params`` (dict, every parameter incl. held ones and ρ), ``stderr`` (dict, free ones),
    ``covariance`` (p×p, order ``free``), ``chi2``, ``dof``, ``chi2_red``, ``n_points``,
    ``bootstrap`` (dict: method, n, std and mean per free parameter, the samples),
    ``material`` (:class:`cosserat.material.Material`), ``static_material`` (the moduli's),
    ``alphas`` (α comparison in both conventions), ``positive_definite``, ``at_bound`` (free
    parameters that ended on their bound, e.g. β = 0: their stderr is not meaningful); ``as_dict()``,
    ``plot(ax=None)``.
    """

    def __init__(self, free=("alpha", "J", "beta"), branches=KEYS, floor: float = 0.01, n_boot: int = 200,
                 seed: int = 0, initial: dict | None = None, kmax: float | None = None):
        free = tuple(free)
        for p in free:
            if p not in PARAMS:
                raise InputError(f"unknown fit parameter {p!r} (choose from {', '.join(PARAMS)})")
        if not free:
            raise InputError("nothing to fit: give at least one free parameter")
        for b in branches:
            if b not in KEYS:
                raise InputError(f"unknown branch {b!r} (choose from L, T, R)")
        if not (floor >= 0 and math.isfinite(floor)):
            raise InputError(f"floor must be a non-negative number, got {floor!r}")
        if int(n_boot) < 0:
            raise InputError("n_boot must be >= 0")
        self.free = free
        self.branches = tuple(branches)
        self.floor = float(floor)
        self.n_boot = int(n_boot)
        self.seed = seed
        self.initial = dict(initial or {})
        self.kmax = kmax

    # ---- the model and one fit -------------------------------------------------------
    def _predict(self, full: dict, k, br):
        out = np.empty(k.size)
        kw = {p: full[p] for p in PARAMS}
        w = model_branches(kw["C11"], kw["G"], kw["alpha"], full["rho"], kw["J"], kw["beta"], kw["gamma"], k)
        for b, key in enumerate(self.branches):
            sel = br == b
            out[sel] = w[BRANCH_MAP[key]][sel]
        return out

    def _full(self, x):
        full = dict(self._held)
        full.update(zip(self.free, x))
        return full

    def _fit_once(self, data, x0, tol: float = 1e-12, max_nfev: int = 500):
        from scipy.optimize import least_squares

        k, w, sig, br = data

        def res(x):
            return (self._predict(self._full(x), k, br) - w) / sig

        # every parameter is non-negative (|β| is fitted: the branches depend on β² only)
        sol = least_squares(res, x0, bounds=(np.zeros(len(x0)), np.full(len(x0), np.inf)), x_scale="jac", method="trf",
                            xtol=tol, ftol=tol, gtol=tol, max_nfev=max_nfev)
        return sol

    # ---- public ------------------------------------------------------------------------
    def compute(self, dispersions, moduli):
        if not isinstance(dispersions, (list, tuple)):
            dispersions = [dispersions]
        if not dispersions:
            raise InputError("no dispersion given")
        disps = [load_dispersion(d) for d in dispersions]
        mod = load_moduli(moduli)
        self.moduli = mod
        G = mod.get("G", mod.get("mu"))
        held = {"C11": float(mod["C11"]), "G": float(G), "alpha": float(mod.get("alpha") or 0.0),
                "J": float(mod["J"]), "beta": 0.0, "gamma": 0.0, "rho": float(mod["rho"])}
        pool = _pool(disps, self.branches)
        if pool is None:
            raise InputError("the dispersions have no finite point on the branches fitted")
        k, w, wd, br, sm = pool
        if self.kmax is not None:
            keep = k <= self.kmax
            k, w, wd, br, sm = (a[keep] for a in (k, w, wd, br, sm))
        sig = np.maximum.reduce([np.abs(wd), self.floor * np.abs(w), np.full(w.size, 1e-12)])
        # starting values
        if "R" in self.branches and np.any(br == self.branches.index("R")):
            sel = br == self.branches.index("R")
            wr = w[sel][np.argmin(k[sel])]
            held["alpha"] = held["J"] * wr**2 / 4
        elif held["alpha"] <= 0:
            held["alpha"] = 0.1 * held["G"]
        if "beta" in self.free:
            held["beta"] = 0.3 * math.sqrt(4 * held["alpha"] * max(held["C11"] - held["G"], 1e-12))
        if "gamma" in self.free:
            held["gamma"] = 1e-3 * held["G"]
        held.update({p: float(v) for p, v in self.initial.items()})
        self._held = held
        n, p = w.size, len(self.free)
        if n <= p:
            raise InputError(f"{n} points cannot fix {p} parameters")
        x0 = np.array([held[q] for q in self.free], float)
        sol = self._fit_once((k, w, sig, br), x0)
        x = sol.x
        chi2 = float(np.sum(sol.fun**2))
        dof = n - p
        Jm = sol.jac
        try:
            cov = np.linalg.inv(Jm.T @ Jm) * (chi2 / dof)
        except np.linalg.LinAlgError:
            cov = np.full((p, p), np.nan)
        self.params = {q: float(v) for q, v in self._full(x).items()}
        self.stderr = {q: float(math.sqrt(cov[i, i])) if cov[i, i] >= 0 else float("nan")
                       for i, q in enumerate(self.free)}
        self.covariance = cov
        self.chi2, self.dof, self.chi2_red, self.n_points = chi2, dof, chi2 / dof, n
        self.success = bool(sol.success)
        # a parameter on its bound (β = 0 in particular, a stationary point of χ²) has no
        # meaningful covariance: its stderr is then a bound on nothing, flagged here
        self.at_bound = [q for q, a in zip(self.free, sol.active_mask) if a != 0]
        self._data = {"k": k, "omega": w, "sigma": sig, "branch": br, "sample": sm}
        self.bootstrap = self._bootstrap((k, w, sig, br, sm), x, len(disps))
        mp = {q: self.params[q] for q in ("C11", "G", "alpha", "rho", "J", "beta", "gamma")}
        try:
            self.material = make_material(**mp)
            self.positive_definite = True
        except InputError:
            self.material = Material(**{q: float(v) for q, v in mp.items()})
            self.positive_definite = False
        try:
            self.static_material = make_material(float(mod["C11"]), float(G), float(mod.get("alpha") or 0.0),
                                                 float(mod["rho"]), float(mod["J"]))
        except InputError:
            self.static_material = None
        self.alphas = self._alphas(mod)
        self.dispersions = disps
        return self

    def _bootstrap(self, data, x_best, n_samples):
        k, w, sig, br, sm = data
        if self.n_boot == 0:
            return {"method": "none", "n": 0}
        rng = np.random.default_rng(self.seed)
        method = "samples" if n_samples >= 2 else "points"
        xs = []
        for _ in range(self.n_boot):
            if method == "samples":
                pick = rng.integers(0, n_samples, n_samples)
                idx = np.concatenate([np.nonzero(sm == s)[0] for s in pick])
            else:
                idx = rng.integers(0, w.size, w.size)
            if idx.size <= len(self.free):
                continue
            # refits start at the optimum; looser tolerances keep a degenerate valley (α and J
            # both free, only 4α/J fixed) from costing the full evaluation budget each time
            sol = self._fit_once((k[idx], w[idx], sig[idx], br[idx]), x_best, tol=1e-9, max_nfev=50 * (len(x_best) + 1))
            xs.append(sol.x)
        xs = np.array(xs)
        return {"method": method, "n": int(len(xs)),
                "std": {q: float(np.std(xs[:, i], ddof=1)) for i, q in enumerate(self.free)},
                "mean": {q: float(np.mean(xs[:, i])) for i, q in enumerate(self.free)},
                "samples": xs}

    def _alphas(self, mod) -> dict:
        J = float(mod["J"])
        proj = {"fitted": self.params["alpha"], "fitted_stderr": self.stderr.get("alpha", float("nan")),
                "static": mod.get("alpha"), "affine": mod.get("alpha_affine"),
                "from_omega0": (J * float(mod["omega0"]) ** 2 / 4) if mod.get("omega0") is not None else None}
        seed = {key: (4 * v if v is not None else None) for key, v in proj.items()}
        ref = {key: v for key, v in proj.items() if key in ("static", "affine", "from_omega0") and v}
        closest = min(ref, key=lambda q: abs(math.log(proj["fitted"] / ref[q]))) if ref and proj["fitted"] > 0 else None
        return {"project (m = 4 alpha <theta>)": proj, "seed (m = alpha <theta>)": seed,
                "omega0_measured": mod.get("omega0"),
                "omega0_fitted": math.sqrt(4 * self.params["alpha"] / self.params["J"]),
                "closest_to_fitted": closest, "units": "K_N; omega in omega*"}

    def as_dict(self) -> dict:
        bs = {q: v for q, v in self.bootstrap.items() if q != "samples"}
        return {"params": self.params, "free": list(self.free), "stderr": self.stderr,
                "covariance": np.asarray(self.covariance).tolist(), "chi2": self.chi2, "dof": self.dof,
                "chi2_red": self.chi2_red, "n_points": self.n_points, "n_samples": len(self.dispersions),
                "branches": list(self.branches), "branch_map": {b: BRANCH_MAP[b] for b in self.branches},
                "floor": self.floor, "success": self.success, "at_bound": self.at_bound, "bootstrap": bs,
                "material": {q: getattr(self.material, q) for q in ("C11", "G", "alpha", "rho", "J", "beta", "gamma")},
                "omega0": self.material.omega0, "positive_definite": self.positive_definite,
                "alphas": self.alphas, "units": UNITS}

    def plot(self, ax=None):
        """DEM points (error bars: σ) with the fitted branches (solid) and those of the static
        moduli (dashed); ω in ω*, k in 1/d_max. Returns the axes."""
        from powderwaves.style import pyplot

        plt = pyplot()
        if ax is None:
            _, ax = plt.subplots(figsize=(6, 4.5))
        d = self._data
        colors = {"L": "C0", "T": "C1", "R": "C2"}
        for b, key in enumerate(self.branches):
            sel = d["branch"] == b
            ax.errorbar(d["k"][sel], d["omega"][sel], yerr=d["sigma"][sel], fmt="o", ms=3, color=colors[key],
                        alpha=0.6, label=f"DEM {key}")
        kk = np.linspace(0, 1.05 * float(np.max(d["k"])), 300)
        p = self.params
        wf = model_branches(p["C11"], p["G"], p["alpha"], p["rho"], p["J"], p["beta"], p["gamma"], kk)
        for key in self.branches:
            ax.plot(kk, wf[BRANCH_MAP[key]], "-", color=colors[key], lw=1.5)
        if self.static_material is not None:
            m = self.static_material
            ws = model_branches(m.C11, m.G, m.alpha, m.rho, m.J, 0.0, 0.0, kk)
            for key in self.branches:
                ax.plot(kk, ws[BRANCH_MAP[key]], "--", color=colors[key], lw=1)
        ax.plot([], [], "k-", label="fitted Cosserat")
        ax.plot([], [], "k--", label=r"static moduli ($\alpha_{\rm static}$)")
        from cosserat.dispersion import band_gap

        gap = band_gap(self.material) if self.positive_definite else None
        if gap:
            ax.axhspan(gap[0], gap[1], color="0.88", zorder=0, label="band gap (fitted)")
        ax.set_xlabel(r"$k$ [$d_{\max}^{-1}$]")
        ax.set_ylabel(r"$\omega$ [$\omega^*$]")
        ax.legend(fontsize=7)
        return ax
