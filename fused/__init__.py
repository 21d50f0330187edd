"""Fused loops: an optimizer's iterations compiled together with a problem kind's cost.

An algorithm never sees a problem, and a problem never knows which optimizer asks; a fused
loop knows both. ``FUSED`` maps (algorithm name, problem kind) to such a loop, and only the
runner consults it (``experiments.runner.run``). A loop does whole iterations of the
algorithm on the problem and gives the numbers the generic ask -> evaluate -> tell loop
gives: the same draws, the same float operations, the same state (the kernels tier of the
tests checks each entry against the generic loop).

A loop is ``loop(params, state, rng, problem, iterations, evaluations) -> Iterations | None``:
at most ``iterations`` more iterations, stopping after the one that reaches ``evaluations``
more rows (either may be None); None when it declines (the runner then asks and tells).
``Iterations`` is (the new state, every cost it priced in order, the rows priced in each
iteration, the best cost after each iteration); the runner checks and counts every cost.

A plug-in problem kind registers its own loops with ``register``. Nothing here is used
when ``UAVBENCH_KERNELS=off`` or when the self-check of compiled draws fails
(``uavbench.numerics``).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

import numpy as np

from uavbench.numerics import draws_agree, kernels_enabled

# (state, every cost in order, the rows priced in each iteration, the best after each)
Iterations = tuple[Any, np.ndarray, np.ndarray, np.ndarray]
Loop = Callable[..., Iterations | None]

# (algorithm, problem kind) -> the loop, or "module:attribute" (imported on first use: numba
# loads only when a fused loop runs)
FUSED: dict[tuple[str, str], Loop | str] = {
    ("pso", "terrain"): "uavbench.fused.terrain:pso_iterations",
    ("spso", "terrain"): "uavbench.fused.terrain:pso_iterations",
    ("de", "terrain"): "uavbench.fused.terrain:de_iterations",
    ("acvdepso", "terrain"): "uavbench.fused.terrain_acvdepso:acvdepso_iterations",
    ("fwlpso", "terrain"): "uavbench.fused.terrain_swarm:fwlpso_iterations",
    ("llso", "terrain"): "uavbench.fused.terrain_swarm:llso_iterations",
    ("tpcso", "terrain"): "uavbench.fused.terrain_swarm:tpcso_iterations",
    ("ga", "terrain"): "uavbench.fused.terrain_ga:ga_iterations",
    ("lshade", "terrain"): "uavbench.fused.terrain_shade:lshade_iterations",
    ("jso", "terrain"): "uavbench.fused.terrain_shade:jso_iterations",
}


# What the generic ask -> evaluate -> tell loop of an algorithm costs beyond its fused loop:
# (seconds a generation, seconds a row priced), warm, measured on a 2-core AMD EPYC VM over
# table2_embedded and suite runs (`uavbench bench --protocol` section 3 measures the ratio
# anew). DE and SPSO's generic loops handle trials or particles one group at a time; the
# others' one whole population. With ``COMPILE_S``, what compiling one more loop costs in a
# sweep's warm-up on the same VM (37 s for GA's, LL-PSO's, TPCSO's, ACVDEPSO's and
# FWL-PSO's together; 11-25 s each alone in a fresh process), a sweep compiles a loop only
# where its runs repay it (``experiments.warmup.plan_fused``). An algorithm not here is
# assumed to repay it.
GENERIC_OVERHEAD: dict[str, tuple[float, float]] = {
    "de": (0.0, 15e-6), "spso": (0.0, 130e-6), "ga": (400e-6, 0.0), "pso": (200e-6, 0.0),
    "llso": (330e-6, 0.0), "tpcso": (320e-6, 0.0), "acvdepso": (450e-6, 0.0),
    "fwlpso": (300e-6, 0.0), "lshade": (190e-6, 0.0), "jso": (185e-6, 0.0),
}
COMPILE_S = 8.0


def register(algorithm: str, kind: str, loop: Loop | str,
             overhead: tuple[float, float] | None = None) -> None:
    """Make ``loop`` the fused loop of ``algorithm`` on problems of ``kind``; ``overhead``:
    what the generic loop costs beyond it, (seconds a generation, seconds a row), if known
    (``GENERIC_OVERHEAD``; unknown: a sweep always compiles the loop)."""
    FUSED[(algorithm, kind)] = loop
    if overhead is not None:
        GENERIC_OVERHEAD[algorithm] = overhead


def problem_kind(problem: Any) -> str | None:
    """A problem's kind: its ``kind`` attribute (the key of its registry entry), or None."""
    kind = getattr(problem, "kind", None)
    return kind if isinstance(kind, str) else None


def fused_loop(algorithm: str, problem: Any) -> Loop | None:
    """The fused loop for ``algorithm`` on ``problem``, or None (the generic loop)."""
    entry = FUSED.get((algorithm, problem_kind(problem) or ""))
    if entry is None or not kernels_enabled() or not draws_agree():
        return None
    if isinstance(entry, str):
        module, _, attribute = entry.partition(":")
        entry = getattr(importlib.import_module(module), attribute)
    return entry


def iterations_left(iterations: int | None, evaluations: int | None, rows: int) -> int:
    """Whole iterations of ``rows`` evaluations each until either budget left is reached
    (the iteration that reaches the evaluations ends the run, as the runner's)."""
    counts = [left for left in (iterations, None if evaluations is None
                                else -(-evaluations // rows)) if left is not None]
    return max(0, min(counts)) if counts else 0
