"""The sweep's pool batches (experiments/sweep.py ``pool_batch_size``)."""

from __future__ import annotations

from uavbench.experiments.sweep import MAX_BATCH, pool_batch_size


def test_batches_are_bounded_and_leave_every_worker_several():
    assert pool_batch_size(1600, 2) == MAX_BATCH
    assert pool_batch_size(40, 2) == 5          # 4 batches per worker at least
    assert pool_batch_size(3, 2) == 1
    assert pool_batch_size(0, 2) == 1
    # n_jobs = -1: every core (joblib's convention)
    assert 1 <= pool_batch_size(100, -1) <= MAX_BATCH


def test_a_worker_freezes_what_lives_after_its_first_run_once(monkeypatch):
    import gc

    from uavbench.experiments import sweep

    monkeypatch.setattr(sweep, "_FROZEN", [])
    monkeypatch.setattr(sweep, "execute", lambda spec: ({"ok": True}, False))
    gc.unfreeze()
    try:
        assert sweep._safe_execute({"x": 1}) == ({"x": 1}, None)
        frozen = gc.get_freeze_count()
        assert frozen > 0  # the imports and caches alive now are out of the collector's walk
        sweep._safe_execute({"x": 2})
        assert gc.get_freeze_count() == frozen  # once per process: later objects stay collectable
    finally:
        gc.unfreeze()
