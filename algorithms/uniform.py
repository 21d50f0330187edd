"""Uniform draws in [0, 1): ``Generator.random``'s numbers, drawn faster for numpy's PCG64.

``uniform(rng, shape)`` returns exactly ``rng.random(shape)`` and leaves ``rng`` in exactly
the state that call leaves it in. For PCG64 (every run's generator, ``default_rng``) it
computes the same stream itself, in a compiled loop: numpy steps one 128-bit LCG,
s_{j+1} = a s_j + c (mod 2^128), and turns each new state into a double; here the stream is
split into four interleaved chains, s_{j+4} = a^4 s_j + c (a^3 + a^2 + a + 1), whose
multiplications do not wait for one another. The arithmetic is exact (integers mod 2^128),
so the numbers are the same; drawing 30,000 takes about 1.5x less time than numpy's loop.
Fills of 64 or more take the loop ``pcg_blocks.choice`` picks for this CPU: 32 vector
lanes (``_fill_lanes``, with AVX-512 IFMA blocks where the CPU has them) or two scalar
chains (``_fill_pairs``), the same numbers either way.

The PCG64 details (O'Neill 2014; numpy's ``random/src/pcg64``): multiplier
a = 2549297995355413924 * 2^64 + 4865540595714422341, output XSL-RR
rotr64(hi(s) ^ lo(s), s >> 122) of the state after the step, and the double
(x >> 11) * 2^-53. Any other bit generator, and small draws, go to ``rng.random``.
The state is read and written where numpy keeps it (``_state_words``), not through the
``state`` dict, whose round trip cost about a quarter of a 15,000-draw call.

``integers(rng, high, size)`` is ``rng.integers(0, high, size=size)`` the same way: numpy's
32-bit path for high <= 2^32 - 1 (Lemire's multiply-and-reject on ``next32``, which halves
64-bit outputs through numpy's own 32-bit cache, ``stream``), compiled. It costs 1.4 against
numpy's 5.1 us for 500 draws, most of numpy's being its call; the optimizers draw a few such
vectors every iteration.
"""

from __future__ import annotations

import ctypes

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from uavbench.algorithms.pcg_blocks import IFMA, LANES, PAIRS
from uavbench.algorithms.pcg_blocks import blocks as ifma_blocks
from uavbench.algorithms.pcg_blocks import kind as fill_kind
from uavbench.jit import njit

MULTIPLIER = (2549297995355413924 << 64) + 4865540595714422341
MASK = (1 << 128) - 1
A4 = pow(MULTIPLIER, 4, 1 << 128)                                       # a^4
G4 = (1 + MULTIPLIER + MULTIPLIER ** 2 + MULTIPLIER ** 3) & MASK        # c4 = c G4
SMALL = 2048  # fewer draws than this: numpy's own call is as fast as the state round trip


@intrinsic
def _mul_add(typingctx, a_hi, a_lo, b_hi, b_lo, c_hi, c_lo):
    """(a * b + c) mod 2^128 on (hi, lo) uint64 pairs, in LLVM's native 128-bit integers."""
    u64 = types.uint64
    if not all(t == u64 for t in (a_hi, a_lo, b_hi, b_lo, c_hi, c_lo)):
        return None
    signature = types.UniTuple(u64, 2)(u64, u64, u64, u64, u64, u64)

    def codegen(context, builder, sig, args):
        i128, i64 = ir.IntType(128), ir.IntType(64)
        shift = ir.Constant(i128, 64)

        def wide(hi, lo):
            return builder.or_(builder.shl(builder.zext(hi, i128), shift), builder.zext(lo, i128))

        a, b, c = wide(args[0], args[1]), wide(args[2], args[3]), wide(args[4], args[5])
        r = builder.add(builder.mul(a, b), c)
        hi, lo = builder.trunc(builder.lshr(r, shift), i64), builder.trunc(r, i64)
        return context.make_tuple(builder, sig.return_type, (hi, lo))

    return signature, codegen


@njit(cache=True, inline="always")
def _xsl_rr(hi, lo):
    """PCG64's 64-bit XSL-RR output of state (hi, lo): rotr64(hi ^ lo, hi >> 58)."""
    v = hi ^ lo
    rot = hi >> np.uint64(58)
    return (v >> rot) | (v << ((np.uint64(64) - rot) & np.uint64(63)))


@njit(cache=True, inline="always")
def _double(hi, lo):
    """PCG64's XSL-RR output of state (hi, lo), as numpy's next_double: (x >> 11) 2^-53."""
    x = _xsl_rr(hi, lo)
    # x >> 11 < 2^53 converts exactly through int64 (a cheaper instruction than from uint64)
    return np.float64(np.int64(x >> np.uint64(11))) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def _fill(out, s_hi, s_lo, a_hi, a_lo, c_hi, c_lo, a4_hi, a4_lo, c4_hi, c4_lo):
    """out[j] = the double of s_{j+1}; returns s_n. Four chains once four states are known."""
    n = out.shape[0]
    head = min(n, 4)
    h0, l0 = s_hi, s_lo
    states = np.empty((4, 2), np.uint64)
    for j in range(head):  # s_1 .. s_4 one step at a time, as numpy does
        h0, l0 = _mul_add(h0, l0, a_hi, a_lo, c_hi, c_lo)
        states[j, 0], states[j, 1] = h0, l0
        out[j] = _double(h0, l0)
    if n <= 4:
        return h0, l0
    h1, l1 = states[0, 0], states[0, 1]
    h2, l2 = states[1, 0], states[1, 1]
    h3, l3 = states[2, 0], states[2, 1]
    h4, l4 = states[3, 0], states[3, 1]
    j = 4
    while j + 4 <= n:  # s_{j+4} = a^4 s_j + c4, four independent chains
        h1, l1 = _mul_add(h1, l1, a4_hi, a4_lo, c4_hi, c4_lo)
        h2, l2 = _mul_add(h2, l2, a4_hi, a4_lo, c4_hi, c4_lo)
        h3, l3 = _mul_add(h3, l3, a4_hi, a4_lo, c4_hi, c4_lo)
        h4, l4 = _mul_add(h4, l4, a4_hi, a4_lo, c4_hi, c4_lo)
        out[j], out[j + 1] = _double(h1, l1), _double(h2, l2)
        out[j + 2], out[j + 3] = _double(h3, l3), _double(h4, l4)
        j += 4
    last_h, last_l = h4, l4
    while j < n:  # the tail, one step at a time from the newest state
        last_h, last_l = _mul_add(last_h, last_l, a_hi, a_lo, c_hi, c_lo)
        out[j] = _double(last_h, last_l)
        j += 1
    return last_h, last_l


def _split(value: int) -> tuple[np.uint64, np.uint64]:
    return np.uint64(value >> 64), np.uint64(value & ((1 << 64) - 1))


_CONSTANTS = (_split(MULTIPLIER), _split(A4))
_A_HI, _A_LO = _CONSTANTS[0]
_A4_HI, _A4_LO = _CONSTANTS[1]
_G4_HI, _G4_LO = _split(G4)


# LANES (pcg_blocks): chains of the long fills, s_{j+L} = a^L s_j + c (a^(L-1) + ... + 1)
_AL_HI, _AL_LO = _split(pow(MULTIPLIER, LANES, 1 << 128))
_GL_HI, _GL_LO = _split(sum(pow(MULTIPLIER, k, 1 << 128) for k in range(LANES)) & MASK)
_A2_HI, _A2_LO = _split(pow(MULTIPLIER, 2, 1 << 128))  # two chains: a^2, c (a + 1)
_G2_HI, _G2_LO = _split((MULTIPLIER + 1) & MASK)
_M32, _S32 = np.uint64(0xFFFFFFFF), np.uint64(32)  # the low-half mask, the half shift
_AL0, _AL1 = _AL_LO & _M32, _AL_LO >> _S32
# the exponents of 0.5 and 2^31: a 32-bit integer under 2^52 in the mantissa reads as
# 0.5 + m 2^-53 or 2^31 + m 2^-21 (_lane_double)
_HALF, _TWO31, _BIAS = np.uint64(0x3FE0000000000000), np.uint64(0x41E0000000000000), \
    2.0 ** 31 + 0.5


@intrinsic
def _bits(typingctx, x):
    """The float64 whose bits are the uint64 x (a bit cast, no conversion)."""
    if x != types.uint64:
        return None

    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.uint64), codegen


@njit(cache=True, inline="always")
def _lane_double(hi, lo):
    """``_double`` in operations that have vector instructions without AVX-512 (a 64-bit
    integer to double has none, and the compiler converts lane by lane): m = x >> 11 < 2^53
    in two halves of the mantissa, (2^31 + hi(m) 2^-21 - 2^31 - 0.5) + (0.5 + lo(m) 2^-53),
    where every operation is exact, so the double is m 2^-53, as ``_double``'s."""
    m = _xsl_rr(hi, lo) >> np.uint64(11)
    return (_bits(_TWO31 | (m >> _S32)) - _BIAS) + _bits(_HALF | (m & _M32))


@njit(cache=True)
def _fill_lanes(out, words):
    """``_fill`` for n >= LANES draws on the state words, in place, with LANES chains whose
    steps the compiler turns into vector instructions: a 64 x 64 -> 128-bit product has no
    vector instruction, so its upper half is formed from four 32-bit products, which do,
    and its lower half from the same four; the carry is an exact integer operation too, and
    the double is formed as ``_lane_double`` (x 1.2 faster than four chains for 30,000
    doubles on the Intel VM). On a CPU with AVX-512 IFMA the blocks after the first are
    ``pcg_blocks``' loop instead (the same states and doubles)."""
    n = out.shape[0]
    hi, lo = np.empty(LANES, np.uint64), np.empty(LANES, np.uint64)
    h, l = words[1], words[0]
    for j in range(LANES):  # s_1 .. s_L one step at a time, as numpy does
        h, l = _mul_add(h, l, _A_HI, _A_LO, words[3], words[2])
        hi[j], lo[j] = h, l
        out[j] = _double(h, l)
    zero = np.uint64(0)
    cl_hi, cl_lo = _mul_add(words[3], words[2], _GL_HI, _GL_LO, zero, zero)  # c G_L
    blocks = n // LANES
    ifma = fill_kind() == IFMA and out.strides[0] == 8  # the blocks in AVX-512 IFMA, apart
    if ifma:
        ifma_blocks(out.ctypes.data, blocks, hi.ctypes.data, lo.ctypes.data, _AL_HI, _AL_LO,
                    cl_hi, cl_lo)
    for b in range(1, 1 if ifma else blocks):
        base = b * LANES
        for j in range(LANES):  # s <- a^L s + c G_L (mod 2^128) in every chain
            s_hi, s_lo = hi[j], lo[j]
            x0, x1 = s_lo & _M32, s_lo >> _S32
            p00, p01, p10, p11 = x0 * _AL0, x0 * _AL1, x1 * _AL0, x1 * _AL1
            middle = (p00 >> _S32) + (p01 & _M32) + (p10 & _M32)
            upper = p11 + (p01 >> _S32) + (p10 >> _S32) + (middle >> _S32)  # of s_lo a_lo
            new_lo = ((p00 & _M32) | (middle << _S32)) + cl_lo  # its lower half, + c's
            carry = np.uint64(1) if new_lo < cl_lo else zero
            new_hi = upper + s_lo * _AL_HI + s_hi * _AL_LO + cl_hi + carry
            hi[j], lo[j] = new_hi, new_lo
            out[base + j] = _lane_double(new_hi, new_lo)
    h, l = hi[LANES - 1], lo[LANES - 1]  # s_{blocks L}, then the tail one step at a time
    for j in range(blocks * LANES, n):
        h, l = _mul_add(h, l, _A_HI, _A_LO, words[3], words[2])
        out[j] = _double(h, l)
    words[1], words[0] = h, l


@njit(cache=True)
def _fill_pairs(out, words):
    """``_fill`` for n >= 2 draws on the state words, in place, in two chains,
    s_{j+2} = a^2 s_j + c (a + 1), each step LLVM's native 128-bit product (one 64 x 64 ->
    128-bit and two 64-bit scalar multiplies) and each double ``_double``'s: the fill where
    the scalar multiplier outruns the vector lanes (``pcg_blocks.choice``)."""
    n = out.shape[0]
    c_hi, c_lo, zero = words[3], words[2], np.uint64(0)
    h1, l1 = _mul_add(words[1], words[0], _A_HI, _A_LO, c_hi, c_lo)  # s_1, s_2 as numpy
    h2, l2 = _mul_add(h1, l1, _A_HI, _A_LO, c_hi, c_lo)
    c2_hi, c2_lo = _mul_add(c_hi, c_lo, _G2_HI, _G2_LO, zero, zero)  # c (a + 1)
    out[0], out[1] = _double(h1, l1), _double(h2, l2)
    for j in range(1, n // 2):  # s_{2j+1}, s_{2j+2}: the chains do not wait for each other
        h1, l1 = _mul_add(h1, l1, _A2_HI, _A2_LO, c2_hi, c2_lo)
        h2, l2 = _mul_add(h2, l2, _A2_HI, _A2_LO, c2_hi, c2_lo)
        out[2 * j], out[2 * j + 1] = _double(h1, l1), _double(h2, l2)
    if n % 2:  # an odd count's last draw, one step from the newest state
        h2, l2 = _mul_add(h2, l2, _A_HI, _A_LO, c_hi, c_lo)
        out[n - 1] = _double(h2, l2)
    words[1], words[0] = h2, l2


@njit(cache=True)
def _fill_words(out, words):
    """``_fill`` on the generator's own state words (state lo, hi, inc lo, hi), in place:
    the long fills in the loop ``pcg_blocks.choice`` took for this CPU."""
    if out.shape[0] >= 2 * LANES:
        if fill_kind() == PAIRS:
            _fill_pairs(out, words)
        else:
            _fill_lanes(out, words)
        return
    zero = np.uint64(0)
    c4_hi, c4_lo = _mul_add(words[3], words[2], _G4_HI, _G4_LO, zero, zero)  # c4 = c G4
    hi, lo = _fill(out, words[1], words[0], _A_HI, _A_LO, words[3], words[2], _A4_HI, _A4_LO,
                   c4_hi, c4_lo)
    words[1], words[0] = hi, lo


_WORDS: dict[int, tuple[np.random.PCG64, np.ndarray | None]] = {}
_STREAMS: dict[int, tuple[np.random.PCG64, tuple[np.ndarray, np.ndarray] | None]] = {}


def _state_words(bit_generator: np.random.PCG64) -> np.ndarray | None:
    """PCG64's 128-bit state and increment where numpy keeps them, as four uint64 words
    (state lo, hi, inc lo, hi), or None if they are not laid out so (checked against
    ``bit_generator.state`` once per generator). Reading and writing them in place skips
    the state dict's round trip (about a quarter of a 15,000-draw call). The last few
    generators are remembered, and kept alive while they are."""
    known = _WORDS.get(id(bit_generator))
    if known is not None and known[0] is bit_generator:
        return known[1]
    words = None
    try:  # numpy's pcg64_state: {pcg64_random_t *pcg_state; ...}; then {state, inc}
        address = ctypes.c_void_p.from_address(bit_generator.ctypes.state_address).value
        view = np.ctypeslib.as_array((ctypes.c_uint64 * 4).from_address(address))
        state = bit_generator.state["state"]
        if ((int(view[1]) << 64) | int(view[0])) == state["state"] and \
                ((int(view[3]) << 64) | int(view[2])) == state["inc"]:
            words = view
    except (AttributeError, TypeError, ValueError):
        words = None
    _remember(_WORDS, bit_generator, words)
    return words


def _remember(cache: dict, bit_generator: np.random.PCG64, value: object) -> None:
    if len(cache) >= 4:
        cache.pop(next(iter(cache)))
    cache[id(bit_generator)] = (bit_generator, value)


def stream(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """(words, buffer) of ``rng``'s PCG64 where numpy keeps them, for compiled draws
    (``next32``, ``below``, ``_fill_words``); None for another bit generator or layout.

    words: ``_state_words``. buffer: numpy's 32-bit cache after them, two uint32
    (``has_uint32``, ``uinteger``; pcg64_state {pcg_state *; int has_uint32; uint32_t
    uinteger}). The buffer's place is checked once per generator by writing a marked state
    through the state dict, reading it here, and putting the state back."""
    bit_generator = rng.bit_generator
    if type(bit_generator) is not np.random.PCG64:
        return None
    known = _STREAMS.get(id(bit_generator))
    if known is not None and known[0] is bit_generator:
        return known[1]
    words, found = _state_words(bit_generator), None
    if words is not None:
        try:
            buffer = np.ctypeslib.as_array((ctypes.c_uint32 * 2).from_address(
                bit_generator.ctypes.state_address + ctypes.sizeof(ctypes.c_void_p)))
            state = bit_generator.state
            bit_generator.state = {**state, "has_uint32": 1, "uinteger": 0x9E3779B9}
            marked = int(buffer[0]) == 1 and int(buffer[1]) == 0x9E3779B9
            bit_generator.state = state
            if marked and int(buffer[0]) == state["has_uint32"] and \
                    int(buffer[1]) == state["uinteger"]:
                found = (words, buffer)
        except (AttributeError, TypeError, ValueError):
            found = None
    _remember(_STREAMS, bit_generator, found)
    return found


@njit(cache=True, inline="always")
def _step(words):
    """s <- a s + c (mod 2^128) on the state words, in place: the new (hi, lo)."""
    hi, lo = _mul_add(words[1], words[0], _A_HI, _A_LO, words[3], words[2])
    words[1], words[0] = hi, lo
    return hi, lo


@njit(cache=True, inline="always")
def next64(words):
    """numpy's pcg64_next64 on the state words: one step, then XSL-RR of the new state."""
    hi, lo = _step(words)
    return _xsl_rr(hi, lo)


@njit(cache=True, inline="always")
def next_double(words):
    """numpy's next_double (``rng.random()``): one step, then ``_double`` of the new state."""
    hi, lo = _step(words)
    return _double(hi, lo)


@njit(cache=True, inline="always")
def next32(words, buffer):
    """numpy's pcg64_next32: the kept upper half of the last 64-bit output if there is one,
    else the lower half of a new output (its upper half kept for the next call)."""
    if buffer[0] != 0:
        buffer[0] = 0
        return np.uint64(buffer[1])
    v = next64(words)
    buffer[0] = 1
    buffer[1] = np.uint32(v >> _S32)
    return v & _M32


@njit(cache=True, inline="always")
def below(words, buffer, high):
    """``rng.integers(0, high)`` for 1 <= high <= 2^32 - 1, as numpy draws it
    (``buffered_bounded_lemire_uint32``, Lemire 2019): m = u32 * high, rejected while its low
    half is under 2^32 mod high; the value is m's upper half. high = 1 draws nothing."""
    if high == 1:
        return 0
    excl = np.uint64(high)
    m = next32(words, buffer) * excl
    leftover = m & _M32
    if leftover < excl:
        threshold = (_M32 - (excl - np.uint64(1))) % excl  # (2^32 - 1 - rng) mod (rng + 1)
        while leftover < threshold:
            m = next32(words, buffer) * excl
            leftover = m & _M32
    return np.int64(m >> _S32)


@njit(cache=True)
def integers_kernel(out, high, words, buffer):
    """out[i] = ``below(high)`` in turn: ``rng.integers(0, high, size=out.shape)``."""
    for i in range(out.shape[0]):
        out[i] = below(words, buffer, high)


@njit(cache=True)
def integers_below_kernel(out, highs, words, buffer):
    """out[i] = ``below(highs[i])`` in turn: ``rng.integers(0, highs)``, one per high."""
    for i in range(out.shape[0]):
        out[i] = below(words, buffer, highs[i])


@njit(cache=True, inline="always")
def interval(words, buffer, top):
    """numpy's random_interval(top) for 0 <= top <= 2^32 - 1: uniform in {0..top}, the next32
    draws masked to the smallest 2^b - 1 >= top, rejected while above top (what
    ``Generator.shuffle`` and ``permutation`` draw)."""
    if top == 0:
        return 0
    mask = np.uint64(top)
    for shift in (1, 2, 4, 8, 16):
        mask |= mask >> np.uint64(shift)
    value = next32(words, buffer) & mask
    while value > np.uint64(top):
        value = next32(words, buffer) & mask
    return np.int64(value)


@njit(cache=True)
def shuffle_kernel(a, words, buffer):
    """numpy's ``Generator.shuffle`` of a 1-D array: for i = n-1 .. 1, swap a[i] and
    a[interval(i)]."""
    for i in range(a.shape[0] - 1, 0, -1):
        j = interval(words, buffer, i)
        a[i], a[j] = a[j], a[i]


LEMIRE_MAX = 0xFFFFFFFF  # highs up to 2^32 - 1 take numpy's 32-bit path, which below follows


def integers(rng: np.random.Generator, high: int, size: int) -> np.ndarray:
    """``rng.integers(0, high, size=size)``: the same int64 array and the same state after
    it, drawn compiled (``below``) for PCG64 and 1 <= high <= 2^32 - 1; numpy itself
    otherwise."""
    found = stream(rng) if 1 <= high <= LEMIRE_MAX else None
    if found is None:
        return rng.integers(0, high, size=size)
    out = np.empty(size, dtype=np.int64)
    integers_kernel(out, high, *found)
    return out


def permutation(rng: np.random.Generator, x: int | np.ndarray) -> np.ndarray:
    """``rng.permutation(x)`` for an int or a 1-D array: the same array and state, shuffled
    compiled (``shuffle_kernel``) for PCG64 and fewer than 2^32 items; numpy itself
    otherwise."""
    a = np.arange(x) if isinstance(x, (int, np.integer)) else np.array(x, copy=True)
    found = stream(rng) if a.ndim == 1 and a.shape[0] <= LEMIRE_MAX and \
        a.dtype.kind in "iuf" else None
    if found is None:
        return rng.permutation(x)
    shuffle_kernel(a, *found)
    return a


def integers_below(rng: np.random.Generator, highs: np.ndarray) -> np.ndarray:
    """``rng.integers(0, highs)`` for a 1-D integer array of highs: the same int64 array and
    state, compiled as ``integers`` is when every high is in 1..2^32 - 1."""
    highs = np.asarray(highs)
    found = stream(rng) if highs.ndim == 1 and highs.dtype.kind in "iu" and highs.size and \
        1 <= highs.min() and highs.max() <= LEMIRE_MAX else None
    if found is None:
        return rng.integers(0, highs)
    out = np.empty(highs.shape[0], dtype=np.int64)
    integers_below_kernel(out, highs.astype(np.int64, copy=False), *found)
    return out


def uniform(rng: np.random.Generator, shape: int | tuple[int, ...]) -> np.ndarray:
    """``rng.random(shape)``: the same float64 array, and ``rng`` left in the same state."""
    out = np.empty(shape, dtype=np.float64)
    bit_generator = rng.bit_generator
    if type(bit_generator) is not np.random.PCG64 or out.size < SMALL:
        rng.random(out=out)
        return out
    words = _state_words(bit_generator)
    if words is not None:
        _fill_words(out.reshape(-1), words)
        return out
    full = bit_generator.state
    state, inc = full["state"]["state"], full["state"]["inc"]
    hi, lo = _fill(out.reshape(-1), *_split(state), *_CONSTANTS[0], *_split(inc),
                   *_CONSTANTS[1], *_split((inc * G4) & MASK))
    full["state"]["state"] = (int(hi) << 64) | int(lo)
    bit_generator.state = full
    return out


@njit(cache=True)
def _box_words(out, lower, upper, words):
    """out (n, D) = lower + (upper - lower) * U, U the stream's next n D doubles in row
    order: numpy's three operations on each element, in its order, in one pass."""
    _fill_words(out.reshape(-1), words)
    n, dim = out.shape
    span = np.empty(dim)
    for d in range(dim):
        span[d] = upper[d] - lower[d]
    for i in range(n):
        for d in range(dim):
            out[i, d] = lower[d] + span[d] * out[i, d]


def uniform_box(rng: np.random.Generator, lower: np.ndarray, upper: np.ndarray,
                n: int) -> np.ndarray:
    """``lower + (upper - lower) * rng.random((n, D))`` for float64 (D,) bounds: the same
    array and generator state, drawn and scaled in one compiled pass for PCG64 (numpy's
    two passes and their temporaries cost about as much as the draws: 20 against 16 us
    for 500 x 30 on the 2-core VM)."""
    dim = lower.shape[0]
    words = _state_words(rng.bit_generator) if type(rng.bit_generator) is np.random.PCG64 \
        and n * dim >= SMALL else None
    if words is None or lower.dtype != np.float64 or upper.dtype != np.float64 or \
            lower.ndim != 1 or upper.shape != lower.shape:
        return lower + (upper - lower) * uniform(rng, (n, dim))
    out = np.empty((n, dim))
    _box_words(out, np.ascontiguousarray(lower), np.ascontiguousarray(upper), words)
    return out


def words_between(before: dict, after: dict) -> int:
    """How many 64-bit outputs numpy's PCG64 drew between two of its ``state`` dicts (the
    stream's distance, O(128)): the least d with s_after = a^d s_before + c (a^(d-1) + ...
    + 1) mod 2^128, found bit by bit, each bit of d fixed by the step a^(2^k) (the LCG
    distance of Brown 1994, "Random number generation with arbitrary strides"). A 32-bit
    draw is half an output; a double, one. The bench counts a run's draws with it."""
    if before.get("bit_generator") != "PCG64" or after.get("bit_generator") != "PCG64":
        raise ValueError("words_between: both states must be PCG64's (bit_generator.state)")
    current, target = before["state"]["state"], after["state"]["state"]
    if before["state"]["inc"] != after["state"]["inc"]:
        raise ValueError("words_between: the states belong to different streams (inc differs)")
    a, c, bit, distance = MULTIPLIER, before["state"]["inc"], 1, 0
    while current != target:
        if (current ^ target) & bit:  # this bit of the distance is 1: step by a^(2^k)
            current = (a * current + c) & MASK
            distance |= bit
        c, a, bit = ((a + 1) * c) & MASK, (a * a) & MASK, bit << 1
    return distance


def uniform_between(rng: np.random.Generator, low: float, high: float,
                    shape: int | tuple[int, ...]) -> np.ndarray:
    """``rng.uniform(low, high, shape)`` for scalar bounds: low + (high - low) u, the same
    float operations as numpy's ``random_uniform`` on the same u."""
    low, high = float(low), float(high)
    if not np.isfinite(high - low):
        return rng.uniform(low, high, shape)  # numpy's own error
    return low + (high - low) * uniform(rng, shape)
