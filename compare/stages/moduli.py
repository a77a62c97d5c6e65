"""Stage ``moduli``: the linear moduli of one packing (dem.moduli) and its moduli record."""
from __future__ import annotations


def compute_moduli(entry, packing_file: str) -> dict:
    from dem.io import read_packing
    from dem.moduli import compute_moduli as moduli
    from powderwaves.moduli import ModuliRecord

    pk = read_packing(packing_file)
    r = moduli(pk, omega0_duration=entry.params["omega0_duration"])
    r["source"] = packing_file
    ModuliRecord.from_moduli(r, pk.lengths, source=packing_file).write(entry.path("moduli.json"))
    return {"file": "moduli.json", "moduli": r}
