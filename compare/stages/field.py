"""Stage ``field``: one run of the field medium (window w, sample, polarization, ω) on the
packing's own 2D sample (compare.field.simulate), as long as the DEM run of the same question
and recorded as often (the continuum stage's rule), with the within-slice spread of θ."""
from __future__ import annotations


def compute_field(e, moduli_file: str, grid_file: str) -> dict:
    import time

    from cosserat.waves import sample_size
    from powderwaves.drive import driven_velocity, run_length
    from powderwaves.moduli import ModuliRecord
    from powderwaves.wavefile import write_waves

    from ..field import simulate
    from ..media import field_label, material

    p = e.params
    rec = ModuliRecord.read(moduli_file)
    mat = material("cosserat-static", rec)
    L, H, _ = sample_size(rec, p["length"] or None, None, p["wall_width"])
    t_end = p["t_end"] or run_length(L, driven_velocity(p["polarization"], rec.Cp, rec.Cs), p["omega"])
    dt_out = t_end / max(p["records"] - 1, 1)
    t0 = time.perf_counter()
    run, info, desc = simulate(mat, grid_file, p["wall_width"], L, H, p["polarization"], p["omega"], p["amplitude"],
                               t_end + 0.25 * dt_out, dt_out, per_slice=p["per_slice"] or None, order=p["order"])
    total_s = time.perf_counter() - t0
    write_waves(e.path("waves.h5"), [run], model=f"{field_label(p['window'])}-2d",
                config={"study": p, "material": mat.to_dict(), "length": L, "height": H, "mesh": desc},
                source=grid_file)
    return {"file": "waves.h5", "length": L, "height": H, "mesh": desc, "total_s": total_s,
            "solver": {k: info[k] for k in ("dt", "steps", "blew_up", "t_end", "integrate_s", "setup_s", "dofs")
                       if k in info}}
