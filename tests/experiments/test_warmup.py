"""The sweep's warm-up (``experiments.warmup``): what it compiles before the pool starts."""

import numpy as np
import pytest

from uavbench.experiments import warmup
from uavbench.problems.terrain.problem import TerrainProblem


def _spec(instance: str, encoding: str = "cartesian", algorithm: str = "pso") -> dict:
    return {"algorithm": algorithm, "encoding": encoding, "seed": 0,
            "problem": {"kind": "terrain", "name": instance, "suite": instance,
                        "cost": "spso", "encoding": encoding},
            "params": {"population_size": 8}, "budget": {"iterations": 2, "evaluations": None}}


def test_instances_differ_by_their_map_not_by_what_compiles():
    # a float32 map (embedded) and a float64 one (generated): one type for the kernels
    # (kernel.dem_pair), so one warm-up group per optimizer and encoding
    maps = [_spec("g1-jacksboro-sparse-k10-0"), _spec("g1-smooth-sparse-k10-0")]
    assert len(warmup._groups(maps)) == 1
    assert len(warmup._groups(maps + [_spec("g1-smooth-sparse-k10-0", "spherical")])) == 2
    assert len(warmup._groups(maps + [_spec("g1-smooth-sparse-k10-0", algorithm="de")])) == 2


@pytest.mark.slow
def test_the_warm_up_asks_the_terms_a_stored_run_asks_of_its_best(monkeypatch):
    if not warmup.kernels_enabled():
        pytest.skip("UAVBENCH_KERNELS=off: nothing is compiled")
    asked = []
    terms = TerrainProblem.terms
    monkeypatch.setattr(TerrainProblem, "terms",
                        lambda self, X: asked.append(np.shape(X)) or terms(self, X))
    assert warmup.warm_up([_spec("g1-smooth-sparse-k10-0")]) == 1
    assert asked == [(1, 30)]  # one row, as specs asks of a run's best (K = 10: 3K)
