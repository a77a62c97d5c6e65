"""Shared fixtures."""
import pytest


@pytest.fixture(scope="module")
def one_thread():
    """Kernels on one thread (the DEM results do not depend on the thread count, see
    test_dem_integrate); on a loaded 2-core machine a second thread waiting at barriers
    makes the suite crawl."""
    import numba

    n = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(n)
