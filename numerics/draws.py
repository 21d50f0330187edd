"""The off switch (``UAVBENCH_KERNELS``) and the self-check of compiled draws."""

from __future__ import annotations

import os
import warnings

import numpy as np

ENV = "UAVBENCH_KERNELS"
OFF = ("off", "0", "false", "no")
SEED = 20261225  # the self-check's fixed state

_AGREE: list[bool] = []  # the self-check's verdict, once per process


def kernels_enabled() -> bool:
    """False when ``UAVBENCH_KERNELS`` is off/0/false/no: plain numpy everywhere."""
    return os.environ.get(ENV, "").strip().lower() not in OFF


def numpy_draws(rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """The self-check's block, drawn by numpy: the calls the fused loops make."""
    return (rng.random((2, 3, 7)), rng.integers(0, 497, size=9), rng.standard_normal(9),
            rng.standard_cauchy(5), rng.normal(np.arange(7) * 0.125, 0.1))


def compiled_draws(rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """The same block drawn inside ``@njit`` through numba's ``Generator`` support."""
    from uavbench.numerics.probe import probe  # numba loads on first use

    return probe(rng)


def draws_agree() -> bool:
    """Whether compiled draws are numpy's here: checked once per process (microseconds
    once compiled); on a mismatch one warning line, and False (use numpy's path)."""
    if not _AGREE:
        ours, numpys = np.random.default_rng(SEED), np.random.default_rng(SEED)
        try:
            same = all(np.array_equal(a, b) for a, b in
                       zip(compiled_draws(ours), numpy_draws(numpys), strict=True))
            same = same and ours.bit_generator.state == numpys.bit_generator.state
            reason = "they differ"
        except Exception as error:  # numba cannot compile the draws: numpy's path
            same, reason = False, f"{type(error).__name__}: {error}"
        if not same:
            warnings.warn(f"uavbench: numba's compiled draws are not numpy's on this install "
                          f"({reason}); the fused loops are off, runs take numpy's path",
                          RuntimeWarning, stacklevel=2)
        _AGREE.append(same)
    return _AGREE[0]
