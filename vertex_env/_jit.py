"""The one way kernels are compiled: cached on disk, NumPy's float error model (no
ZeroDivisionError branch on every division, which costs a third of the step), no fastmath
(results stay bit-reproducible).

- ``kernel``: a serial kernel;
- ``inline_kernel``: a per-element helper, inlined into its caller (numba IR inlining);
- ``parallel_kernel``: a kernel whose ``prange`` loops run on numba's threads (``parallel.py``
  for the passes over one tissue, ``batch.py`` over replicas);
- ``out_of_line()``: called first in a hot pass kernel, keeps it a function of its own.
"""
from numba import njit, types
from numba.extending import intrinsic

kernel = njit(cache=True, error_model="numpy")
inline_kernel = njit(cache=True, error_model="numpy", inline="always")
parallel_kernel = njit(cache=True, parallel=True, error_model="numpy")


@intrinsic
def out_of_line(typingctx):
    """Mark the kernel that calls this (first statement of a ``kernel``, never of an
    ``inline_kernel``) as never inlined by LLVM. Numba links every kernel's LLVM code into its
    callers, and LLVM inlines the small ones: the junction loop of the geometry pass
    (``geometry.junction_block``) ended up inside the step loop (``stepper.advance``), a
    function with hundreds of live values (the state tuples' arrays), where it lost loop
    invariants to the stack and its speed changed with whatever else the step loop held.
    Compiled on its own it keeps them in registers (full scene, 5% faster at 16x16 and
    32x32). Used sparingly: an opaque call keeps LLVM from pruning the reference counts of
    the tuples the inlined layers around it copy (``compose.junction_forces`` out of line as
    well added 90 reference-count updates per step and was no faster at 32x32, slower at
    16x16). Emits no code; the results are unchanged."""
    def codegen(context, builder, signature, args):
        builder.function.attributes.add("noinline")
        return context.get_dummy_value()
    return types.none(), codegen
