"""CMA-ES: the covariance matrix adaptation evolution strategy, native, with IPOP restarts.

N. Hansen, "The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772 (2016); equation
numbers below are the tutorial's: the algorithm of its Appendix A (eqs. 38-47) with the
default parameters of its Table 1 (eqs. 48-58). One generation:

- sample z_k ~ N(0, I), y_k = B D z_k, x_k = m + sigma y_k, k = 1..lambda (38)-(40);
- recombine the mu best: <y>_w = sum_i w_i y_{i:lambda}, m <- m + c_m sigma <y>_w (41)-(42);
- cumulate p_sigma with C^(-1/2) <y>_w and adapt sigma by the path length (43)-(44);
- cumulate p_c, stalled by h_sigma, and update C by rank-one and rank-mu terms (45)-(47);
- eigendecompose C = B D^2 B^T every max(1, floor(1 / (10 n (c_1 + c_mu)))) generations
  (the lazy update of the tutorial's Appendix B.2).

``weights: active`` (the tutorial's default) gives the lambda - mu worst samples the
negative weights of eq. (53) in the covariance update (active CMA); ``weights: positive``
zeroes them (the classic (mu/mu_w, lambda)-CMA-ES, positive weights only).

The search runs in the box's unit coordinates u = (x - lower) / (upper - lower), so one
sigma serves coordinates of any width (the tutorial's advice to rescale the variables,
Appendix B), with C = I, p_sigma = p_c = 0 at the start and the initial mean uniform in
the box. ``sigma_fraction`` is sigma0 in box widths: 0.3 by default, so that with the mean
anywhere in the box the whole box lies within about three sigma0 of it in every coordinate
(pycma's documentation of sigma0: the optimum expected within about x0 +- 3 sigma0; its rule
of thumb, a quarter of the domain's width, is the same order).

Box: every candidate asked lies in [lower, upper]. A sample outside the box is repaired:
projected onto the box, and the projected point is what is evaluated and what the update
uses, as an injected solution (N. Hansen, "Injecting external solutions into CMA-ES",
arXiv:1110.4181): its step y = (u - m) / sigma is shortened, if needed, to the Mahalanobis
length ||C^(-1/2) y|| <= sqrt(n) + 2n / (n + 2), so that repairs cannot inflate sigma or C.
The mean, a positive combination of repaired points, stays in the box.

Costs: only ranks are used (+inf, an infeasible candidate, ranks last; ties keep their
sample order). Where the best and the ceil(0.7 lambda)-th best costs are equal (a flat
fitness), sigma is multiplied by exp(0.2 + c_sigma / d_sigma), as the tutorial's MATLAB code
(Appendix C) does, but never above sigma0 (a plateau of infeasible paths does not drive the
samples into the box's corners).

``restarts: ipop`` (A. Auger, N. Hansen, "A restart CMA evolution strategy with increasing
population size", IEEE CEC 2005) restarts the strategy from a new uniform mean with sigma0,
C = I and a population ``population_factor`` times larger (up to ``max_population_size``,
by default nine increases) when one of the termination
criteria of the tutorial's Appendix B.3 holds: tolfun (the range of the best costs of the
last 10 + ceil(30 n / lambda) generations and of the current one below ``tolfun``), tolx
(sigma sqrt(C_ii) and sigma p_c,i all below ``tolx`` sigma0), an axis or a coordinate
without effect on m, a condition number of C above ``max_condition``, equal costs (the best
and the ceil(0.1 + lambda/4)-th best equal in over a third of those generations).
``restarts: none`` runs one strategy to the end of the budget. The runner's budget ends the
run; under an evaluation budget the runner hands it as ``max_evaluations`` and a restart's
population is at most what is left of it (a larger one would not be evaluated).

Randomness: ``init`` draws the mean (U[0, 1)^n) then the first Z; each ``ask`` draws Z
(``standard_normal``, lambda x n), after a restart the new mean first. A generation is one
ask and one tell: the runner's iteration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavbench.algorithms.base import (
    Algorithm,
    StateBase,
    as_bounds,
    clip_to_box,
    evolve,
    stable_order,
)
from uavbench.checks import check_choice, check_positive_int, check_range

OWNER = "cmaes"
ALPHA_COV = 2.0             # alpha_cov of eqs. (57)-(58)
FLAT_FRACTION = 0.7         # flat fitness: the best against the ceil(0.7 lambda)-th (Appendix C)


@dataclass(frozen=True)
class Params:
    population_size: int | None = None   # lambda; None: 4 + floor(3 ln n) (eq. 48)
    sigma_fraction: float = 0.3          # sigma0 in box widths (module docstring: why 0.3)
    weights: str = "active"              # "active" (eq. 53, the tutorial's) | "positive"
    restarts: str = "ipop"               # "ipop" (Auger & Hansen 2005) | "none"
    population_factor: float = 2.0       # IPOP: lambda times this at each restart
    max_population_size: int | None = None  # IPOP's largest lambda; None: lambda_0 x factor^9
    tolfun: float = 1e-12                # IPOP stop: range of recent best costs (absolute)
    tolx: float = 1e-12                  # IPOP stop: sigma sqrt(C_ii), sigma p_c in sigma0 units
    max_condition: float = 1e14          # IPOP stop: condition number of C
    eigen_interval: int = 0              # generations between eigendecompositions; 0: Appendix B.2
    max_evaluations: int | None = None   # the run's evaluation budget (the runner fills it):
                                         # an IPOP restart's lambda is at most what is left

    def __post_init__(self) -> None:
        if self.population_size is not None:
            check_positive_int(OWNER, "population_size", self.population_size, 2)
        check_range(OWNER, "sigma_fraction", self.sigma_fraction, 1e-12, 10.0)
        check_choice(OWNER, "weights", self.weights, ("active", "positive"))
        check_choice(OWNER, "restarts", self.restarts, ("ipop", "none"))
        check_range(OWNER, "population_factor", self.population_factor, 1.0, 100.0)
        if self.max_population_size is not None:
            check_positive_int(OWNER, "max_population_size", self.max_population_size, 2)
        check_range(OWNER, "tolfun", self.tolfun, 0.0, 1e300)
        check_range(OWNER, "tolx", self.tolx, 0.0, 1.0)
        check_range(OWNER, "max_condition", self.max_condition, 1.0, 1e300)
        check_positive_int(OWNER, "eigen_interval", self.eigen_interval, 0)
        if self.max_evaluations is not None:
            check_positive_int(OWNER, "max_evaluations", self.max_evaluations, 1)


@dataclass(frozen=True)
class Strategy:
    """The constants of one population size lambda in dimension n (Table 1, eqs. 48-58),
    and the products of them one generation uses."""

    n: int
    lam: int                  # lambda (eq. 48)
    mu: int                   # floor(lambda / 2) (eq. 48)
    weights: np.ndarray       # w_1..w_lambda (eq. 53): mu positive summing to 1, then <= 0
    mu_eff: float             # (sum_{i<=mu} w'_i)^2 / sum_{i<=mu} w'_i^2 (eq. 8)
    c_m: float                # 1 (eq. 54)
    c_sigma: float            # (mu_eff + 2) / (n + mu_eff + 5) (eq. 55)
    d_sigma: float            # 1 + 2 max(0, sqrt((mu_eff - 1) / (n + 1)) - 1) + c_sigma (eq. 55)
    c_c: float                # (4 + mu_eff / n) / (n + 4 + 2 mu_eff / n) (eq. 56)
    c_1: float                # alpha_cov / ((n + 1.3)^2 + mu_eff) (eq. 57)
    c_mu: float               # min(1 - c_1, alpha_cov (1/4 + mu_eff + 1/mu_eff - 2) / ...) (58)
    chi_n: float              # E||N(0, I)|| ~ sqrt(n) (1 - 1/(4n) + 1/(21 n^2))
    eigen_interval: int       # generations between eigendecompositions (Appendix B.2)
    history: int              # 10 + ceil(30 n / lambda): the tolfun / equal-costs window
    kth: int                  # ceil(0.1 + lambda / 4): equal-costs' k-th best (1-based)
    # derived, once per strategy
    rows: int                 # samples in the covariance update: lambda (active) or mu
    negative: int             # the first sample with a negative weight (rows if none)
    mu_weights: np.ndarray    # w_1..w_mu, the recombination weights (eq. 41)
    rank_weights: np.ndarray  # c_mu w_1..c_mu w_rows (eq. 47's rank-mu term)
    sigma_path: float         # sqrt(c_sigma (2 - c_sigma) mu_eff) (eq. 43)
    c_path: float             # sqrt(c_c (2 - c_c) mu_eff) (eq. 45)
    decay: float              # 1 - c_1 - c_mu sum_j w_j, eq. (47) without delta(h_sigma)
    h_limit: float            # (1.4 + 2 / (n + 1)) E||N(0, I)|| (h_sigma)


def default_population(n: int) -> int:
    """lambda = 4 + floor(3 ln n) (eq. 48)."""
    return 4 + int(math.floor(3.0 * math.log(n)))


def strategy(n: int, lam: int, weights: str = "active", eigen_interval: int = 0) -> Strategy:
    """The default strategy parameters of the tutorial's Table 1 for n and lambda."""
    mu = lam // 2
    # preliminary weights w'_i = ln((lambda + 1) / 2) - ln i, i = 1..lambda (eq. 49)
    prime = math.log((lam + 1) / 2.0) - np.log(np.arange(1, lam + 1, dtype=np.float64))
    positive, negative = prime[:mu], prime[mu:]
    mu_eff = float(positive.sum() ** 2 / np.sum(positive ** 2))
    c_1 = ALPHA_COV / ((n + 1.3) ** 2 + mu_eff)                                     # (57)
    c_mu = min(1.0 - c_1, ALPHA_COV * (0.25 + mu_eff + 1.0 / mu_eff - 2.0)
               / ((n + 2.0) ** 2 + ALPHA_COV * mu_eff / 2.0))                       # (58)
    w = np.zeros(lam)
    w[:mu] = positive / positive.sum()                                              # (53) w' >= 0
    below = negative < 0
    if weights == "active" and below.any():
        # the negative weights' scale: min(alpha_mu^-, alpha_mueff^-, alpha_posdef^-) (50)-(52)
        neg = negative[below]
        mu_eff_minus = float(neg.sum() ** 2 / np.sum(neg ** 2))
        alpha_mu = 1.0 + c_1 / c_mu
        alpha_mu_eff = 1.0 + 2.0 * mu_eff_minus / (mu_eff + 2.0)
        alpha_posdef = (1.0 - c_1 - c_mu) / (n * c_mu)
        scale = min(alpha_mu, alpha_mu_eff, alpha_posdef)
        w[mu:][below] = scale * neg / np.abs(neg).sum()                             # (53) w' < 0
    c_sigma = (mu_eff + 2.0) / (n + mu_eff + 5.0)                                   # (55)
    d_sigma = 1.0 + 2.0 * max(0.0, math.sqrt((mu_eff - 1.0) / (n + 1.0)) - 1.0) + c_sigma
    c_c = (4.0 + mu_eff / n) / (n + 4.0 + 2.0 * mu_eff / n)                         # (56)
    chi_n = math.sqrt(n) * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n))
    lazy = max(1, int(math.floor(1.0 / (10.0 * n * (c_1 + c_mu)))))
    rows = lam if w[-1] < 0 else mu  # positive weights only: the mu best
    first_negative = np.flatnonzero(w < 0)
    return Strategy(n=n, lam=lam, mu=mu, weights=w, mu_eff=mu_eff, c_m=1.0, c_sigma=c_sigma,
                    d_sigma=d_sigma, c_c=c_c, c_1=c_1, c_mu=c_mu, chi_n=chi_n,
                    eigen_interval=eigen_interval or lazy,
                    history=10 + int(math.ceil(30.0 * n / lam)),
                    kth=int(math.ceil(0.1 + lam / 4.0)), rows=rows,
                    negative=int(first_negative[0]) if first_negative.size else rows,
                    mu_weights=w[:mu].copy(), rank_weights=c_mu * w[:rows],
                    sigma_path=math.sqrt(c_sigma * (2.0 - c_sigma) * mu_eff),
                    c_path=math.sqrt(c_c * (2.0 - c_c) * mu_eff),
                    decay=1.0 - c_1 - c_mu * float(w.sum()),
                    h_limit=(1.4 + 2.0 / (n + 1.0)) * chi_n)


@dataclass(frozen=True, kw_only=True)
class State(StateBase):
    width: np.ndarray                  # upper - lower: x = lower + width u
    strategy: Strategy                 # the constants of the present population size
    mean: np.ndarray | None            # m in unit coordinates; None: drawn at the next ask
    sigma: float                       # the step size
    C: np.ndarray                      # the covariance matrix (n, n)
    B: np.ndarray                      # its eigenvectors at the last decomposition (columns)
    D: np.ndarray                      # the square roots of its eigenvalues then
    BD: np.ndarray                     # B diag(D): y = BD z (eq. 39)
    p_sigma: np.ndarray                # the conjugate evolution path (eq. 43)
    p_c: np.ndarray                    # the evolution path (eq. 45)
    generation: int = 0                # generations told since the last (re)start: g
    eigen_generation: int = 0          # the generation of the last eigendecomposition
    condition: float = 1.0             # the condition number of C then
    best_costs: np.ndarray             # the best cost of each of the last `history` generations
                                       # (a ring: generation g in slot g mod history)
    equal_costs: np.ndarray            # whether its best and kth best were equal, per generation
    restarts: int = 0                  # IPOP restarts so far
    told: int = 0                      # rows told so far (IPOP's share of max_evaluations)
    stopped_by: str = ""               # the criterion that ended the last strategy
    pending: np.ndarray | None = None  # the steps y_k (repaired) of the rows last asked


def init(params: Params, lower: np.ndarray, upper: np.ndarray,
         rng: np.random.Generator) -> tuple[State, np.ndarray]:
    lower, upper = as_bounds(lower, upper)
    n = lower.shape[0]
    lam = params.population_size or default_population(n)
    fresh = _fresh(params, strategy(n, lam, params.weights, params.eigen_interval), None)
    state = State(lower=lower, upper=upper, best_x=lower.copy(), width=upper - lower, **fresh)
    return ask(params, state, rng)


def _fresh(params: Params, s: Strategy, mean: np.ndarray | None) -> dict:
    """A (re)started strategy's fields: C = I, p_sigma = p_c = 0, sigma = sigma0."""
    n = s.n
    eye = np.eye(n)
    return {"strategy": s, "mean": mean, "sigma": float(params.sigma_fraction), "C": eye,
            "B": eye, "D": np.ones(n), "BD": eye, "p_sigma": np.zeros(n),
            "p_c": np.zeros(n), "generation": 0, "eigen_generation": 0, "condition": 1.0,
            "best_costs": np.full(s.history, np.inf), "equal_costs": np.zeros(s.history, bool),
            "pending": None}


def ask(params: Params, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    s = state.strategy
    mean = state.mean
    if mean is None:  # a (re)start: the mean uniform in the box (unit coordinates)
        mean = rng.random(s.n)
    # sampling: z_k ~ N(0, I) (38), y_k = B D z_k (39), u_k = m + sigma y_k (40)
    Y = rng.standard_normal((s.lam, s.n)) @ state.BD.T
    U = mean + state.sigma * Y
    U, Y = repair(U, Y, mean, state.sigma, state.B, state.D)
    X = clip_to_box(state.lower + state.width * U, state.lower, state.upper)
    return evolve(state, mean=mean, pending=Y), X


def whitened(Y: np.ndarray, B: np.ndarray, D: np.ndarray) -> np.ndarray:
    """The rows of Y in the frame where C is the identity: D^(-1) B^T y (its norm is the
    Mahalanobis length ||C^(-1/2) y||; B C^(-1/2)-rotates it back: C^(-1/2) y = B that)."""
    return (Y @ B) / D


def injection_bound(n: int) -> float:
    """The largest Mahalanobis length of an injected step: sqrt(n) + 2n / (n + 2)
    (Hansen 2011, "Injecting external solutions into CMA-ES")."""
    return math.sqrt(n) + 2.0 * n / (n + 2.0)


def repair(U: np.ndarray, Y: np.ndarray, mean: np.ndarray, sigma: float, B: np.ndarray,
           D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project the rows of U outside the unit box onto it; their steps y = (u - m) / sigma
    shortened to a Mahalanobis length ||C^(-1/2) y|| <= injection_bound(n), and u = m +
    sigma y again (on the segment from m to the projection: inside the box)."""
    if U.min() >= 0.0 and U.max() <= 1.0:  # every sample inside (NaN is not): none to repair
        return U, Y
    projected = np.clip(U, 0.0, 1.0)
    moved = np.flatnonzero((projected != U).any(axis=1))
    if moved.size == 0:
        return U, Y
    steps = (projected[moved] - mean) / sigma
    W = whitened(steps, B, D)
    length = np.sqrt(np.einsum("ij,ij->i", W, W))
    bound = injection_bound(U.shape[1])
    long = length > bound
    if long.any():
        steps[long] *= (bound / length[long])[:, None]
        projected[moved[long]] = np.clip(mean + sigma * steps[long], 0.0, 1.0)
    Y = Y.copy()
    Y[moved] = steps
    return projected, Y


def tell(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    fitness = np.asarray(fitness, dtype=np.float64)
    s = state.strategy
    order = stable_order(fitness)
    ranked = fitness[order]
    changes: dict = {"iteration": state.iteration + (1 if state.initialised else 0),
                     "initialised": True, "pending": None, "told": state.told + len(fitness)}
    # the best so far (strict improvement; the first population sets it even if all +inf)
    if ranked[0] < state.best_f or not state.initialised:
        changes.update(best_x=np.array(X[order[0]], dtype=np.float64), best_f=float(ranked[0]))
    changes.update(update(s, state, state.pending[order]))
    # the windows of the stop criteria (rings: slot g mod history): the best cost, and
    # whether it equals the kth best, of each of the last `history` generations
    slot = state.generation % s.history
    changes["best_costs"] = state.best_costs.copy()
    changes["best_costs"][slot] = ranked[0]
    changes["equal_costs"] = state.equal_costs.copy()
    changes["equal_costs"][slot] = ranked[0] == ranked[s.kth - 1]
    # flat fitness: sigma up by exp(0.2 + c_sigma / d_sigma), not above sigma0 (Appendix C)
    if ranked[0] == ranked[int(math.ceil(FLAT_FRACTION * s.lam)) - 1]:
        changes["sigma"] = min(changes["sigma"] * math.exp(0.2 + s.c_sigma / s.d_sigma),
                               max(changes["sigma"], params.sigma_fraction))
    state = evolve(state, **changes)
    if params.restarts == "ipop":
        criterion = stop_criterion(params, state, ranked)
        if criterion:
            return restart(params, state, criterion)
    return state


def update(s: Strategy, state: State, Y: np.ndarray) -> dict:
    """One generation's update from the steps Y sorted best first (eqs. 41-47, lazy B, D)."""
    sigma = state.sigma
    # selection and recombination: <y>_w = sum_{i<=mu} w_i y_{i:lambda} (41), m (42)
    y_w = s.mu_weights @ Y[:s.mu]
    mean = state.mean + s.c_m * sigma * y_w
    # step-size control: p_sigma (43) with C^(-1/2) <y>_w = B D^(-1) B^T <y>_w, sigma (44)
    p_sigma = (1.0 - s.c_sigma) * state.p_sigma + \
        s.sigma_path * (state.B @ ((y_w @ state.B) / state.D))
    norm_p_sigma = math.sqrt(float(p_sigma @ p_sigma))
    sigma = sigma * math.exp(s.c_sigma / s.d_sigma * (norm_p_sigma / s.chi_n - 1.0))
    # h_sigma: 1 if ||p_sigma|| / sqrt(1 - (1 - c_sigma)^(2 (g + 1))) < (1.4 + 2/(n+1)) E||N||
    h_sigma = h_sigma_of(s, norm_p_sigma, state.generation)
    # covariance matrix adaptation: p_c (45), the weights w° (46), C (47)
    p_c = (1.0 - s.c_c) * state.p_c + (h_sigma * s.c_path) * y_w
    C = covariance(s, state.C, state.B, state.D, p_c, Y, h_sigma)
    changes = {"mean": mean, "sigma": sigma, "p_sigma": p_sigma, "p_c": p_c, "C": C,
               "generation": state.generation + 1}
    # the lazy update of B and D (Appendix B.2)
    if state.generation + 1 - state.eigen_generation >= s.eigen_interval:
        changes.update(decompose(C), eigen_generation=state.generation + 1)
    return changes


def h_sigma_of(s: Strategy, norm_p_sigma: float, generation: int) -> float:
    """The stall of p_c's update (Appendix A): 1.0 or 0.0; ``generation`` is g, counted from 0."""
    correction = math.sqrt(1.0 - (1.0 - s.c_sigma) ** (2 * (generation + 1)))
    return 1.0 if norm_p_sigma / correction < s.h_limit else 0.0


def covariance(s: Strategy, C: np.ndarray, B: np.ndarray, D: np.ndarray, p_c: np.ndarray,
               Y: np.ndarray, h_sigma: float) -> np.ndarray:
    """Eq. (47): (1 + c_1 delta(h_sigma) - c_1 - c_mu sum w_j) C + c_1 p_c p_c^T
    + c_mu sum_i w°_i y_i y_i^T, with delta(h) = (1 - h) c_c (2 - c_c) and the weights w°
    of eq. (46): w_i, times n / ||C^(-1/2) y_i||^2 where w_i < 0. ``Y`` sorted best first."""
    Yr = Y[:s.rows]
    w_o = s.rank_weights
    if s.negative < s.rows:  # active: the negative weights rescaled by n / ||C^(-1/2) y||^2
        Z = whitened(Yr[s.negative:], B, D)
        squared = np.maximum(np.einsum("ij,ij->i", Z, Z), 1e-300)  # y = 0 adds nothing anyway
        w_o = w_o.copy()
        w_o[s.negative:] *= s.n / squared
    decay = s.decay + s.c_1 * (1.0 - h_sigma) * s.c_c * (2.0 - s.c_c)
    return decay * C + s.c_1 * np.outer(p_c, p_c) + (Yr.T * w_o) @ Yr


def decompose(C: np.ndarray) -> dict:
    """C = B D^2 B^T (eigh of its lower triangle), eigenvalues floored at 1e-300 and at
    max / 1e20 (a C made numerically singular still samples), and what sampling needs."""
    values, B = np.linalg.eigh(C)
    top = float(values[-1])
    top = top if math.isfinite(top) and top > 0 else 1.0
    values = np.maximum(values, max(top * 1e-20, 1e-300))
    D = np.sqrt(values)
    return {"B": B, "D": D, "BD": B * D, "condition": float(values[-1] / values[0])}


def stop_criterion(params: Params, state: State, ranked: np.ndarray) -> str:
    """The first termination criterion of Appendix B.3 (and Auger & Hansen 2005) that
    holds after the update, or "". ``ranked``: this generation's costs, best first."""
    s, g = state.strategy, state.generation
    full = g >= s.history
    if full and _below_range(state.best_costs, ranked, params.tolfun):
        return "tolfun"
    sigma, mean = state.sigma, state.mean
    spread = sigma * np.sqrt(state.C.diagonal())
    tolx = params.tolx * params.sigma_fraction
    if spread.max() < tolx and sigma * np.abs(state.p_c).max() < tolx:
        return "tolx"
    if state.condition > params.max_condition:
        return "condition"
    i = g % s.n  # one principal axis a generation, in turn
    if (mean + (0.1 * sigma * state.D[i]) * state.B[:, i] == mean).all():
        return "noeffectaxis"
    if (mean == mean + 0.2 * spread).any():
        return "noeffectcoord"
    if full and np.count_nonzero(state.equal_costs) > s.history / 3.0:
        return "equalfunvals"
    return ""


def _below_range(history: np.ndarray, ranked: np.ndarray, tolerance: float) -> bool:
    """max - min of both below ``tolerance``, for finite values (an infinite one never is:
    no inf - inf)."""
    high = max(float(history.max()), float(ranked[-1]))
    low = min(float(history.min()), float(ranked[0]))
    return math.isfinite(high) and math.isfinite(low) and high - low < tolerance


def restart(params: Params, state: State, criterion: str) -> State:
    """IPOP: lambda times population_factor (at most ``max_population_size``, and at most
    the evaluations ``max_evaluations`` leaves, at least 2), a fresh strategy; the mean is
    drawn at the next ask. The best so far and the counters are kept."""
    s = state.strategy
    cap = params.max_population_size or max_population(params, s.n)
    lam = min(max(s.lam, int(round(s.lam * params.population_factor))), max(cap, s.lam))
    if params.max_evaluations is not None:  # the last strategy fits in the budget
        lam = max(2, min(lam, params.max_evaluations - state.told))
    fresh = _fresh(params, strategy(s.n, lam, params.weights, params.eigen_interval), None)
    return evolve(state, restarts=state.restarts + 1, stopped_by=criterion, **fresh)


def max_population(params: Params, n: int) -> int:
    """IPOP's default cap: lambda_0 x population_factor^9, the nine increases of Auger and
    Hansen's and pycma's restarts (lambda_0 = 14 in 30-D grows to 7,168)."""
    first = params.population_size or default_population(n)
    return int(round(first * params.population_factor ** 9))


ALGORITHM = Algorithm(name="cmaes", label="CMA-ES", Params=Params, init=init, ask=ask,
                      tell=tell)
