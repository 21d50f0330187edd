"""Golden tier for the optimizers: every registry key's numbers are pinned (and a few variants).

Per registry key, a few iterations on a small benchmark function (sphere, D = 10) and on
the embedded scenario e1 (the algorithm's own encoding): the best cost ``best_f`` (exact, as
``repr``), ``best_x`` and the sha256 of its float64 bytes, the evaluations and the discarded
rows. A refactor or a speed-up must move none of them. With ``UAVBENCH_KERNELS=off`` (every
cost in numpy) the terrain cases are checked to 1e-12 relative instead of bit for bit.

When a change is meant to move a number (a fixed bug, a new default), regenerate the file
and say why in the commit::

    UAVBENCH_UPDATE_GOLDEN=1 python -m pytest tests/algorithms/test_golden_optimizers.py
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from uavbench.algorithms import ALGORITHMS, build_params
from uavbench.experiments.runner import Budget, run
from uavbench.experiments.seeding import run_rng
from uavbench.fused import FUSED
from uavbench.numerics import kernels_enabled
from uavbench.paths import configs_dir
from uavbench.problems import Sphere, build_problem

GOLDEN = Path(__file__).resolve().parents[1] / "golden" / "optimizers.json"
UPDATE = os.environ.get("UAVBENCH_UPDATE_GOLDEN") == "1"
# non-default readings whose code paths differ from the defaults (name -> (key, fields))
VARIANTS = {
    "pso-lineage": ("pso", {"boundary": "mirror", "gbest_update": "asynchronous",
                            "initial_velocity": "zero"}),
    "fwlpso-finite-warm": ("fwlpso", {"elite_pool": "finite", "weiszfeld_start": "previous"}),
    "de-generational": ("de", {"replacement": "generational", "selection": "non_strict"}),
    "ga-tournament": ("ga", {"selection": "tournament"}),
    "llso-harmonised": ("llso", {"harmonised": True}),
    "tpcso-resplit": ("tpcso", {"split": "resplit", "phase2_exemplar": "other_best"}),
}
CASES = [(key, where) for key in [*sorted(ALGORITHMS), *VARIANTS] for where in ("sphere", "e1")]


def _yaml(group: str, name: str) -> dict:
    return yaml.safe_load((configs_dir() / group / f"{name}.yaml").read_text())


def fingerprint(key: str, where: str, fused: bool = False) -> dict:
    """One short run of ``key`` on ``where``: the numbers the golden file pins (with
    ``fused``: through the fused loop of (algorithm, problem kind), where there is one)."""
    name, extra = VARIANTS.get(key, (key, {}))
    fields = {"population_size": 120, **extra}
    if "iterations" in ALGORITHMS[name].Params.__dataclass_fields__:
        fields["iterations"] = 6  # schedule horizons follow the run's budget
    params = build_params(name, fields)
    if where == "sphere":
        problem = Sphere(dim=10)
    else:
        problem_fields = {**_yaml("problem", where), "data_dir": None}
        problem = build_problem(problem_fields, _yaml("algorithm", name).get("encoding"))
    result = run(ALGORITHMS[name], params, problem, Budget(iterations=6),
                 run_rng(0, name, problem.name), max_redraws=1000, fused=fused)
    x = np.ascontiguousarray(result.best_x, dtype="<f8")
    return {"best_f": repr(result.best_f), "best_x_sha256": hashlib.sha256(x.tobytes()).hexdigest(),
            "best_x": x.tolist(), "evaluations": result.evaluations,
            "discarded": result.evaluations_discarded}


@pytest.fixture(scope="module")
def golden() -> dict:
    if UPDATE:
        values = {f"{key}/{where}": fingerprint(key, where) for key, where in CASES}
        GOLDEN.parent.mkdir(exist_ok=True)
        GOLDEN.write_text(json.dumps(values, indent=1, sort_keys=True) + "\n")
    return json.loads(GOLDEN.read_text())


@pytest.mark.parametrize(("key", "where"), CASES)
def test_numbers_match_the_golden_file(golden, key, where):
    assert f"{key}/{where}" in golden, f"no golden value for {key}/{where}: regenerate the file"
    found, pinned = fingerprint(key, where), golden[f"{key}/{where}"]
    if kernels_enabled() or where == "sphere":
        assert found == pinned
        return
    # UAVBENCH_KERNELS=off prices the terrain in numpy: its sums and numpy's own arctan2 round
    # otherwise than the compiled cost's (1e-16 relative), so the same run ends within a few
    # ulps of the pinned numbers (a tie between two near-equal paths may pick the other)
    assert (found["evaluations"], found["discarded"]) == \
        (pinned["evaluations"], pinned["discarded"])
    assert float(found["best_f"]) == pytest.approx(float(pinned["best_f"]), rel=1e-12)
    np.testing.assert_allclose(found["best_x"], pinned["best_x"], rtol=1e-12, atol=1e-9)


FUSED_CASES = [(key, "e1") for key in [*sorted(ALGORITHMS), *VARIANTS]
               if (VARIANTS.get(key, (key,))[0], "terrain") in FUSED]


@pytest.mark.kernels
@pytest.mark.parametrize(("key", "where"), FUSED_CASES)
def test_fused_loops_give_the_golden_numbers(golden, key, where):
    """The stores' path (each fused loop of uavbench.fused on the terrain problem) gives
    the same numbers as ask/tell, with no row discarded (exact: with kernels off the cost
    is numpy's, a few ulps away, and no fused loop runs)."""
    if not kernels_enabled():
        pytest.skip("UAVBENCH_KERNELS is off: no fused loop runs")
    pinned = golden[f"{key}/{where}"]
    assert fingerprint(key, where, fused=True) == {**pinned, "discarded": 0}


def test_every_golden_entry_is_a_registry_key():
    stored = json.loads(GOLDEN.read_text())
    assert sorted(stored) == sorted(f"{key}/{where}" for key, where in CASES)
