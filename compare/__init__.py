"""powderwaves.compare: observables shared by the DEM and the continuum, fits, studies, reports.

`compare.common` (CLI plumbing, atomic writes, progress bars) and `compare.wavefile`
(the waves HDF5 layout) and `compare.observables` (time of flight, energy front,
energy fraction near the wall) are leaves: numpy/h5py only, importable by the
`dem` and `cosserat` command-line layers. No numerical kernel imports `compare`.
"""
