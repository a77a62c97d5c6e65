"""Which level answers each question of a study, measured in the study itself.

A *question* is one observable of one experiment (polarization, ω, observable) or one point of
a dispersion branch (branch, k, ω or width). A *level* is a way to answer it: ``analytic``
(the plane-wave velocity of a medium: classical C_p, C_s, or the reduced Cosserat group
velocity; the branches of its dispersion relation), ``fem1d`` / ``fem2d`` (the study's
continuum runs of a medium), ``dem`` (the reference). Each level answers with a medium of
:mod:`compare.media` (``dem`` with the DEM itself).

:func:`own_choice` picks, from the study's own rows (cost in wall seconds on this machine,
error against the DEM), the cheapest level within the tolerance (the DEM, error 0, among them:
where the DEM costs less than a continuum run, it is the choice); :func:`check` sets the
choices made before the runs (:mod:`compare.select`, from the moduli and the chart shipped
with the package) beside it. A continuum choice *holds* when its measured error is within
the tolerance; a DEM choice holds when the study's own choice is the DEM too (no cheaper level
was within the tolerance). Errors: relative, |v/v_DEM − 1|, for velocities and frequencies; absolute for the
energy fraction (dimensionless, in [0, 1]) and for a width (HWHM/ω_DEM: the continuum has none).
"""
from __future__ import annotations

import math

# compare.select's levels as (level, medium) of this module; "medium" stands for the medium the
# choice before the runs was made with
SELECT_LEVEL = {"classical": ("analytic", "classical"), "cosserat": ("analytic", "medium"),
                "fem1d": ("fem1d", "medium"), "fem2d": ("fem2d", "medium"), "dem": ("dem", "dem")}


def question_key(row: dict) -> tuple:
    return (row["polarization"], row.get("branch"), round(float(row["omega"]), 12), row["observable"],
            None if row.get("k") is None else round(float(row["k"]), 12))


def relative_error(v, ref):
    if v is None or ref is None or not (math.isfinite(v) and math.isfinite(ref)) or ref == 0:
        return None
    return abs(v / ref - 1)


def absolute_error(v, ref):
    if v is None or ref is None or not (math.isfinite(v) and math.isfinite(ref)):
        return None
    return abs(v - ref)


def level_order(rows: list) -> list:
    """The levels from the cheapest: by the median of their measured costs over the rows (a
    level's cost is that of its kind of run, so the order is stable where single timings jitter)."""
    import statistics

    costs: dict = {}
    for r in rows:
        costs.setdefault(r["level"], []).append(r["cost_s"] if r["cost_s"] is not None else math.inf)
    return sorted(costs, key=lambda lev: statistics.median(costs[lev]))


def own_choice(rows: list, tolerance: float) -> dict:
    """{question key: the row of the cheapest level within ``tolerance``} over the rows of
    ``cost_accuracy``: the levels ranked by :func:`level_order` (the DEM among them: error 0),
    within a level the media in the order of :data:`compare.media.MEDIA` (the simplest first)."""
    from .media import MEDIA

    rank = {lev: i for i, lev in enumerate(level_order(rows))}
    med = {m: i for i, m in enumerate(("dem",) + MEDIA)}
    by_q: dict = {}
    for r in rows:
        by_q.setdefault(question_key(r), []).append(r)
    out = {}
    for k, rs in by_q.items():
        if not any(r["level"] == "dem" and r["value"] is not None for r in rs):
            continue  # the DEM measured nothing here (no arrival, no peak): not a question
        ok = [r for r in rs if r["error"] is not None and r["error"] <= tolerance]
        out[k] = min(ok, key=lambda r: (rank[r["level"]], med.get(r["medium"], 99))) if ok else None
    return out


def check(before: list, rows: list, tolerance: float) -> dict:
    """The choices made before the runs (``before``: dicts with the question's fields, ``level``
    and ``medium`` as (level, medium) of this module) against the study's rows: for each, the
    measured error of the chosen level, whether it held (module doc) and the study's own
    choice. Returns {"checked": [...], "held": n, "n": n, "share_held", "agree": n}."""
    own = own_choice(rows, tolerance)
    idx = {(question_key(r), r["level"], r["medium"]): r for r in rows}
    out = []
    for b in before:
        k = question_key(b)
        lev, med = b["level"], b["medium"]
        # a uniform medium's 2D run solves the 1D problem: a 2D choice is checked by the 1D run
        probe = "fem1d" if lev == "fem2d" and (k, "fem2d", med) not in idx else lev
        r = idx.get((k, probe, med))
        o = own.get(k)
        if o is None:  # the DEM measured nothing here: the choice cannot be checked
            out.append({**b, "checked_with": None, "measured_error": None, "held": None, "own_level": None,
                        "own_medium": None, "agrees": None})
            continue
        if lev == "dem":  # held where the study's own choice is the DEM too (no cheaper level within it)
            held = None if o is None else o["level"] == "dem"
            err = 0.0
        else:
            err = None if r is None else r["error"]
            held = None if r is None else (err is not None and err <= tolerance)
        out.append({**b, "checked_with": None if r is None and lev != "dem" else
                    (f"{probe} {med}" if lev != "dem" else "dem"), "measured_error": err, "held": held,
                    "own_level": None if o is None else o["level"], "own_medium": None if o is None else o["medium"],
                    "agrees": None if o is None else (o["level"] == probe and o["medium"] == med)})
    done = [x for x in out if x["held"] is not None]
    n_held = sum(bool(x["held"]) for x in done)
    return {"checked": out, "held": n_held, "n": len(done),
            "share_held": (n_held / len(done)) if done else None,
            "agree": sum(bool(x["agrees"]) for x in out if x["agrees"] is not None)}
