"""Stage ``contrast``: the DEM runs of one sample against the continuum stage's runs of the same
questions (compare.contrast); no continuum is solved here."""
from __future__ import annotations


def compute_contrast(entry, waves_files: list, moduli_file: str, continuum_files: dict) -> dict:
    """``continuum_files``: {medium: [waves.h5 of the continuum stage, one per run]}."""
    from compare.contrast import Contrast
    from powderwaves.files import dumps, write_text_atomic
    from powderwaves.wavefile import read_waves

    p = entry.params
    runs = [read_waves(f)[1][0] for f in waves_files]
    given = {m: [read_waves(f)[1][0] for f in fs] for m, fs in continuum_files.items()}
    c = Contrast(width=p["near_wall"], skip=p["skip"], order=p["order"]).compute(runs, moduli_file, models=given)
    d = c.as_dict()
    write_text_atomic(entry.path("contrast.json"), dumps(d) + "\n")
    if p.get("figures", True):
        c.save_figures(entry.path("figures"))
    return {"file": "contrast.json", "errors": d["errors"]}
