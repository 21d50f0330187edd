"""The off switch and the self-check of compiled draws (``uavbench.numerics``), and the
fused-loop table's guards (``uavbench.fused``)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from uavbench.algorithms import ALGORITHMS
from uavbench.experiments.runner import Budget, run
from uavbench.fused import FUSED, fused_loop, iterations_left, register
from uavbench.numerics import draws
from uavbench.problems import Sphere, build_problem
from uavbench.problems.terrain.scenario import read_config


@pytest.fixture
def fresh_check(monkeypatch):
    """The self-check's verdict forgotten (it is kept once per process)."""
    monkeypatch.setattr(draws, "_AGREE", [])


def _e1(**extra):
    return build_problem({**read_config("e1"), "data_dir": None, **extra})


def test_compiled_draws_are_numpys_here(fresh_check):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no mismatch warning on a sound install
        assert draws.draws_agree()


def test_a_mismatch_warns_once_and_turns_the_fused_loops_off(fresh_check, monkeypatch):
    def wrong(rng):  # a future numba whose draws are not numpy's
        block = draws.numpy_draws(rng)
        return (block[0] + 1e-16, *block[1:])

    monkeypatch.setattr(draws, "compiled_draws", wrong)
    problem = _e1()
    with pytest.warns(RuntimeWarning, match="not numpy's") as caught:
        assert fused_loop("pso", problem) is None
        assert fused_loop("spso", problem) is None
    assert len(caught) == 1  # one line, once per process


def test_a_failing_compile_is_a_mismatch_not_a_crash(fresh_check, monkeypatch):
    def broken(rng):
        raise TypeError("cannot type Generator")

    monkeypatch.setattr(draws, "compiled_draws", broken)
    with pytest.warns(RuntimeWarning, match="TypeError"):
        assert not draws.draws_agree()


@pytest.mark.parametrize("value", ["off", "OFF", "0", "false", "no"])
def test_the_off_switch_turns_the_fused_loops_off(monkeypatch, value):
    monkeypatch.setenv("UAVBENCH_KERNELS", value)
    assert not draws.kernels_enabled()
    assert fused_loop("pso", _e1(backend="numba")) is None


def test_the_table_is_keyed_by_the_problems_kind():
    assert ("pso", "terrain") in FUSED
    assert fused_loop("pso", Sphere(dim=3)) is None  # no loop for the sphere kind
    assert fused_loop("cmaes", _e1()) is None  # no loop for this algorithm


def test_a_plugin_kind_registers_its_own_loop(monkeypatch):
    class Toy(Sphere):
        kind = "toy"

    calls = []

    def loop(params, state, rng, problem, iterations, evaluations):
        calls.append(iterations)
        return None  # declines: the runner asks and tells

    monkeypatch.setitem(FUSED, ("pso", "toy"), loop)
    register("pso", "toy", loop)
    pso = ALGORITHMS["pso"]
    params = pso.Params(population_size=10)
    told = run(pso, params, Toy(dim=3), Budget(iterations=3), np.random.default_rng(1),
               fused=False)
    looped = run(pso, params, Toy(dim=3), Budget(iterations=3), np.random.default_rng(1))
    assert calls == [3, 2, 1]  # consulted before each iteration, and declined
    assert looped.best_f == told.best_f


def test_iterations_left_stops_at_the_iteration_that_reaches_the_evaluations():
    assert iterations_left(5, None, 10) == 5
    assert iterations_left(None, 25, 10) == 3
    assert iterations_left(2, 25, 10) == 2
    assert iterations_left(None, None, 10) == 0


def test_the_fused_cache_is_dropped_when_the_cost_it_links_changes(tmp_path):
    import os

    from uavbench.fused import terrain

    stamp, source = tmp_path / "stamp", tmp_path / "terrain.py"
    stamp.write_text("the digest of another cost kernel\n")
    source.write_text("")
    os.utime(source, ns=(0, 0))
    mine = terrain.HERE.stat().st_mtime_ns
    assert terrain.cache_is_fresh(stamp, source)
    assert stamp.read_text().strip() == terrain.sources_digest()
    assert source.stat().st_mtime_ns > 0  # numba's trigger: a modified source
    os.utime(source, ns=(0, 0))
    assert terrain.cache_is_fresh(stamp, source)  # the same sources: nothing touched
    assert source.stat().st_mtime_ns == 0
    assert terrain.HERE.stat().st_mtime_ns == mine  # the package's own file untouched


def test_an_unwritable_stamp_compiles_without_the_cache(tmp_path):
    from uavbench.fused import terrain

    blocked = tmp_path / "file"
    blocked.write_text("")
    assert not terrain.cache_is_fresh(blocked / "stamp", blocked)  # its folder is a file


def test_a_linked_file_edited_marks_its_callers_module_modified(tmp_path):
    # numba keys a file's cache on that file alone: a caller of another file's compiled
    # function must recompile when that file changes (numerics.linked)
    import os

    from uavbench.numerics.linked import linked_cache

    module, callee = tmp_path / "caller.py", tmp_path / "callee.py"
    module.write_text("# calls callee\n")
    callee.write_text("# version 1\n")
    assert linked_cache(str(module), callee)
    assert (tmp_path / "__pycache__" / "caller.sources.sha256").is_file()
    os.utime(module, ns=(0, 0))
    assert linked_cache(str(module), callee)
    assert module.stat().st_mtime_ns == 0  # the same sources: numba's cache stands
    callee.write_text("# version 2\n")
    assert linked_cache(str(module), callee)
    assert module.stat().st_mtime_ns > 0  # numba's trigger: a modified source
    assert callee.read_text() == "# version 2\n"
