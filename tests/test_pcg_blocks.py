"""The long fill's loops (``algorithms/pcg_blocks.py``: AVX-512 IFMA blocks, numba's vector
lanes, two scalar chains): numpy's doubles and state, whichever loop this CPU takes, and
each of the others where the environment asks for it."""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys

import llvmlite.binding as ll
import numpy as np
import pytest

from uavbench.algorithms import pcg_blocks
from uavbench.algorithms.uniform import _fill_lanes, _fill_pairs, _state_words, uniform

SIZES = (64, 65, 95, 2048, 2049, 4127, 30_000, 30_001, 100_003)


def _same_as_numpy(seeds: range) -> int:
    """How many (seed, size) pairs differ from ``rng.random``, in the doubles or the state."""
    wrong = 0
    for seed in seeds:
        for n in SIZES:
            ours, numpys = np.random.default_rng(seed), np.random.default_rng(seed)
            ours.random(seed % 5)  # states other than a fresh seed's
            numpys.random(seed % 5)
            same = np.array_equal(uniform(ours, n), numpys.random(n))
            wrong += not (same and ours.bit_generator.state == numpys.bit_generator.state)
    return wrong


def test_the_fill_is_numpys_with_the_loop_this_cpu_takes():
    assert _same_as_numpy(range(12)) == 0


@pytest.mark.parametrize("asked, taken", [("numba", pcg_blocks.LANES_KIND),
                                          ("lanes", pcg_blocks.LANES_KIND),
                                          ("pairs", pcg_blocks.PAIRS)])
def test_the_loop_the_environment_asks_for(asked, taken):
    # a fresh process reads UAVBENCH_FILL at import: kind() is the asked loop's, which fills
    code = ("import numpy as np\n"
            "from uavbench.algorithms import pcg_blocks\n"
            "from uavbench.algorithms.uniform import uniform\n"
            "wrong = 0\n"
            "for seed in range(12, 18):\n"
            f"    for n in {SIZES!r}:\n"
            "        a, b = np.random.default_rng(seed), np.random.default_rng(seed)\n"
            "        same = np.array_equal(uniform(a, n), b.random(n))\n"
            "        wrong += not (same and a.bit_generator.state == b.bit_generator.state)\n"
            "print(pcg_blocks.ACTIVE, pcg_blocks.CHOICE, wrong)\n")
    env = {**os.environ, "UAVBENCH_FILL": asked}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, check=True)
    assert done.stdout.split() == ["False", str(taken), "0"]


@pytest.mark.parametrize("n", [2, 3, 4, 5, 64, 65, 2049, 30_001])
def test_the_two_chains_are_numpys_stream(n):
    # called directly, whichever loop this CPU takes: odd counts end one step after chain 2
    for seed in range(4):
        rng, numpys = np.random.default_rng(seed), np.random.default_rng(seed)
        rng.random(seed)
        numpys.random(seed)
        out = np.full(2 * n, -1.0)
        _fill_pairs(out[::2], _state_words(rng.bit_generator))
        assert np.array_equal(out[::2], numpys.random(n))
        assert np.all(out[1::2] == -1.0)
        assert rng.bit_generator.state == numpys.bit_generator.state


def test_the_cpus_choice(monkeypatch):
    monkeypatch.delenv("UAVBENCH_FILL", raising=False)
    ifma, plain = "+avx2,+avx512f,+avx512ifma,+fma", "+avx2,+fma"
    assert pcg_blocks.choice(ifma, "znver4") == pcg_blocks.IFMA
    assert pcg_blocks.choice(plain, "znver2") == pcg_blocks.PAIRS
    assert pcg_blocks.choice(plain, "znver1") == pcg_blocks.PAIRS
    assert pcg_blocks.choice(plain, "skylake") == pcg_blocks.LANES_KIND
    assert pcg_blocks.choice(plain, "znver3") == pcg_blocks.LANES_KIND


def test_the_environment_overrides_the_cpus_choice(monkeypatch):
    ifma = "+avx2,+avx512f,+avx512ifma,+fma"
    monkeypatch.setenv("UAVBENCH_FILL", "pairs")
    assert pcg_blocks.choice(ifma, "icelake-server") == pcg_blocks.PAIRS
    monkeypatch.setenv("UAVBENCH_FILL", "lanes")
    assert pcg_blocks.choice(ifma, "znver2") == pcg_blocks.LANES_KIND


def test_an_unknown_fill_is_named_and_the_cpus_choice_fills(monkeypatch, capsys):
    monkeypatch.setenv("UAVBENCH_FILL", "pair")
    assert pcg_blocks.choice("+avx2,+avx512f,+avx512ifma", "znver2") == pcg_blocks.IFMA
    assert pcg_blocks.choice("+avx2", "znver2") == pcg_blocks.PAIRS
    said = capsys.readouterr().err.splitlines()
    assert said == ["uavbench: UAVBENCH_FILL='pair' is not one of numba, lanes, pairs; the "
                    "CPU's choice fills"] * 2


def test_a_strided_output_takes_numbas_loop():
    # the IFMA loop stores whole vectors: a view with gaps is filled element by element
    rng, numpys = np.random.default_rng(3), np.random.default_rng(3)
    words = _state_words(rng.bit_generator)
    buffer = np.full(2 * 4096, -1.0)
    _fill_lanes(buffer[::2], words)
    assert np.array_equal(buffer[::2], numpys.random(4096))
    assert np.all(buffer[1::2] == -1.0)  # nothing written between
    assert rng.bit_generator.state == numpys.bit_generator.state


@pytest.mark.skipif(not pcg_blocks.ACTIVE, reason="this CPU has no AVX-512 IFMA")
def test_the_ifma_blocks_step_every_chain_as_the_lcg_does():
    # called directly: blocks 1 .. count - 1 of 32 chains, and the chains' last states
    fill = ctypes.CFUNCTYPE(None, *[ctypes.c_int64] * 4, *[ctypes.c_uint64] * 4)(
        ctypes.cast(ll.address_of_symbol(pcg_blocks.NAME), ctypes.c_void_p).value)
    a, mask, lanes = (2549297995355413924 << 64) + 4865540595714422341, (1 << 128) - 1, 32
    inc = (0x5851F42D4C957F2D << 64) | 0x14057B7EF767814F  # an odd increment
    states = [(0xDA3E39CB94B95BDB << 64) + 12345]
    for _ in range(lanes - 1):
        states.append((a * states[-1] + inc) & mask)
    hi = np.array([s >> 64 for s in states], dtype=np.uint64)
    lo = np.array([s & ((1 << 64) - 1) for s in states], dtype=np.uint64)
    step_a = pow(a, lanes, 1 << 128)
    step_c = (inc * sum(pow(a, k, 1 << 128) for k in range(lanes))) & mask
    count, out = 7, np.full(7 * lanes, -1.0)
    fill(out.ctypes.data, count, hi.ctypes.data, lo.ctypes.data, step_a >> 64,
         step_a & ((1 << 64) - 1), step_c >> 64, step_c & ((1 << 64) - 1))
    single = states[0]  # a^L, c_L: L single steps of the LCG
    for _ in range(lanes):
        single = (a * single + inc) & mask
    assert single == (step_a * states[0] + step_c) & mask
    expected, chain = [], list(states)
    for _ in range(1, count):
        chain = [(step_a * s + step_c) & mask for s in chain]
        for s in chain:  # XSL-RR, then numpy's double
            h, low = s >> 64, s & ((1 << 64) - 1)
            v, rot = h ^ low, h >> 58
            x = ((v >> rot) | (v << ((64 - rot) & 63))) & ((1 << 64) - 1)
            expected.append((x >> 11) * 2.0 ** -53)
    assert np.all(out[:lanes] == -1.0)  # block 0 is the caller's
    assert np.array_equal(out[lanes:], np.array(expected))
    assert [(int(h) << 64) | int(low) for h, low in zip(hi, lo, strict=True)] == chain


def test_the_cpu_check_and_the_ir(monkeypatch):
    monkeypatch.delenv("UAVBENCH_FILL", raising=False)
    assert pcg_blocks.supported("+avx2,+avx512f,+avx512ifma,+fma")
    assert not pcg_blocks.supported("+avx2,+avx512f,-avx512ifma")
    assert not pcg_blocks.supported("+avx2,+fma")
    ifma, plain = pcg_blocks.module_ir(pcg_blocks.IFMA), pcg_blocks.module_ir(0)
    pairs = pcg_blocks.module_ir(pcg_blocks.PAIRS)
    assert "vpmadd52l" in ifma and "vpmadd52h" in ifma and '"prefer-vector-width"="512"' in ifma
    assert "vpmadd52" not in plain and "ret i64 0" in plain
    assert "vpmadd52" not in pairs and "ret i64 2" in pairs
    for text in (ifma, plain, pairs):
        ll.parse_assembly(text).verify()


def test_a_cpu_whose_features_llvm_cannot_read_takes_numbas_loop(monkeypatch):
    def unreadable():
        raise RuntimeError("failed to get host cpu features")

    monkeypatch.setattr(ll, "get_host_cpu_features", unreadable)
    assert not pcg_blocks.supported()
    assert pcg_blocks._machine() is not None  # the plain module still compiles


def test_the_environment_turns_the_loop_off(monkeypatch):
    monkeypatch.setenv("UAVBENCH_FILL", "numba")
    assert not pcg_blocks.supported("+avx512f,+avx512ifma")
