"""Normal and Cauchy draws: ``Generator.normal`` / ``standard_cauchy``'s numbers, compiled.

numpy draws a standard normal by the ziggurat of Marsaglia and Tsang (2000) over 256
layers: one 64-bit output r gives the layer i = r & 255, the sign (bit 8) and a 52-bit
magnitude m (bits 9..60); x = m w_i is returned when m < k_i (99.3 % of the draws), else
the layer's wedge is tested with one more double, or, in layer 0, the tail beyond r_0 is
sampled by Marsaglia's exponential pair. ``normal(loc, scale)`` is loc + scale z, and a
standard Cauchy is z_1 / z_2, drawn in that order. The layer tables (k_i, w_i, f_i) are
numpy's; numba carries the same ones for its own ``Generator`` support and they are read
from there, not copied here. A check at first use (``compiled``) draws a few thousand
normals both ways and keeps numpy's own calls if any differs.

Why: the success-history DEs draw N normals and N Cauchy variates a generation, with a
location per individual, and numpy's broadcasting call costs 15-20 us for N = 500, most of
it per-element overhead; this costs 3-4 us. Every draw steps the same PCG64 state in place
(``uniform.stream``), so the stream and the state after it are numpy's.
"""

from __future__ import annotations

import numpy as np

from uavbench.algorithms.uniform import next64, next_double, stream
from uavbench.jit import njit

try:  # numpy's ziggurat tables, as numba ships them for its Generator support
    from numba.np.random._constants import fi_double as _FI
    from numba.np.random._constants import ki_double as _KI
    from numba.np.random._constants import wi_double as _WI
    from numba.np.random._constants import ziggurat_nor_inv_r as _INV_R
    from numba.np.random._constants import ziggurat_nor_r as _R
    TABLES = True
except ImportError:  # another numba: numpy's own calls
    _FI = _WI = np.zeros(256)
    _KI = np.zeros(256, dtype=np.uint64)
    _INV_R = _R = 0.0
    TABLES = False

_LAYER, _MAGNITUDE = np.uint64(0xFF), np.uint64(0x000FFFFFFFFFFFFF)
# the sign bit's factor: x times -1.0 is exactly -x, and a load in place of a branch on a
# random bit (mispredicted half the time) draws 10,000 normals in 3.9 against 8.5 ns each
# (the 2-core AMD VM)
_SIGN = np.array([1.0, -1.0])


@njit(cache=True, inline="always")
def ziggurat(words):
    """One standard normal, numpy's ziggurat (``random_standard_normal``) step for step."""
    while True:
        r = next64(words)
        layer = np.int64(r & _LAYER)
        r = r >> np.uint64(8)
        magnitude = (r >> np.uint64(1)) & _MAGNITUDE
        x = np.float64(magnitude) * _WI[layer]
        x = x * _SIGN[np.int64(r & np.uint64(1))]  # bit 8 set: -x (``_SIGN``)
        if magnitude < _KI[layer]:  # inside the layer's rectangle
            return x
        if layer == 0:  # the tail beyond r_0: Marsaglia's exponential pair (1 - U, no log 0)
            while True:
                xx = -_INV_R * np.log1p(-next_double(words))
                yy = -np.log1p(-next_double(words))
                if yy + yy > xx * xx:
                    tail = _R + xx
                    return -tail if (magnitude >> np.uint64(8)) & np.uint64(1) else tail
        elif (_FI[layer - 1] - _FI[layer]) * next_double(words) + _FI[layer] < \
                np.exp(-0.5 * x * x):  # under the density in the layer's wedge
            return x


@njit(cache=True)
def normal_kernel(out, loc, scale, words):
    """out[i] = loc[i] + scale z_i: ``rng.normal(loc, scale)`` for a 1-D loc."""
    for i in range(out.shape[0]):
        out[i] = loc[i] + scale * ziggurat(words)


@njit(cache=True)
def standard_normal_kernel(out, words):
    """out[i] = z_i in order: ``rng.standard_normal(out.shape)`` of a flat array."""
    for i in range(out.shape[0]):
        out[i] = ziggurat(words)


@njit(cache=True, inline="always")
def cauchy(words):
    """One standard Cauchy variate z_1 / z_2, the numerator drawn first (numpy's order)."""
    top = ziggurat(words)
    return top / ziggurat(words)


@njit(cache=True)
def cauchy_kernel(out, words):
    """out[i] = ``cauchy`` in turn: ``rng.standard_cauchy(out.shape)`` of a flat array."""
    for i in range(out.shape[0]):
        out[i] = cauchy(words)


_CHECKED: list[bool] = []


def compiled() -> bool:
    """Whether the compiled draws are numpy's here: checked once per process on 4,000
    normals and 1,000 Cauchy variates from a fixed seed (a numba without numpy's tables,
    or other tables, keeps numpy's own calls)."""
    if not _CHECKED:
        ok = TABLES
        if ok:
            ours, numpys = np.random.default_rng(20261215), np.random.default_rng(20261215)
            found = stream(ours)
            if found is None:
                ok = False
            else:
                z, c = np.empty(4000), np.empty(1000)
                standard_normal_kernel(z, found[0])
                cauchy_kernel(c, found[0])
                ok = np.array_equal(z, numpys.standard_normal(4000)) and \
                    np.array_equal(c, numpys.standard_cauchy(1000)) and \
                    ours.bit_generator.state == numpys.bit_generator.state
        _CHECKED.append(ok)
    return _CHECKED[0]


def normal(rng: np.random.Generator, loc: np.ndarray, scale: float) -> np.ndarray:
    """``rng.normal(loc, scale)`` for a 1-D float array loc and a scalar scale >= 0: the same
    array and state after it."""
    loc = np.asarray(loc)
    found = stream(rng) if loc.ndim == 1 and loc.dtype == np.float64 and scale >= 0 and \
        compiled() else None
    if found is None:
        return rng.normal(loc, scale)
    out = np.empty(loc.shape[0])
    normal_kernel(out, loc, float(scale), found[0])
    return out


def standard_normal(rng: np.random.Generator, shape: int | tuple[int, ...]) -> np.ndarray:
    """``rng.standard_normal(shape)``: the same float64 array and state after it."""
    return _filled(rng, shape, standard_normal_kernel, rng.standard_normal)


def standard_cauchy(rng: np.random.Generator, shape: int | tuple[int, ...]) -> np.ndarray:
    """``rng.standard_cauchy(shape)``: the same float64 array and state after it."""
    return _filled(rng, shape, cauchy_kernel, rng.standard_cauchy)


def _filled(rng: np.random.Generator, shape: int | tuple[int, ...], kernel,
            numpys) -> np.ndarray:
    """An array of ``shape`` filled in order by ``kernel`` on rng's words, or numpy's call."""
    found = stream(rng) if compiled() else None
    if found is None:
        return numpys(shape)
    out = np.empty(shape)
    kernel(out.reshape(-1), found[0])
    return out
