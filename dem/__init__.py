"""powderwaves.dem: 2D DEM of weakly cohesive polydisperse disks (Numba).

Reduced units throughout: d_max = 1, mass of a d_max disk = 1 (2D density 4/π), F0 = 1,
time t0 = 1/ω* with ω* = √(K_n/m). Stiffnesses in F0/d_max, moduli in K_N, velocities
in d_max ω*.
"""
__all__ = ["io"]
