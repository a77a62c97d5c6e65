"""Stage ``grid``: the moduli fields of one packing on windows of w d_max (dem.fields), the
grid the field medium reads (cosserat.field)."""
from __future__ import annotations


def compute_grid(entry, packing_file: str) -> dict:
    """grid.h5 (``dem moduli PACK --grid W``'s layout) and the fields' spread; the static α per
    window only (the field medium's: no free-rotation run)."""
    import numpy as np

    from dem.fields import compute_fields, spread, window_means, write_grid
    from dem.io import read_packing

    p = entry.params
    f = compute_fields(read_packing(packing_file), p["window"], overlap=p["overlap"], with_omega0=False)
    write_grid(entry.path("grid.h5"), f, source=packing_file)
    meta = f["meta"]
    s = meta["sample"]
    means = window_means(f)
    C = np.array(s["C_tensor"])
    stats = {k: spread(f[k], meta["stride"]) for k in ("Cxxxx", "Cyyyy", "Cxyxy", "C11", "G", "anisotropy", "alpha",
                                                         "rho", "J")}
    return {"file": "grid.h5", "layout": {k: meta[k] for k in ("width", "stride", "overlap", "n_windows")},
            "stats": stats, "mean_deviation_tensor": float(np.abs(means["C_tensor"] - C).max() / np.abs(C).max()),
            "mean_deviation_alpha": float(abs(means["alpha"] / s["alpha"] - 1))}
