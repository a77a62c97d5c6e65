"""compare: the DEM and the reduced Cosserat continuum side by side.

The top floor of the house: it imports :mod:`dem`, :mod:`cosserat` and the shared base
:mod:`powderwaves`; nothing imports it. ``python -m compare`` is its command line.
"""
