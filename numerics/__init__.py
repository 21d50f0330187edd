"""What the suite compiles, and the checks that keep compiled numbers numpy's.

- ``kernels_enabled()``: ``UAVBENCH_KERNELS=off`` runs every optimizer and cost in plain
  numpy (the readable reference, slower); anything else, or unset, allows the compiled
  terrain cost and the fused loops (``uavbench.fused``).
- ``draws_agree()``: at the first compiled draw in a process, a short block drawn through
  numba's documented ``numpy.random.Generator`` support is compared with numpy's own draws
  from the same state. On a mismatch (a future numpy or numba) one warning line is printed
  and the compiled loops are not used: numpy's draws, never other numbers.

Only public APIs: numba's ``@njit`` and its ``Generator`` support; no private attribute of
numpy or numba.
"""

from __future__ import annotations

from uavbench.numerics.draws import draws_agree, kernels_enabled

__all__ = ["draws_agree", "kernels_enabled"]
