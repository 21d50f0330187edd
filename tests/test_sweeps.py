"""Many iterations in one compiled loop (an algorithm's ``sweeps``) against one ``sweep``
per iteration and against ask/tell.

Same seed, same numbers: the whole curve, the best and its vector, the counted evaluations,
the state the loop leaves and the generator's state after it, under iteration and
evaluation budgets, for PSO (both boundaries and encodings), FWL-PSO (every pool and start),
SPSO's asynchronous best, DE's in-place replacement (both selections), TPCSO (every phase
and exemplar, resplit, harmonised), LL-PSO, L-SHADE and jSO (horizons in generations and
in evaluations), ACVDEPSO (its PSO, DE and Cauchy steps) and GA (its roulette, crossover,
mutation and truncation; a generation numpy must take is handed back undrawn).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from uavbench.algorithms import ALGORITHMS
from uavbench.experiments.runner import Budget, Counter, run, start
from uavbench.experiments.seeding import run_rng
from uavbench.problems import build_problem
from uavbench.problems.terrain.scenario import read_config

PSO, FWLPSO, SPSO, DE, TPCSO, LLSO, LSHADE, JSO, ACVDEPSO, GA = (
    ALGORITHMS[k] for k in ("pso", "fwlpso", "spso", "de", "tpcso", "llso", "lshade", "jso",
                            "acvdepso", "ga"))

CASES = [
    ("cartesian", PSO, PSO.Params(population_size=45)),
    ("spherical", PSO, replace(PSO.Params(population_size=33), boundary="mirror")),
    ("cartesian", FWLPSO, FWLPSO.Params(population_size=70, elite_count=4)),
    ("cartesian", FWLPSO, FWLPSO.Params(population_size=64, elite_count=5,
                                        elite_pool="finite", weiszfeld_start="previous")),
    ("spherical", SPSO, SPSO.Params(population_size=40)),
    ("spherical", DE, DE.Params(population_size=50)),  # spherical: feasible trials on e2
    ("spherical", DE, DE.Params(population_size=37, selection="non_strict",
                                crossover_rate=0.6)),
]
# TPCSO's horizon T_m = 6: every phase within the runs below
CASES += [("cartesian", TPCSO, TPCSO.Params(population_size=40, iterations=6)),
          ("spherical", TPCSO, TPCSO.Params(population_size=41, iterations=6, split="resplit",
                                            phase2_exemplar="other_best")),
          ("cartesian", TPCSO, TPCSO.Params(population_size=30, iterations=6, harmonised=True,
                                            phase2_exemplar="top_q_mean", top_q=3))]
CASES += [("cartesian", LLSO, LLSO.Params(population_size=40, level_pool=(2, 4, 5))),
          ("spherical", LLSO, LLSO.Params(population_size=48, level_pool=(3, 6, 8, 12),
                                           harmonised=True, phi=0.2))]
# L-SHADE and jSO: the schedules on 9 generations, or on 500 evaluations
CASES += [("cartesian", LSHADE, LSHADE.Params(population_size=30, iterations=9)),
          ("spherical", JSO, JSO.Params(population_size=34, iterations=9)),
          ("spherical", JSO, JSO.Params(population_size=30, iterations=None, max_evaluations=500,
                                        p_direction="increasing"))]
CASES += [("cartesian", ACVDEPSO, ACVDEPSO.Params(population_size=36, iterations=9)),
          ("spherical", ACVDEPSO, ACVDEPSO.Params(population_size=31, iterations=9,
                                                  boundary="mirror", de_crossover=0.4))]
CASES += [("cartesian", GA, GA.Params(population_size=40)),
          ("spherical", GA, GA.Params(population_size=33, crossover_fraction=0.5,
                                      mutation_fraction=0.6, mutation_rate=0.25,
                                      extra_range=0.1, selection_pressure=3.0))]
SHADE_FIELDS = ("X", "fitness", "archive", "memory_f", "memory_cr", "cr_terminal", "best_x")
FIELDS = {"lshade": SHADE_FIELDS, "jso": SHADE_FIELDS,
          "de": ("X", "fitness", "best_x"),  # the states' arrays the loop leaves
          "tpcso": ("X", "V", "fitness", "best_x"),
          "llso": ("X", "V", "fitness", "records", "best_x"),
          "ga": ("X", "fitness", "worst", "best_x")}


def _problem(cost: str, encoding: str, name: str = "e1"):
    return build_problem({**read_config(name), "data_dir": None, "cost": cost,
                          "encoding": encoding})


def _run(algorithm, params, problem, budget, seed, row_kernels=True):
    rng = run_rng(seed, algorithm.name, problem.name)
    result = run(algorithm, params, problem, budget, rng, max_redraws=1000,
                 row_kernels=row_kernels)
    return result, rng


@pytest.mark.parametrize(("encoding", "algorithm", "params"), CASES)
@pytest.mark.parametrize("cost", ["spso", "paper"])
@pytest.mark.parametrize("budget", [(9, None), (None, 333), (4, 10_000)])
def test_one_loop_equals_a_sweep_per_iteration_and_ask_tell(encoding, algorithm, params, cost,
                                                            budget):
    problem = _problem(cost, encoding)
    # the evaluations budget counts from those of the initial swarm (its redraws)
    initial = int(_run(algorithm, params, problem, Budget(iterations=1), 2)[0]
                  .curve["evaluations"].iloc[0])
    iterations, evaluations = budget
    budget = Budget(iterations=iterations,
                    evaluations=None if evaluations is None else initial + evaluations)
    looped, a = _run(algorithm, params, problem, budget, 2)
    swept, b = _run(replace(algorithm, sweeps=None), params, problem, budget, 2)
    told, c = _run(algorithm, params, problem, budget, 2, row_kernels=False)
    for other in (swept, told):
        assert looped.best_f == other.best_f
        assert np.array_equal(looped.best_x, other.best_x)
        assert looped.curve.equals(other.curve)
        assert looped.evaluations == other.evaluations
        assert looped.iterations == other.iterations
    assert looped.evaluations_discarded == swept.evaluations_discarded == 0
    assert a.bit_generator.state == b.bit_generator.state == c.bit_generator.state
    fresh = run_rng(2, algorithm.name, problem.name).bit_generator.state
    assert a.bit_generator.state != fresh and looped.iterations >= 1  # it drew and iterated


@pytest.mark.parametrize(("encoding", "algorithm", "params"), CASES)
def test_the_loops_state_is_that_of_its_sweeps(encoding, algorithm, params):
    problem = _problem("spso", encoding, "e2")
    first = start(algorithm, params, problem, np.random.default_rng(4), Counter(), 1000)
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    looped, costs, rows, bests = algorithm.sweeps(params, first, a, problem.row_kernel(), 6,
                                                  None)
    swept, priced = first, []
    for _ in range(6):
        if algorithm.sweep is not None:
            swept, each = algorithm.sweep(params, swept, b, problem.row_kernel())
        else:  # asked and told until the iteration ends, the problem pricing
            target, parts = swept.iteration + 1, []
            while swept.iteration < target:
                swept, U = algorithm.ask(params, swept, b)
                parts.append(problem.evaluate(U))
                swept = algorithm.tell(params, swept, U, parts[-1])
            each = np.concatenate(parts)
        priced.append(each)
    assert np.array_equal(costs, np.concatenate(priced))
    assert rows.tolist() == [len(each) for each in priced] and bests[-1] == swept.best_f
    if algorithm is TPCSO:
        assert all(np.array_equal(a, b) for a, b in zip(looped.halves, swept.halves, strict=True))
    for name in ("levels", "slot", "evaluations"):
        assert getattr(looped, name, 0) == getattr(swept, name, 0), name
    for field in FIELDS.get(algorithm.name, ("X", "V", "Xp", "Jp", "attractor", "best_x")):
        assert np.array_equal(getattr(looped, field), getattr(swept, field)), field
    assert (getattr(looped, "w", 0), looped.best_f, looped.iteration,
            getattr(looped, "cursor", 0)) == \
        (getattr(swept, "w", 0), swept.best_f, swept.iteration, getattr(swept, "cursor", 0))
    assert a.bit_generator.state == b.bit_generator.state
    assert not np.array_equal(looped.X, first.X)  # the swarm moved: the comparison is not idle


@pytest.mark.parametrize("algorithm", [PSO, SPSO, FWLPSO, DE, TPCSO, LLSO, LSHADE, JSO,
                                       ACVDEPSO, GA])
def test_declined_without_the_generators_words_or_the_kernel(algorithm):
    problem = _problem("spso", "cartesian")
    extra = {FWLPSO: {"elite_count": 3}, LLSO: {"level_pool": (2, 4)}, LSHADE: {"iterations": 5},
             JSO: {"iterations": 5}}.get(algorithm, {})
    params = replace(algorithm.Params(), population_size=20, **extra)
    # GA's loop needs a finite WorstCost (a positive roulette weight): a finite first path
    state = start(algorithm, params, problem, np.random.default_rng(0), Counter(),
                  1000 if algorithm is GA else 0)
    other = np.random.Generator(np.random.MT19937(0))
    kernel = problem.row_kernel()
    assert algorithm.sweeps(params, state, other, kernel, 5, None) is None
    assert algorithm.sweeps(params, state, np.random.default_rng(0), ("another", ()), 5,
                            None) is None
    assert algorithm.sweeps(params, state, np.random.default_rng(0), kernel, 0, None) is None
    assert algorithm.sweeps(params, state, np.random.default_rng(0), kernel, 2, None) is not None
    # declined, the run sweeps one iteration at a time: still ask/tell's numbers
    budget = Budget(iterations=5)
    runs = [run(algorithm, params, problem, budget, np.random.Generator(np.random.MT19937(3)),
                row_kernels=kernels) for kernels in (True, False)]
    assert runs[0].curve.equals(runs[1].curve)


def test_long_runs_loop_in_chunks_with_the_same_numbers(monkeypatch):
    # the runner asks for at most SWEEP_CHUNK iterations a call (the loop's costs array)
    from uavbench.experiments import runner

    problem, params = _problem("spso", "spherical"), DE.Params(population_size=24)
    whole, _ = _run(DE, params, problem, Budget(iterations=11), 3)
    calls = []

    def counted(*args):
        calls.append(args[4])
        return DE.sweeps(*args)

    monkeypatch.setattr(runner, "SWEEP_CHUNK", 4)
    chunked, _ = _run(replace(DE, sweeps=counted), params, problem, Budget(iterations=11), 3)
    assert calls == [4, 4, 3]
    assert chunked.curve.equals(whole.curve) and np.array_equal(chunked.best_x, whole.best_x)


def test_ga_hands_back_a_generation_numpy_must_take_undrawn():
    # a population out of cost order takes ga.truncate_reference: the loop stops before
    # that generation with the generator as it found it, and the run asks and tells it
    from uavbench.algorithms.base import evolve

    problem, params = _problem("spso", "cartesian"), GA.Params(population_size=30)
    first = start(GA, params, problem, np.random.default_rng(4), Counter(), 1000)
    shuffled = evolve(first, X=first.X[::-1].copy(), fitness=first.fitness[::-1].copy())
    assert np.any(shuffled.fitness[1:] < shuffled.fitness[:-1])  # truly out of order
    rng = np.random.default_rng(9)
    before = rng.bit_generator.state
    state, costs, rows, bests = GA.sweeps(params, shuffled, rng, problem.row_kernel(), 5, None)
    assert state is shuffled and costs.size == rows.size == bests.size == 0
    assert rng.bit_generator.state == before
    # no positive roulette weight (WorstCost <= 0): declined before any draw
    assert GA.sweeps(params, evolve(first, worst=0.0), rng, problem.row_kernel(), 5,
                     None) is None
    assert GA.sweeps(replace(params, selection="tournament"), first, rng,
                     problem.row_kernel(), 5, None) is None
