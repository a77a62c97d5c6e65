"""Stage ``continuum``: one continuum run (medium, sample, polarization, ω) on the packing's
sample, as long as the DEM run of the same question (powderwaves.drive.run_length with the
packing's static C_p or C_s) and recorded as often, so that the contrast reads these runs."""
from __future__ import annotations

import functools


def compute_continuum(e, moduli_file: str, fit_file: str | None) -> dict:
    from cosserat.waves import run_waves, sample_size
    from powderwaves.drive import driven_velocity, run_length
    from powderwaves.moduli import ModuliRecord
    from powderwaves.wavefile import write_waves

    from ..media import material

    p = e.params
    rec = ModuliRecord.read(moduli_file)
    mat = material(p["model"], rec, fit_file)
    L, H, _ = sample_size(rec, p["length"] or None, None, p["wall_width"])
    model = _model(mat, L, H, p["omega"], p["dim"], p["order"])
    # the DEM's duration and records: the packing's static velocity, not the medium's
    t_end = p["t_end"] or run_length(L, driven_velocity(p["polarization"], rec.Cp, rec.Cs), p["omega"])
    dt_out = t_end / max(p["records"] - 1, 1)
    # a quarter interval past the end, so that rounding cannot drop the last frame
    run, info = run_waves(model, p["polarization"], p["omega"], amplitude=p["amplitude"],
                          t_end=t_end + 0.25 * dt_out, dt_out=dt_out)
    write_waves(e.path("waves.h5"), [run], model=f"{p['model']}-{p['dim']}d",
                config={"study": p, "material": mat.to_dict(), "length": L, "height": H},
                source=moduli_file)
    return {"file": "waves.h5", "material": mat.to_dict(), "length": L, "height": H,
            "solver": {k: info[k] for k in ("dt", "steps", "blew_up", "t_end", "integrate_s") if k in info}}


def _model(mat, L: float, H: float, omega: float, dim: int, order: int):
    """The finite-element sample of ``cosserat.waves.build_model`` at its default resolution;
    1D samples are kept for the next runs on the same medium and mesh (a few hundred kB each; a
    study's runs of one medium share a handful of meshes over its ω and both polarizations)."""
    from cosserat.waves import build_model, default_resolution

    nps = default_resolution(mat, omega, order, dim=dim)
    if dim != 1:
        return build_model(mat, L, H, omega, dim=dim, order=order, n_per_slice=nps)
    return _model_1d(mat, L, H, order, nps)


@functools.lru_cache(maxsize=64)
def _model_1d(mat, L: float, H: float, order: int, nps: int):
    from cosserat.waves import build_model

    # with n_per_slice given, omega sets nothing of the model
    return build_model(mat, L, H, 0.0, dim=1, order=order, n_per_slice=nps)
