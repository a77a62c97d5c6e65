"""The continuum media of a study, named by where their couple modulus α comes from.

One vocabulary for scenes, ``results.json``, the contrast, the report and its colours
(docs/DESIGN "Continuum media and levels"):

``classical``        C11, G of the packing; α = 10⁻⁹ G so the rotations decouple and u obeys
                     classical elasticity (C_p = √(C11/ρ), C_s = √(G/ρ));
``cosserat-static``  the reduced Cosserat medium with the body-moment α of ``dem moduli``
                     (moment = 4α⟨θ⟩ in a fixed periodic cell), reported with how well that α is
                     posed (:func:`dem.moduli.static_alpha_conditioning`);
``cosserat-omega0``  α = J ω0²/4 from the measured free rotation ω0 (the seed's "approximation
                     of the cut-off": the medium's uniform rotation oscillates at the DEM's ω0);
``cosserat-fit``     α (and whatever ``[fit] free`` names) fitted to the DEM dispersion;
``cosserat-field``   the moduli fields of the packing on windows of w d_max (``dem moduli --grid``):
                     per element the window's stiffness tensor, static α, ρ and J (cosserat.field),
                     a heterogeneous, locally anisotropic cosserat-static medium, always 2D; one
                     level per window width, labelled :func:`field_label` (``cosserat-field-w8``).

C11, G, ρ and J are the packing's static and geometric values in every medium (the fit may
free some of them). Units: moduli and α in K_N, ρ in m/d_max², J in m, ω in ω*.
"""
from __future__ import annotations

import math

from powderwaves.errors import InputError

MEDIA = ("classical", "cosserat-static", "cosserat-omega0", "cosserat-fit", "cosserat-field")
FIELD = "cosserat-field"
# one colour and marker per medium, in every figure
COLORS = {"dem": "k", "classical": "tab:blue", "cosserat-static": "tab:red", "cosserat-omega0": "tab:purple",
          "cosserat-fit": "tab:green", "cosserat-field": "tab:orange"}
MARKERS = {"dem": "o", "classical": "s", "cosserat-static": "^", "cosserat-omega0": "D", "cosserat-fit": "v",
           "cosserat-field": "P"}
ORIGIN = {"classical": "no couple modulus (α → 0: rotations decoupled)",
          "cosserat-static": "α from the static body moment (moment = 4α⟨θ⟩)",
          "cosserat-omega0": "α = J ω0²/4 from the measured free rotation ω0",
          "cosserat-fit": "α fitted to the DEM dispersion",
          "cosserat-field": "per element the static α (and tensor, ρ, J) of its window of the packing"}


def field_label(window: float) -> str:
    """The level of the field medium on windows of ``window`` d_max: ``cosserat-field-w8``."""
    return f"{FIELD}-w{float(window):g}"


def field_window(label: str) -> float | None:
    """The window width [d_max] of a :func:`field_label`, None for another medium."""
    if isinstance(label, str) and label.startswith(FIELD + "-w"):
        return float(label[len(FIELD) + 2:])
    return None


def color(name: str):
    """The colour of a medium, a field level in shades of :data:`COLORS`' field colour (darker
    for wider windows: the wider the window, the nearer the homogeneous medium)."""
    w = field_window(name)
    if w is None:
        return COLORS.get(name, "gray")
    from matplotlib import colormaps

    return colormaps["Oranges"](min(0.95, 0.45 + 0.12 * math.log2(max(w, 1.0) / 2.0)))


# "classical": the reduced Cosserat medium with a vanishing couple modulus, α = 1e-9 G
CLASSICAL_ALPHA = 1e-9


from cosserat.material import fitted_material  # noqa: E402,F401 - the Material of a fit (one definition)



def _get(rec, key):
    if isinstance(rec, dict):
        d = {**rec, **rec["moduli"]} if isinstance(rec.get("moduli"), dict) else rec
        return d.get(key, d.get("mu") if key == "G" else None)
    return getattr(rec, key)


def omega0_alpha(rec) -> float:
    """α = J ω0²/4 [K_N] of a moduli record (or dict) with a measured ω0 [ω*] and J [m]."""
    w0, J = _get(rec, "omega0"), _get(rec, "J")
    if w0 is None or not w0 > 0:
        raise InputError(f"the moduli have no measured free rotation omega0 ({w0!r}); medium "
                         "'cosserat-omega0' cannot be built (dem moduli measures it unless --no-omega0)")
    return float(J) * float(w0) ** 2 / 4


def material(medium: str, rec, fit=None):
    """The Material of ``medium`` (:data:`MEDIA`) for a moduli record (or the dict of ``dem
    moduli``); ``fit``: the fit (medium "cosserat-fit")."""
    from cosserat.material import make_material

    if medium not in MEDIA and field_window(medium) is None:
        raise InputError(f"continuum medium must be one of {', '.join(MEDIA)}, got {medium!r}")
    if medium == FIELD or field_window(medium) is not None:
        # the homogeneous medium the field varies about (its constants β, γ; the sample's C_p, C_s)
        medium = "cosserat-static"
    if medium == "cosserat-fit":
        if fit is None:
            raise InputError("continuum medium 'cosserat-fit' needs the fit (compare fit, or the study's fit stage)")
        return fitted_material(fit)
    base = {k: float(_get(rec, k)) for k in ("C11", "G", "rho", "J")}
    if medium == "classical":
        return make_material(alpha=CLASSICAL_ALPHA * base["G"], **base)
    if medium == "cosserat-static":
        a = _get(rec, "alpha")
        if a is None or not a > 0:
            raise InputError(f"the packing has no positive static couple modulus alpha ({a!r}); medium "
                             "'cosserat-static' cannot be built")
        return make_material(alpha=float(a), **base)
    return make_material(alpha=omega0_alpha(rec), **base)
