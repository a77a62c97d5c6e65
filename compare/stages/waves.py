"""Stage ``waves``: one DEM wave run (sample, polarization, ω), timed by powderwaves.drive.run_length."""
from __future__ import annotations

_setups: dict = {}


def _wave_setup(packing_file: str, wall_width: float):
    from dem.io import read_packing
    from dem.waves import WaveSetup

    k = (packing_file, wall_width)
    if k not in _setups:
        _setups.clear()  # one packing at a time: the linear network of 6300 grains is large
        _setups[k] = WaveSetup(read_packing(packing_file), wall_width=wall_width)
    return _setups[k]


def compute_wave(e, packing_file: str, moduli_file: str) -> dict:
    """The DEM run of the entry's parameters; its length is the rule of
    :func:`powderwaves.drive.run_length` with the packing's static C_p (P) or C_s (S) over the
    free length, unless the scene sets ``t_end``."""
    from dem.waves import run_wave
    from powderwaves.moduli import ModuliRecord
    from powderwaves.wavefile import write_waves

    p = e.params
    rec = ModuliRecord.read(moduli_file)
    setup = _wave_setup(packing_file, p["wall_width"])
    t_end = p["t_end"] or setup.default_t_end(p["omega"], rec.Cp, rec.Cs, p["polarization"])
    r = run_wave(setup, p["polarization"], p["omega"], amplitude=p["amplitude"], t_end=t_end,
                 safety=p["safety"], n_records=p["records"])
    write_waves(e.path("waves.h5"), [r], model="dem-linear", config={"study": p, "packing": packing_file},
                source=packing_file)
    x = {k: r.extra[k] for k in ("dt", "steps", "t_end", "blew_up", "shadow_energy_drift", "wall_seconds")
         if k in r.extra}
    x.update(length=float(r.length), Cp=rec.Cp, Cs=rec.Cs)
    return {"file": "waves.h5", "run": x}
