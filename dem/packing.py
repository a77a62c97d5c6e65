"""A packing file from the assembly protocol, and the summary of it that ``dem pack`` reports.

:func:`pack` is ``python -m dem pack`` without its command line: the assembly
(:func:`dem.assemble.assemble`: gas, ballistic aggregation, pressure ladder) with a progress
bar of its stages, the packing file written (atomically, with the stages' history in its
config), the checkpoint removed, and the summary returned.
"""
from __future__ import annotations

import os


def pack(ap, cp=None, sp=None, out=None, resume: bool = False, desc: str = "pack") -> dict:
    """Assemble a packing by the protocol of ``ap`` (:class:`dem.params.AssemblyParams`) with the
    contact law ``cp`` and the sizes ``sp`` (defaults when None) and write it to ``out`` (HDF5,
    with the ladder's rungs); ``resume``: continue from the checkpoint ``<out>.ckpt.h5``,
    which is kept while the assembly runs (an interrupted run resumes) and removed after.

    Returns the summary: :func:`dem.measure.summary` of the final state (phi, z, P*, ...)
    with ``steps``, ``seconds`` (wall time), ``seed`` and :func:`history_summary`'s figures
    (convergence of each rung and of the aggregation)."""
    from dem import measure
    from dem.assemble import assemble
    from dem.io import checkpoint_path, write_packing
    from powderwaves.progress import StageProgress

    if out is None:
        from powderwaves.errors import InputError

        raise InputError("pack: an output packing file is needed (out)")
    out = os.fspath(out)
    with StageProgress(["aggregation"] + [f"P*={p:g}" for p in ap.ladder], desc=desc) as bar:
        final, ladder, info = assemble(ap, cp, sp, out=out, resume=resume, progress=bar,
                                       log=lambda h: bar.stage_done(h.get("rung", -1) + 2), keep_checkpoint=True)
    summary = measure.summary(final)
    final.config = dict(final.config, history=info["history"], rebuilds=info["rebuilds"])
    write_packing(out, final, ladder)
    if os.path.exists(checkpoint_path(out)):
        os.remove(checkpoint_path(out))
    summary.update(steps=int(info["steps"]), seconds=float(info["seconds"]), seed=ap.seed,
                   **history_summary(info["history"]))
    return summary


def history_summary(history) -> dict:
    """The figures of the stages' history entries (``info["history"]`` of
    :func:`dem.assemble.assemble`) that the summary reports: ``converged`` (every rung),
    ``rungs_converged``, ``rung_steps``, and the aggregation's ``aggregation_one_cluster``,
    ``aggregation_static``, ``aggregation_clusters``, ``aggregation_largest_cluster_fraction``,
    ``aggregation_steps``, ``aggregation_flights``."""
    rungs = [h for h in history if h.get("stage") == "ladder"]
    agg = next((h for h in history if h.get("stage") == "aggregate"), {})
    return dict(converged=bool(rungs) and all(h.get("converged", False) for h in rungs),
                rungs_converged=[bool(h.get("converged", False)) for h in rungs],
                rung_steps=[int(h["steps"]) for h in rungs],
                aggregation_one_cluster=bool(agg.get("one_cluster", False)),
                aggregation_static=bool(agg.get("static", False)),
                aggregation_clusters=agg.get("clusters"),
                aggregation_largest_cluster_fraction=agg.get("largest_cluster_fraction"),
                aggregation_steps=agg.get("steps"), aggregation_flights=agg.get("flights", 0))


def contactless_warning(summary: dict, cp) -> str | None:
    """The warning for a cohesive final state (F0 > 0) at P* >= 0.1 with grains that touch
    nothing (None when there is none to give)."""
    frac = summary.get("contactless_fraction", 0.0)
    if cp.F0 > 0 and summary["pressure_target"] >= 0.1 and frac > 0:
        k = round(frac * summary["n"])
        return (f"{k} of {summary['n']} grains ({100 * frac:.1f} %) touch nothing in a cohesive packing at "
                f"P* = {summary['pressure_target']:g}: held in their pores by the protocol (lab-frame drag?), "
                "not by a contact")
    return None
