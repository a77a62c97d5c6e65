"""The couple modulus fitted to wave observables comes back from waves made by the continuum."""
import numpy as np

from compare.fit_waves import WaveObservableFit
from cosserat.fem1d import Model1D
from cosserat.material import seed_material
from cosserat.waves import default_resolution, run_waves


def test_alpha_from_transverse_wave_observables():
    mat = seed_material()  # alpha = 0.158 K_N, transverse gap (1.94, 2.73) omega*
    runs = []
    for w in (1.0, 2.2):  # near and inside the gap, where the observables depend on alpha
        model = Model1D(mat, 20.0, n_per_slice=default_resolution(mat, w, 1))
        runs.append(run_waves(model, "S", w, amplitude=1e-6)[0])
    moduli = {"C11": mat.C11, "G": mat.G, "alpha": 0.03, "rho": mat.rho, "J": mat.J}
    fit = WaveObservableFit(grid=np.geomspace(0.02, 1.0, 6), polarizations=("S",)).compute(runs, moduli)
    # arrival times are read on recorded frames: the misfit is rugged on the 10 % scale
    assert abs(fit.alpha / mat.alpha - 1) < 0.1, fit.scan
    assert not fit.on_edge
    far = [s["misfit"] for s in fit.scan if abs(np.log(s["alpha"] / mat.alpha)) > np.log(2)]
    assert min(far) > 20 * max(fit.misfit, 1e-6)
