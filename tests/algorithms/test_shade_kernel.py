"""L-SHADE's and jSO's compiled generation (``algorithms.shade_kernel``) against their numpy
path, bit for bit and state for state: the kernels tier (``-m kernels``)."""

from __future__ import annotations

import numpy as np
import pytest

from uavbench.algorithms import ALGORITHMS, build_params, shade, shade_kernel
from uavbench.algorithms.base import evolve, stable_order
from uavbench.problems import Sphere

pytestmark = pytest.mark.kernels

STATE_FIELDS = ("X", "fitness", "archive", "memory_f", "memory_cr", "cr_terminal", "slot",
                "evaluations", "iteration", "best_x", "best_f", "F", "CR", "deletion_keys")


class Walled:
    """The sphere rounded to whole numbers (many ties), +inf where x_0 > 3 (infeasible rows,
    parents and trials both infinite, infinite improvements)."""

    def __init__(self, dim: int) -> None:
        self.sphere = Sphere(dim=dim)
        self.dim, self.bounds, self.name = dim, self.sphere.bounds, "walled"

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        f = np.round(self.sphere.evaluate(X), 0)
        f[X[:, 0] > 3.0] = np.inf
        return f


def _same_state(a, b) -> None:
    for name in STATE_FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            assert x is not None and y is not None, name
            assert x.dtype == y.dtype and np.array_equal(x, y), name
        else:
            assert x == y, name


def _generations(key, fields, problem, generations, seed, compiled, monkeypatch):
    """Every state after each ask and each tell, driven by hand, and the final rng state."""
    if not compiled:
        monkeypatch.setattr(shade, "compiled", lambda: None)
    algorithm = ALGORITHMS[key]
    params = build_params(key, {"iterations": generations, **fields})
    rng = np.random.default_rng(seed)
    lower, upper = (np.asarray(b, dtype=float) for b in problem.bounds)
    state, X = algorithm.init(params, lower, upper, rng)
    state = algorithm.tell(params, state, X, problem.evaluate(X))
    states = [state]
    for _ in range(generations):
        state, X = algorithm.ask(params, state, rng)
        states.append(state)
        state = algorithm.tell(params, state, X, problem.evaluate(X))
        states.append(state)
    monkeypatch.undo()
    return states, rng.bit_generator.state


@pytest.mark.parametrize(("key", "fields"), [
    ("lshade", {}), ("jso", {}), ("jso", {"p_direction": "increasing"}),
    ("lshade", {"population_size": 12, "archive_rate": 1.4, "memory_size": 2}),
])
@pytest.mark.parametrize("problem", [Sphere(dim=6), Walled(6)], ids=["sphere", "walled"])
def test_the_compiled_generation_is_numpys(monkeypatch, key, fields, problem):
    # LPSR down to N_min, a full archive, jSO's every stage: 40 generations of a small run
    assert shade.compiled() is shade_kernel
    told, told_rng = _generations(key, fields, problem, 40, 5, False, monkeypatch)
    ours, our_rng = _generations(key, fields, problem, 40, 5, True, monkeypatch)
    assert len(ours) == len(told) and told[-1].X.shape[0] == 4
    for a, b in zip(ours, told, strict=True):
        _same_state(a, b)
    assert our_rng == told_rng


def _told_state(rng, n, dim, archived, memory_size=4):
    """A state asked and about to be told: random X, costs with ties and +inf, F, CR (some
    0), a random memory with a terminal entry, its deletion keys."""
    state, _ = shade.initial_state(np.zeros(dim), np.ones(dim), rng, n, memory_size, 0.5, 0.5)
    fitness = rng.integers(0, 4, n).astype(float)
    fitness[rng.random(n) < 0.3] = np.inf
    CR = rng.random(n)
    CR[rng.random(n) < 0.3] = 0.0
    terminal = np.zeros(memory_size, dtype=bool)
    terminal[1] = True
    return evolve(state, X=rng.random((n, dim)), fitness=fitness,
                  archive=rng.random((archived, dim)), memory_f=rng.random(memory_size),
                  memory_cr=rng.random(memory_size), cr_terminal=terminal,
                  slot=int(rng.integers(0, memory_size)), initialised=True,
                  best_f=float(fitness.min()), F=rng.random(n) + 0.01, CR=CR,
                  deletion_keys=rng.random(archived + n), evaluations=n, n_init=2 * n)


@pytest.mark.parametrize("averaged", [False, True])
def test_one_compiled_tell_is_numpys(monkeypatch, averaged):
    # many told states: successes with CR = 0 only, infinite improvements, the terminal slot
    rng = np.random.default_rng(11)
    for _ in range(300):
        n, archived = int(rng.integers(4, 40)), int(rng.integers(0, 60))
        state = _told_state(rng, n, 3, archived)
        U = rng.random((n, 3))
        fitness = rng.integers(0, 4, n).astype(float)
        fitness[rng.random(n) < 0.2] = np.inf
        kw = {"n_min": 4, "archive_rate": float(rng.choice([0.5, 1.0, 2.6])),
              "averaged": averaged, "fixed_last": averaged,
              "max_evaluations": int(rng.choice([2, 4, 8])) * n,
              "iterations": None}
        ours = shade.tell_generation(state, U, fitness, **kw)
        with monkeypatch.context() as patch:
            patch.setattr(shade, "compiled", lambda: None)
            told = shade.tell_generation(state, U, fitness, **kw)
        _same_state(ours, told)


def test_pairwise_sum_is_numpys_sum():
    rng = np.random.default_rng(3)
    for n in [*range(0, 400), 1000, 1023, 1024, 1025, 4099]:
        a = rng.standard_normal(n) * 10.0 ** rng.uniform(-6.0, 6.0, n)
        assert shade_kernel.pairwise_sum(a) == np.sum(a)
    assert shade_kernel.sums_agree()


def test_the_stable_head_is_the_stable_order():
    rng = np.random.default_rng(4)
    for _ in range(200):
        n = int(rng.integers(1, 60))
        values = rng.integers(0, 5, n).astype(float)
        values[rng.random(n) < 0.3] = np.inf
        order = stable_order(values)
        for count in range(n + 1):
            mask = np.zeros(n, dtype=bool)
            mask[order[:count]] = True
            assert np.array_equal(shade_kernel.stable_smallest(values, count), mask)
            assert np.array_equal(shade_kernel.stable_head(values, count), order[:count])
    # long arrays: sorted, reversed, all equal, all infinite, few values, distinct
    for values in (np.arange(3000.0), np.arange(3000.0)[::-1].copy(), np.ones(2000),
                   np.full(1500, np.inf), rng.integers(0, 3, 2500).astype(float),
                   rng.random(2999)):
        order = stable_order(values)
        for count in (1, 2, 17, values.shape[0] // 3, values.shape[0] - 1):
            assert np.array_equal(shade_kernel.stable_head(values, count), order[:count])


def test_kernels_off_takes_numpys_path(monkeypatch):
    monkeypatch.setenv("UAVBENCH_KERNELS", "off")
    assert shade.compiled() is None


def test_a_sum_mismatch_warns_once_and_takes_numpys_path(monkeypatch):
    from uavbench.numerics import pairwise

    monkeypatch.setattr(pairwise, "_SUMS", [])
    monkeypatch.setattr(pairwise, "pairwise_sum", lambda a: np.nextafter(np.sum(a), np.inf))
    with pytest.warns(RuntimeWarning, match="np.sum") as caught:
        assert shade.compiled() is None
        assert shade.compiled() is None
    assert len(caught) == 1
