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


def _runs(algorithm: str, count: int, iterations: int = 150, population: int = 500) -> list:
    return [{**_spec("g1-smooth-sparse-k10-0", algorithm=algorithm), "seed": seed,
             "params": {"population_size": population},
             "budget": {"iterations": iterations, "evaluations": None}}
            for seed in range(count)]


@pytest.fixture
def cold(monkeypatch):
    if not warmup.kernels_enabled():
        pytest.skip("UAVBENCH_KERNELS=off: no fused loop runs")
    monkeypatch.setattr(warmup, "group_is_cold", lambda spec: True)


def test_a_cold_fused_loop_is_compiled_only_where_its_runs_repay_it(cold):
    few, many = _runs("ga", 10), _runs("ga", 2000)
    planned, generic = warmup.plan_fused(few, workers=2)
    assert generic == ["ga"] and all(spec["fused"] is False for spec in planned)
    planned, generic = warmup.plan_fused(many, workers=2)
    assert generic == [] and all("fused" not in spec for spec in planned)
    # the saving is shared among the workers, the compile is not
    count = next(n for n in range(1, 5000)
                 if warmup.fused_saving(_runs("ga", n)) >= warmup_compile_s())
    assert warmup.plan_fused(_runs("ga", count), workers=1)[1] == []
    assert warmup.plan_fused(_runs("ga", count), workers=4)[1] == ["ga"]


def warmup_compile_s() -> float:
    from uavbench.fused import COMPILE_S

    return COMPILE_S


def test_optimizers_that_share_a_loop_share_its_saving(cold):
    # SPSO's generic loop prices particles one group at a time: its runs repay the loop
    # it shares with PSO, so PSO's few runs take it too; GA's few runs do not
    specs = _runs("pso", 5) + _runs("spso", 40) + _runs("ga", 5)
    planned, generic = warmup.plan_fused(specs, workers=2)
    assert generic == ["ga"]
    assert [spec.get("fused", True) for spec in planned] == [True] * 45 + [False] * 5


def test_always_never_and_a_warm_cache_choose_without_the_estimate(cold, monkeypatch):
    few = _runs("ga", 3)
    assert warmup.plan_fused(few, 2, "always")[1] == []
    assert warmup.plan_fused(_runs("de", 3000), 2, "never")[1] == ["de"]
    monkeypatch.setattr(warmup, "group_is_cold", lambda spec: False)  # compiled already
    assert warmup.plan_fused(few, 2)[1] == []
    with pytest.raises(ValueError, match="fused: expected one of auto, always, never"):
        warmup.plan_fused(few, 2, "sometimes")


def test_an_unknown_overhead_or_a_wall_limit_alone_compiles_the_loop(cold):
    wall_only = [{**spec, "budget": {"iterations": None, "evaluations": None, "seconds": 5}}
                 for spec in _runs("ga", 2)]
    assert warmup.fused_saving(wall_only) == float("inf")
    assert warmup.plan_fused(wall_only, 2)[1] == []
    assert warmup.run_size(_runs("ga", 1, iterations=150, population=40)[0]) == (150, 6000)
    evaluations = {**_runs("ga", 1)[0], "budget": {"iterations": None, "evaluations": 20000}}
    assert warmup.run_size(evaluations) == (40, 20000)


def test_the_generic_loop_has_its_own_warm_up_stamp():
    if not warmup.kernels_enabled():
        pytest.skip("UAVBENCH_KERNELS=off: nothing is compiled")
    spec = _spec("g1-smooth-sparse-k10-0", algorithm="ga")
    assert "uavbench.fused.terrain_ga" in warmup.kernel_modules("ga", "terrain")
    assert "uavbench.fused.terrain_ga" not in warmup.kernel_modules("ga", "terrain", False)
    assert warmup._stamps(spec) != warmup._stamps({**spec, "fused": False})
