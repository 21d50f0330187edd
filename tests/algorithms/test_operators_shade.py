"""Operator tier for L-SHADE and jSO: each step on tiny hand-made inputs, hand-computed answers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from uavbench.algorithms import jso, lshade, shade
from uavbench.experiments.runner import Budget, run
from uavbench.problems import Sphere


def _state(X, fitness, memory_size=3, f_init=0.5, cr_init=0.5, fixed=None, **fields):
    X = np.asarray(X, dtype=float)
    state, _ = shade.initial_state(np.zeros(X.shape[1]), np.full(X.shape[1], 10.0),
                                   np.random.default_rng(0), X.shape[0], memory_size,
                                   f_init, cr_init, fixed_value=fixed)
    return replace(state, X=X, fitness=np.asarray(fitness, dtype=float), initialised=True,
                   best_f=float(np.min(fitness)), **fields)


# ---- memory update: the weighted Lehmer mean --------------------------------------------------


def test_lshade_memory_takes_the_weighted_lehmer_means():
    # f 10 -> 7 and 4 -> 3: |df| = 3, 1, so w = 0.75, 0.25
    w = shade.improvement_weights(np.array([10.0, 4.0]), np.array([7.0, 3.0]))
    np.testing.assert_allclose(w, [0.75, 0.25])
    state = _state([[0.0]], [1.0])
    state = shade.update_memory(state, np.array([0.5, 1.0]), np.array([0.2, 0.6]), w,
                                averaged=False, fixed_last=False)
    # F: (0.75 0.25 + 0.25 1) / (0.75 0.5 + 0.25 1) = 0.4375 / 0.625 = 0.7
    # CR: (0.75 0.04 + 0.25 0.36) / (0.75 0.2 + 0.25 0.6) = 0.12 / 0.3 = 0.4
    np.testing.assert_allclose(state.memory_f, [0.7, 0.5, 0.5])
    np.testing.assert_allclose(state.memory_cr, [0.4, 0.5, 0.5])
    assert state.slot == 1


def test_jso_memory_averages_with_the_old_entry_and_skips_the_fixed_slot():
    state = _state([[0.0]], [1.0], f_init=0.3, cr_init=0.8, fixed=0.9)
    assert state.memory_f[-1] == state.memory_cr[-1] == 0.9
    w = np.array([0.75, 0.25])
    S_F, S_CR = np.array([0.5, 1.0]), np.array([0.2, 0.6])
    state = shade.update_memory(state, S_F, S_CR, w, averaged=True, fixed_last=True)
    # (0.7 + 0.3) / 2 = 0.5 and (0.4 + 0.8) / 2 = 0.6
    np.testing.assert_allclose(state.memory_f, [0.5, 0.3, 0.9])
    np.testing.assert_allclose(state.memory_cr, [0.6, 0.8, 0.9])
    state = shade.update_memory(state, S_F, S_CR, w, averaged=True, fixed_last=True)
    assert state.slot == 0  # k cycles over the first H - 1 = 2 entries
    state = shade.update_memory(state, S_F, S_CR, w, averaged=True, fixed_last=True)
    np.testing.assert_allclose(state.memory_f, [0.6, 0.5, 0.9])  # (0.7 + 0.5) / 2
    assert state.memory_cr[-1] == 0.9


def test_terminal_cr_once_set_stays_and_gives_cr_zero():
    state = _state([[0.0]], [1.0], memory_size=2)
    w = np.array([0.5, 0.5])
    state = shade.update_memory(state, np.array([0.5, 0.5]), np.array([0.0, 0.0]), w,
                                averaged=False, fixed_last=False)
    assert state.cr_terminal.tolist() == [True, False]
    state = replace(state, slot=0)  # a later success with CR > 0 leaves it terminal
    state = shade.update_memory(state, np.array([0.5]), np.array([0.9]), np.array([1.0]),
                                averaged=False, fixed_last=False)
    assert state.cr_terminal.tolist() == [True, False]
    cr = shade.sample_cr(np.random.default_rng(1), np.array([0.5, 0.5]), state.cr_terminal)
    assert cr[0] == 0.0 and 0.0 <= cr[1] <= 1.0


def test_no_success_leaves_the_memory_alone():
    state = _state([[0.0]], [1.0])
    after = shade.update_memory(state, np.empty(0), np.empty(0), np.empty(0),
                                averaged=False, fixed_last=False)
    assert after is state


def test_infinite_improvements_share_the_weight_without_nan():
    with np.errstate(invalid="raise", divide="raise"):
        w = shade.improvement_weights(np.array([np.inf, 5.0, np.inf]), np.array([3.0, 4.0, 1.0]))
        np.testing.assert_array_equal(w, [0.5, 0.0, 0.5])
        state = shade.update_memory(_state([[0.0]], [1.0]), np.array([0.4, 0.9, 0.8]),
                                    np.array([0.0, 0.7, 0.0]), w, averaged=False,
                                    fixed_last=False)
    # F: (0.5 0.16 + 0.5 0.64) / (0.5 0.4 + 0.5 0.8) = 0.4 / 0.6; the weighted CRs are all 0
    assert state.memory_f[0] == pytest.approx(2 / 3)
    assert state.cr_terminal[0]


# ---- sampling, mutation, repair -------------------------------------------------------------


def test_sampled_scale_factors_are_in_zero_one():
    F = shade.sample_f(np.random.default_rng(2), np.zeros(2000))  # half the draws redrawn
    assert np.all(F > 0.0) and np.all(F <= 1.0)


def test_sampled_cross_rates_are_clipped_and_zero_where_terminal():
    # means 5 sd outside [0, 1] clip to the bound; a terminal entry gives 0 whatever its mean
    cr = shade.sample_cr(np.random.default_rng(3), np.array([-0.5, 1.5, 0.5, 1.5]),
                         np.array([False, False, True, True]))
    assert cr.tolist() == [0.0, 1.0, 0.0, 0.0]


def test_current_to_pbest_with_fixed_donors():
    X = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    pool = np.vstack([X, [[2.0, 2.0]]])               # index 4: the archive's one row
    V = shade.current_to_pbest(X, pool, pbest=np.array([3, 3, 0, 3]), r1=np.array([1, 2, 1, 0]),
                               r2=np.array([4, 0, 3, 4]), F=np.array([0.5, 1.0, 0.5, 1.0]),
                               Fw=np.array([0.5, 0.7, 0.5, 1.0]))
    # row 0: 0 + 0.5 (1, 1) + 0.5 ((1, 0) - (2, 2)) = (0, -0.5)
    # row 1 (F_w = 0.7): (1, 0) + 0.7 (0, 1) + 1.0 ((0, 1) - (0, 0)) = (1, 1.7)
    # row 2: (0, 1) + 0.5 (0, -1) + 0.5 ((1, 0) - (1, 1)) = (0, 0)
    # row 3 (its own pbest): (1, 1) + 0 + ((0, 0) - (2, 2)) = (-1, -1)
    np.testing.assert_allclose(V, [[0.0, -0.5], [1.0, 1.7], [0.0, 0.0], [-1.0, -1.0]])


def test_donors_are_distinct_from_the_target_and_each_other():
    rng = np.random.default_rng(3)
    r1s = []
    for _ in range(400):
        r1, r2 = shade.draw_donors(rng, 5, 3)
        i = np.arange(5)
        assert np.all(r1 != i) and np.all(r2 != i) and np.all(r2 != r1)
        assert np.all((r1 >= 0) & (r1 < 5)) and np.all((r2 >= 0) & (r2 < 8))
        r1s.append(r1[0])
    counts = np.bincount(r1s, minlength=5)
    assert counts[0] == 0 and np.all(np.abs(counts[1:] / 400 - 0.25) < 0.08)  # uniform


def test_pbest_comes_from_the_top_fraction_at_least_two():
    fitness = np.array([5.0, 1.0, 3.0, np.inf, 2.0])
    picks = shade.draw_pbest(np.random.default_rng(4), np.tile(fitness, 40), 0.11)
    # 200 individuals, round(0.11 200) = 22 best: every copy of f = 1 (40) or f = 2 (40)
    assert set(np.tile(fitness, 40)[picks]) <= {1.0, 2.0}
    picks = shade.draw_pbest(np.random.default_rng(4), fitness, 0.11)  # round(0.55) < 2
    assert set(picks) <= {1, 4}


def test_trials_cross_one_coordinate_at_cr_zero_and_all_at_cr_one():
    rng = np.random.default_rng(6)
    X = rng.random((8, 5)) * 10.0
    state = _state(X, np.arange(8.0), archive=rng.random((3, 5)) * 10.0)
    F = np.full(8, 0.9)
    U = shade.trials(np.random.default_rng(7), state, F, F, np.zeros(8), 0.25)
    assert (U != X).sum(axis=1).tolist() == [1] * 8          # j_rand only
    U = shade.trials(np.random.default_rng(7), state, F, F, np.ones(8), 0.25)
    assert np.all(U != X)                                      # the whole mutant
    assert np.all((U >= 0.0) & (U <= 10.0))                   # repaired into the box


def test_midpoint_repair_halves_the_way_to_the_violated_bound():
    lower, upper = np.array([0.0, 0.0]), np.array([1.0, 1.0])
    X = np.array([[0.2, 0.8], [0.5, 0.5]])
    V = np.array([[-1.0, 3.0], [0.3, 1.0]])
    np.testing.assert_allclose(shade.midpoint_repair(V, X, lower, upper),
                               [[0.1, 0.9], [0.3, 1.0]])


# ---- LPSR, archive, one tell ----------------------------------------------------------------


def test_linear_population_size_schedule():
    assert shade.linear_size(540, 4, 0.0) == 540
    assert shade.linear_size(540, 4, 0.5) == 272      # 540 - 536 / 2
    assert shade.linear_size(540, 4, 1.0) == 4
    assert shade.linear_size(100, 4, 0.3) == 71       # 71.2
    assert shade.linear_size(5, 4, 0.5) == 5          # 4.5 rounds half up
    assert shade.progress(500, 3, 1000, None) == 0.5
    assert shade.progress(500, 9, 1000, 10) == 0.9    # both horizons: the larger fraction
    assert shade.progress(1200, 3, 1000, None) == 1.0


def test_lpsr_over_an_iteration_budget():
    params = lshade.Params(population_size=20, iterations=4)
    result = run(lshade.ALGORITHM, params, Sphere(dim=3), Budget(iterations=4),
                 np.random.default_rng(5))
    # N_g = round(20 - 16 g / 4) for g = 0..3: 20, 16, 12, 8 after the initial 20
    assert result.curve["evaluations"].tolist() == [20, 40, 56, 68, 76]


def test_lpsr_over_an_evaluation_budget():
    params = lshade.Params(population_size=20, iterations=None, max_evaluations=100)
    result = run(lshade.ALGORITHM, params, Sphere(dim=3), Budget(iterations=None,
                 evaluations=100), np.random.default_rng(5))
    # N = round(20 - 16 nfe / 100) after each generation: nfe 40 -> 14, 54 -> 11, 65 -> 10,
    # 75 -> 8, 83 -> 7, 90 -> 6, 96 -> 5; the runner stops past 100
    assert result.curve["evaluations"].tolist() == [20, 40, 54, 65, 75, 83, 90, 96, 101]


def test_keep_best_deletes_the_worst():
    X = np.arange(4.0)[:, None]
    kept, J = shade.keep_best(X, np.array([3.0, np.inf, 1.0, 2.0]), 2)
    assert kept.ravel().tolist() == [2.0, 3.0] and J.tolist() == [1.0, 2.0]


def test_archive_truncation_keeps_the_smallest_keys_in_order():
    archive = np.arange(5.0)[:, None]
    keys = np.array([0.9, 0.1, 0.5, 0.3, 0.7])
    assert shade.truncate_archive(archive, keys, 3).ravel().tolist() == [1.0, 2.0, 3.0]
    assert shade.truncate_archive(archive, keys, 5) is archive


def test_one_tell_selects_archives_and_updates_the_memory():
    state = _state(np.arange(4.0)[:, None], [1.0, 2.0, 3.0, 4.0], memory_size=2,
                   F=np.array([0.4, 0.6, 0.8, 0.8]), CR=np.array([0.5, 0.1, 0.1, 0.9]),
                   deletion_keys=np.array([0.6, 0.2]))
    state = replace(state, n_init=4)
    U = np.array([[10.0], [11.0], [12.0], [13.0]])
    state = shade.tell_generation(state, U, np.array([0.5, 2.0, 5.0, 3.5]), n_min=4,
                                  archive_rate=0.25, averaged=False, fixed_last=False,
                                  max_evaluations=None, iterations=10)
    # <= replaces (rows 0, 1, 3); < is a success (rows 0, 3), whose parents are archived
    assert state.X.ravel().tolist() == [10.0, 11.0, 2.0, 13.0]
    assert state.fitness.tolist() == [0.5, 2.0, 3.0, 3.5]
    # |A| = round(0.25 4) = 1: of the parents 0 and 3 (keys 0.6, 0.2) the second stays
    assert state.archive.ravel().tolist() == [3.0]
    # |df| = 0.5, 0.5: M_F = (0.16 + 0.64) / (0.4 + 0.8), M_CR = (0.25 + 0.81) / (0.5 + 0.9)
    assert state.memory_f[0] == pytest.approx(0.8 / 1.2)
    assert state.memory_cr[0] == pytest.approx(1.06 / 1.4)
    assert state.best_f == 0.5 and state.best_x.tolist() == [10.0]
    assert state.iteration == 1 and state.evaluations == 4


# ---- jSO schedules --------------------------------------------------------------------------


def test_jso_weighted_scale_by_stage():
    F = np.array([0.5])
    assert jso.weighted_scale(F, 0.1)[0] == pytest.approx(0.35)
    assert jso.weighted_scale(F, 0.2)[0] == pytest.approx(0.4)    # 20 % reached: 0.8 F
    assert jso.weighted_scale(F, 0.3)[0] == pytest.approx(0.4)
    assert jso.weighted_scale(F, 0.5)[0] == pytest.approx(0.6)


def test_jso_p_schedule():
    params = jso.Params()
    assert jso.p_schedule(params, 0.0) == 0.25
    assert jso.p_schedule(params, 0.5) == pytest.approx(0.1875)
    assert jso.p_schedule(params, 1.0) == 0.125
    rising = jso.Params(p_direction="increasing")
    assert jso.p_schedule(rising, 0.0) == 0.125 and jso.p_schedule(rising, 1.0) == 0.25


def test_jso_stage_clamps():
    F, CR = np.array([0.9, 0.2]), np.array([0.1, 0.9])
    f, cr = jso.clamp_by_stage(F, CR, 0.1)
    assert f.tolist() == [0.7, 0.2] and cr.tolist() == [0.7, 0.9]
    assert jso.clamp_by_stage(F, CR, 0.3)[1].tolist() == [0.6, 0.9]
    f, cr = jso.clamp_by_stage(F, CR, 0.55)
    assert f.tolist() == [0.7, 0.2] and cr.tolist() == [0.1, 0.9]
    assert jso.clamp_by_stage(F, CR, 0.7)[0].tolist() == [0.9, 0.2]


def test_initial_population_sizes():
    assert lshade.initial_size(lshade.Params(), 30) == 540           # 18 D
    assert jso.initial_size(jso.Params(), 30) == 466                 # 25 ln 30 sqrt 30 = 465.7
    assert jso.initial_size(jso.Params(), 10) == 182                 # 182.03
    assert jso.initial_size(jso.Params(), 1) == 4                    # ln 1 = 0: N_min
    assert lshade.initial_size(lshade.Params(population_size=50), 30) == 50


@pytest.mark.parametrize("make, message", [
    (lambda: lshade.Params(population_size=3), "lshade.population_size"),
    (lambda: lshade.init(lshade.Params(), np.zeros(2), np.ones(2), np.random.default_rng(0)),
     "horizon"),  # no horizon and no runner to fill it from the budget
    (lambda: lshade.Params(max_evaluations=0), "lshade.max_evaluations"),
    (lambda: jso.Params(p_min=0.3), "jso.p_min"),
    (lambda: jso.Params(p_direction="up"), "jso.p_direction"),
    (lambda: jso.Params(memory_size=1), "jso.memory_size"),
])
def test_bad_params_are_refused(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_jso_stage_values_are_the_clamps_and_the_weighted_scale():
    # the compiled generation's (floor, cap, factor) give clamp_by_stage's and weighted_scale's
    rng = np.random.default_rng(2)
    F, CR = rng.random(50), rng.random(50)
    for spent in (0.0, 0.19, 0.2, 0.249, 0.25, 0.39, 0.4, 0.49, 0.5, 0.59, 0.6, 1.0):
        floor, cap, factor = jso.stage_values(spent)
        clamped_F, clamped_CR = jso.clamp_by_stage(F, CR, spent)
        assert np.array_equal(np.maximum(CR, floor), clamped_CR)
        assert np.array_equal(np.minimum(F, cap), clamped_F)
        assert np.array_equal(factor * clamped_F, jso.weighted_scale(clamped_F, spent))
