"""The report of a study: ``report.html`` (self-contained: figures embedded as base64 PNG),
``results.json`` (every number of the report) and ``figures/`` (each figure as PNG and PDF),
built in three parts: the numbers (:mod:`.results`), the figures drawn from them
(:mod:`.figures`) and the HTML page (:mod:`.page`), which reads only the numbers and the
figures' files.

Sections: the scene and versions; the packings (force network, Φ, z); the moduli with their
spread over the samples; the dispersion maps with the continuum branches and the band gap;
wave figures as the seed's (displacement and rotation against x, energy fraction near the
wall against t); velocities and near-wall energy fractions against ω for the DEM and each
continuum; the model choices (the cheapest continuum within the scene's tolerance of the
DEM, per observable); timings; the seed's published numbers beside ours.

Units: moduli in K_N, velocities in d_max ω*, ω in ω*, lengths in d_max, time in t0.
"""
from __future__ import annotations

import os

from powderwaves.files import dumps, write_text_atomic

from .figures import draw
from .page import page
from .results import SEED, UNITS, collect, energy_drop, seed_note

__all__ = ["SEED", "build_report", "energy_drop", "seed_note"]


def build_report(scene, pl, outdir: str, continuum_material) -> dict:
    """Write report.html, results.json and figures/ of the study planned as ``pl`` into ``outdir``;
    ``continuum_material(model, record, fit_file)``: the Material of a continuum medium."""
    figdir = os.path.join(outdir, "figures")
    os.makedirs(figdir, exist_ok=True)
    numbers = collect(scene, pl, continuum_material)
    figs = draw(scene, pl, numbers, figdir)
    # the field medium's section (the seed's hypothesis), when the scene runs cosserat-field
    from ..report_field import field_results

    field, field_figs = field_results(scene, pl, figdir, scene.report.formats)
    figs.update(field_figs)
    results = {**numbers.results, "field": field, "figures": {k: os.path.basename(v) for k, v in figs.items()}, "units": UNITS}
    write_text_atomic(os.path.join(outdir, "results.json"), dumps(results) + "\n")
    write_text_atomic(os.path.join(outdir, "report.html"), page(results, figs))
    return {"files": ["report.html", "results.json", "figures"], "figures": sorted(results["figures"].values())}
