"""The sweep's forked pool (experiments/sweep.py ``forked_results``): the serial loop's store,
workers that are this process's children, and a sweep that stops when a worker dies."""

from __future__ import annotations

import multiprocessing
import os
import threading
import time

import pytest
from hydra import compose, initialize_config_module

from uavbench.experiments import store, sweep

pytestmark = pytest.mark.skipif(not sweep.can_fork(), reason="the forked pool needs fork")


def _specs(results: str) -> list[dict]:
    overrides = ["sweep.algorithms=[pso,fwlpso]", "sweep.problems=[sphere]",
                 "sweep.seeds={start: 0, stop: 6}", "budget.iterations=20",
                 f"results_dir={results}", "progress=false"]
    with initialize_config_module(version_base="1.3", config_module="uavbench.configs"):
        return sweep.plan(compose("config", overrides=overrides), overrides)


def test_the_forked_pool_stores_what_the_serial_loop_stores(tmp_path):
    serial, forked = tmp_path / "serial", tmp_path / "forked"
    threads = threading.active_count()
    assert sweep.run_specs(_specs(str(serial)), n_jobs=1, progress=False) == []
    assert threading.active_count() == threads  # the bar left no thread (tqdm's monitor)
    # the forked pool itself (run_specs takes it where no other thread runs: in a test
    # session, joblib's reusable executor may have left its threads)
    done = list(sweep.forked_results(_specs(str(forked)), 2, 3))
    assert len(done) == 12 and all(error is None for _, error in done)
    (one, one_curves), (two, two_curves) = (store.collect(d / "single", write=False)
                                            for d in (serial, forked))
    assert len(one) == 12
    for column in ("run_key", "best_f", "evaluations", "iterations", "best_x"):
        assert one[column].tolist() == two[column].tolist()
    assert one_curves.equals(two_curves)


def test_workers_are_forked_children_and_every_spec_comes_back(monkeypatch, tmp_path):
    def mark(spec: dict) -> tuple[dict, bool]:  # the workers run this: inherited by the fork
        (tmp_path / f"{spec['x']}-{os.getpid()}").touch()
        return {"ok": True}, False

    monkeypatch.setattr(sweep, "execute", mark)
    results = list(sweep.forked_results([{"x": i} for i in range(40)], 2, 3))
    assert sorted(spec["x"] for spec, _ in results) == list(range(40))
    assert all(error is None for _, error in results)
    marks = [path.name.split("-") for path in tmp_path.iterdir()]
    assert sorted(int(x) for x, _ in marks) == list(range(40))  # each spec ran once
    pids = {int(pid) for _, pid in marks}
    assert os.getpid() not in pids and 1 <= len(pids) <= 2


def _dies_at_five(spec: dict) -> tuple[dict, bool]:
    if spec["x"] == 5:
        os._exit(3)  # a worker killed mid-run (the OOM killer, a crash in compiled code)
    return {"ok": True}, False


def test_a_dying_worker_stops_the_sweep_with_one_line(monkeypatch):
    monkeypatch.setattr(sweep, "execute", _dies_at_five)
    others = set(_children(set()))
    with pytest.raises(RuntimeError, match=r"a sweep worker died .* of 20 runs: the finished "
                                           r"runs are stored; run the same command again"):
        list(sweep.forked_results([{"x": i} for i in range(20)], 2, 2))
    assert _live_children(others) == []


def _slow(spec: dict) -> tuple[dict, bool]:
    time.sleep(0.2)
    return {"ok": True}, False


def test_leaving_early_ends_the_workers(monkeypatch):
    monkeypatch.setattr(sweep, "execute", _slow)
    others = set(_children(set()))
    results = sweep.forked_results([{"x": i} for i in range(200)], 2, 1)
    next(results)
    assert len(_children(others)) == 2  # the pool runs the other batches
    started = time.perf_counter()
    results.close()  # the consumer leaves (an error or Ctrl-C in the sweep's loop)
    assert _live_children(others) == []
    assert time.perf_counter() - started < 5  # not the 40 s the 200 queued runs would take


def _live_children(others: set[int]) -> list[int]:
    """This process's children still alive after up to 10 s, other than ``others`` (a test
    session's other pools: joblib's reusable workers)."""
    deadline = time.time() + 10
    while time.time() < deadline and _children(others):
        time.sleep(0.05)
    return _children(others)


def _children(others: set[int]) -> list[int]:
    return [p.pid for p in multiprocessing.active_children() if p.pid not in others]
