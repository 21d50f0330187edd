"""L-SHADE / jSO compiled steps (algorithms/shade_kernel.py) bit for bit against their numpy
references (shade.trials_reference, shade.tell_generation_reference, np.sum)."""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
import pytest
import yaml
from bits import same_bits, twin_generators

from uavbench.algorithms import jso, lshade, shade
from uavbench.algorithms.base import stable_order
from uavbench.algorithms.shade_kernel import SELECT_FROM, head_in_order, smallest
from uavbench.experiments.runner import Budget, run
from uavbench.paths import configs_dir
from uavbench.problems import Sphere, build_problem


def _same_state(a, b) -> None:
    for f in fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            assert x is not None and y is not None and same_bits(x, y), f.name
        else:
            assert type(x) is type(y) and (x == y or x != x and y != y), f.name


def _costs(rng, n, ties=False, infinite=0.0):
    f = rng.standard_normal(n) * 10.0 ** rng.integers(-3, 4)
    if ties:
        f = np.round(f, 0)
    return np.where(rng.random(n) < infinite, np.inf, f)


def _state(rng, n, dim, archive, memory_size=5, ties=False, infinite=0.0):
    lower = -rng.random(dim) * 5.0
    upper = lower + 0.5 + rng.random(dim) * 5.0
    state, _ = shade.initial_state(lower, upper, rng, n, memory_size, 0.5, 0.5, fixed_value=0.9)
    X = lower + (upper - lower) * rng.random((n, dim))
    A = lower + (upper - lower) * rng.random((archive, dim))
    f = _costs(rng, n, ties, infinite)
    return replace(state, X=X, fitness=f, archive=A, initialised=True,
                   best_f=float(np.min(f)), best_x=X[int(np.argmin(f))],
                   evaluations=int(rng.integers(n, 10 * n)), iteration=int(rng.integers(1, 9)),
                   slot=int(rng.integers(0, memory_size - 1)),
                   memory_f=rng.random(memory_size), memory_cr=rng.random(memory_size),
                   cr_terminal=rng.random(memory_size) < 0.3)


def test_smallest_is_the_head_of_the_stable_order():
    rng = np.random.default_rng(1)
    for trial in range(3000):
        n = int(rng.integers(1, 700))
        count = [1, n, int(rng.integers(0, n + 1))][trial % 3]
        a = rng.random(n)
        if trial % 2:  # ties, signed zeros, infinities
            a = np.round(a * rng.integers(1, 20), 0) * rng.choice([-1.0, 1.0], n)
            a[rng.random(n) < 0.2] = np.inf
        assert same_bits(smallest(a, count), np.sort(stable_order(a)[:count]))


def test_the_pbest_head_is_the_stable_orders_first_rows_either_side_of_select_from():
    rng = np.random.default_rng(2)
    for trial in range(2000):
        n = int(rng.integers(SELECT_FROM - 60, SELECT_FROM + 400)) if trial % 4 else \
            int(rng.integers(2, 80))
        count = [2, n, int(rng.integers(2, n + 1))][trial % 3]
        a = _costs(rng, n, ties=bool(trial % 2), infinite=[0.0, 0.3, 0.95][trial % 3])
        assert same_bits(head_in_order(a, count), stable_order(a)[:count])


@pytest.mark.parametrize("seed", range(30))
def test_compiled_sampling_equals_the_reference(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 600))
    # means near 0 force many redraws of F; CR draws far outside [0, 1] are clipped
    mean = rng.random(n) * [1.0, 0.05, 0.0, 3.0][seed % 4]
    terminal = rng.random(n) < 0.3
    for fast, slow in ((shade.sample_f, shade.sample_f_reference),
                       (lambda g, m: shade.sample_cr(g, m, terminal),
                        lambda g, m: shade.sample_cr_reference(g, m, terminal))):
        a, b = np.random.default_rng(seed + 7), np.random.default_rng(seed + 7)
        assert same_bits(fast(a, mean), slow(b, mean))
        assert a.random() == b.random()  # the same draws consumed


@pytest.mark.parametrize("seed", range(24))
def test_sampling_with_its_draws_compiled_equals_the_reference(seed):
    rng = np.random.default_rng(seed)
    n, size = int(rng.integers(4, 600)), int(rng.integers(1, 8))
    state = _state(rng, n, 3, 0, memory_size=max(size, 2))
    # means near 0 force many redraws of F; CR means outside [0, 1] are clipped
    state = replace(state, memory_f=state.memory_f * [1.0, 0.05, 0.0, 3.0][seed % 4],
                    memory_cr=state.memory_cr * 1.6 - 0.3)
    fast, slow = twin_generators(seed + 7, cached=seed % 2)
    F, CR = shade.sample_parameters(fast, state)
    F_ref, CR_ref = shade.sample_parameters_reference(slow, state)
    assert same_bits(F, F_ref) and same_bits(CR, CR_ref)
    assert fast.bit_generator.state == slow.bit_generator.state  # the same draws consumed


@pytest.mark.parametrize("seed", range(24))
def test_the_generation_with_its_draws_compiled_equals_the_reference(seed):
    rng = np.random.default_rng(seed)
    n, dim = int(rng.integers(4, 80)), int(rng.integers(1, 12))
    state = _state(rng, n, dim, int(rng.integers(0, 3 * n)), ties=seed % 3 == 0,
                   infinite=[0.0, 0.3, 1.0][seed % 3])
    F = rng.random(n) * (1.0 if seed % 2 else 3.0)
    CR = np.where(rng.random(n) < 0.2, 0.0, rng.random(n))
    p = float(rng.random() * 0.5)
    fast, slow = twin_generators(seed + 100, cached=seed % 2)
    U, keys = shade.generation(fast, state, F, 0.8 * F, CR, p)
    U_ref, keys_ref = shade.generation_reference(slow, state, F, 0.8 * F, CR, p)
    assert same_bits(U, U_ref) and same_bits(keys, keys_ref)
    assert fast.bit_generator.state == slow.bit_generator.state


def test_compiled_cross_rates_clip_as_numpy():
    from uavbench.algorithms.shade_kernel import cross_rates

    z = np.array([-0.0, 0.0, np.nan, -1.0, 2.0, 0.5, 1.0, np.inf, -np.inf])
    for terminal in (np.zeros(9, dtype=bool), np.arange(9) % 2 == 0):
        assert same_bits(cross_rates(z, terminal), np.where(terminal, 0.0, np.clip(z, 0.0, 1.0)))


def test_pbest_count_equals_the_array_form():
    for n in range(1, 700, 7):
        for p in (0.0, 0.11, 0.125, 0.25, 0.1875, 0.5, 1.0, 0.0045):
            count = np.minimum(np.maximum(2, np.floor(n * np.asarray(p) + 0.5)).astype(int), n)
            assert shade.pbest_count(n, p) == count


@pytest.mark.parametrize("seed", range(40))
def test_compiled_trials_equal_the_reference(seed):
    rng = np.random.default_rng(seed)
    n, dim = int(rng.integers(4, 60)), int(rng.integers(1, 12))
    state = _state(rng, n, dim, int(rng.integers(0, 3 * n)), ties=seed % 3 == 0,
                   infinite=[0.0, 0.3, 1.0][seed % 3])
    F = rng.random(n) * (1.0 if seed % 2 else 3.0)         # large steps exercise the repair
    Fw = F * [0.7, 0.8, 1.2, 1.0][seed % 4]
    CR = np.where(rng.random(n) < 0.2, 0.0, rng.random(n))
    p = float(rng.random() * 0.5)
    if seed % 5 == 0:  # views and Fortran order: any layout is read the same
        state = replace(state, X=np.asfortranarray(state.X),
                        archive=np.repeat(state.archive, 2, axis=1)[:, ::2])
    fast, slow = np.random.default_rng(seed + 100), np.random.default_rng(seed + 100)
    U = shade.trials(fast, state, F, Fw, CR, p)
    ref = shade.trials_reference(slow, state, F, Fw, CR, p)
    assert same_bits(U, ref)
    assert fast.random() == slow.random()  # the same draws consumed


def _told(rng, n, dim, **kw):
    state = _state(rng, n, dim, int(rng.integers(0, 3 * n)), ties=kw.pop("ties", False),
                   infinite=kw.pop("infinite", 0.0))
    F, CR = rng.random(n), np.where(rng.random(n) < kw.pop("cr_zero", 0.2), 0.0, rng.random(n))
    keys = rng.random(state.archive.shape[0] + n)
    state = replace(state, F=F, CR=CR, deletion_keys=keys, n_init=n + int(rng.integers(0, 30)))
    U = state.lower + (state.upper - state.lower) * rng.random((n, dim))
    if kw.pop("views", False):  # views and Fortran order: any layout is read the same
        state = replace(state, X=np.asfortranarray(state.X),
                        archive=np.repeat(state.archive, 2, axis=1)[:, ::2])
        U = np.asfortranarray(U)
    return state, U


@pytest.mark.parametrize("seed", range(60))
def test_compiled_tell_equals_the_reference(seed):
    rng = np.random.default_rng(seed)
    n, dim = int(rng.integers(4, 80)), int(rng.integers(1, 8))
    kind = seed % 5
    state, U = _told(rng, n, dim, ties=kind == 1, infinite=[0.0, 0.2, 0.6, 0.0, 0.0][kind],
                     cr_zero=1.0 if kind == 3 else 0.2, views=seed % 7 == 0)
    # trial costs: better, equal, worse, infinite (kind 4: no success at all)
    f = state.fitness.copy() if kind == 4 else np.where(
        rng.random(n) < 0.3, state.fitness, _costs(rng, n, kind == 1, 0.1))
    if kind == 2:
        f = np.where(rng.random(n) < 0.5, f, rng.standard_normal(n))
    opts = dict(n_min=4, archive_rate=[2.6, 1.0, 0.0, 0.5, 1.4][kind], averaged=seed % 2 == 0,
                fixed_last=seed % 2 == 0, max_evaluations=[None, 5000][seed % 2],
                iterations=[10, 40, 20, 150, 3][kind] if seed % 2 == 0 else [None, 12][kind % 2])
    fast = shade.tell_generation(state, U, f, **opts)
    slow = shade.tell_generation_reference(state, U, f, **opts)
    _same_state(fast, slow)


def test_compiled_tell_covers_the_special_cases():
    rng = np.random.default_rng(7)
    state, U = _told(rng, 20, 3)
    state = replace(state, fitness=np.full(20, np.inf))
    f = np.where(np.arange(20) % 3 == 0, 1.0, np.inf)        # infinite improvements only
    opts = dict(n_min=4, archive_rate=1.0, averaged=False, fixed_last=False,
                max_evaluations=None, iterations=4)
    _same_state(shade.tell_generation(state, U, f, **opts),
                shade.tell_generation_reference(state, U, f, **opts))


def _run(algorithm, params, problem, budget, seed, reference, monkeypatch):
    with monkeypatch.context() as m:
        if reference:
            m.setattr(shade, "trials", shade.trials_reference)
            m.setattr(shade, "tell_generation", shade.tell_generation_reference)
            m.setattr(shade, "sample_cr", shade.sample_cr_reference)
            m.setattr(shade, "sample_f", shade.sample_f_reference)
            m.setattr(shade, "sample_parameters", shade.sample_parameters_reference)
            m.setattr(shade, "generation", shade.generation_reference)
        return run(algorithm, params, problem, budget, np.random.default_rng(seed))


@pytest.mark.parametrize("name", ["lshade", "jso"])
@pytest.mark.parametrize("budget", [Budget(iterations=60), Budget(iterations=None,
                                                                  evaluations=4000)])
def test_whole_runs_equal_the_reference_path(name, budget, monkeypatch):
    algorithm = {"lshade": lshade, "jso": jso}[name]
    if budget.iterations is None:
        params = algorithm.Params(population_size=80, iterations=None, max_evaluations=4000)
    else:
        params = algorithm.Params(population_size=80, iterations=60)
    problem = Sphere(dim=7)
    for seed in range(3):
        fast = _run(algorithm.ALGORITHM, params, problem, budget, seed, False, monkeypatch)
        slow = _run(algorithm.ALGORITHM, params, problem, budget, seed, True, monkeypatch)
        assert same_bits(fast.best_x, slow.best_x) and fast.best_f == slow.best_f
        assert fast.curve.equals(slow.curve)


@pytest.mark.parametrize("name", ["lshade", "jso"])
def test_terrain_runs_equal_the_reference_path(name, monkeypatch):
    """The embedded scenario e1 (infinite costs, the repair exercised), 40 generations."""
    def _yaml(group, key):
        return yaml.safe_load((configs_dir() / group / f"{key}.yaml").read_text())

    problem = build_problem({**_yaml("problem", "e1"), "data_dir": None},
                            _yaml("algorithm", name).get("encoding"))
    algorithm = {"lshade": lshade, "jso": jso}[name]
    params = algorithm.Params(population_size=150, iterations=40)
    fast = _run(algorithm.ALGORITHM, params, problem, Budget(iterations=40), 0, False,
                monkeypatch)
    slow = _run(algorithm.ALGORITHM, params, problem, Budget(iterations=40), 0, True,
                monkeypatch)
    assert same_bits(fast.best_x, slow.best_x) and fast.best_f == slow.best_f
    assert fast.curve.equals(slow.curve)
