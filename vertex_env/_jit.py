"""The one way kernels are compiled: cached on disk, NumPy's float error model (no
ZeroDivisionError branch on every division, which costs a third of the step), no fastmath
(results stay bit-reproducible)."""
from numba import njit

kernel = njit(cache=True, error_model="numpy")
inline_kernel = njit(cache=True, error_model="numpy", inline="always")  # for per-element helpers
