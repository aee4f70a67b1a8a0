"""The floating-point freedoms the compiled models are built with (numba's ``fastmath`` flags).

LLVM may fuse multiply-adds ("contract"), reorder sums ("reassoc"), turn a division into a
multiplication by a reciprocal ("arcp"), ignore the sign of zero ("nsz") and use approximate
library functions where they exist ("afn"). These change results at round-off level only and took
about 18 % off the paper grid's time (benchmarks/bench_feather.py). "nnan" and "ninf" are left
out on purpose: the kernels test their states with isfinite to report a diverged run, which those
two flags would let the compiler remove.
"""

#: numba's ``fastmath=`` for every compiled model kernel.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}  # a set: numba takes no frozenset
