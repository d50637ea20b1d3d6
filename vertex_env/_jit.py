"""The one way kernels are compiled: cached on disk, NumPy's float error model (no
ZeroDivisionError branch on every division, which costs a third of the step), no fastmath
(results stay bit-reproducible).

- ``kernel``: a serial kernel;
- ``inline_kernel``: a per-element helper, inlined into its caller (numba IR inlining);
- ``parallel_kernel``: a kernel whose ``prange`` loops run on numba's threads (``parallel.py``
  for the passes over one tissue, ``batch.py`` over replicas).
"""
from numba import njit

kernel = njit(cache=True, error_model="numpy")
inline_kernel = njit(cache=True, error_model="numpy", inline="always")
parallel_kernel = njit(cache=True, parallel=True, error_model="numpy")
