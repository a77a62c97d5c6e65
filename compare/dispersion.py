"""The DEM's dispersion (:mod:`dem.dispersion`) with its figures (:mod:`compare.plot_dispersion`).

:class:`Dispersion` is :class:`dem.dispersion.Dispersion` with the two figure methods, so that
``compare dispersion``, the study and the examples draw what they measure; the measurement
itself lives in dem (it compares nothing).
"""
from __future__ import annotations

from dem import dispersion as _dem_dispersion
from dem.dispersion import POLS, ZERO_REL  # noqa: F401 - compare's callers import them from here


class Dispersion(_dem_dispersion.Dispersion):
    __doc__ = _dem_dispersion.Dispersion.__doc__

    def plot(self, ax=None, material=None, log: bool = True, omega_lim: float | None = None,
             per_k: bool = True, decades=None):
        """The (k, ω) maps of S_L, S_T, S_R (compare.plot_dispersion.dispersion_map). Returns the axes."""
        from .plot_dispersion import dispersion_map

        return dispersion_map(self, ax=ax, material=material, log=log, omega_lim=omega_lim, per_k=per_k,
                              decades=decades)

    def plot_dos(self, ax=None):
        """Density of states and participation (compare.plot_dispersion.density_of_states). Returns the axes."""
        from .plot_dispersion import density_of_states

        return density_of_states(self, ax=ax)
