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


def register(algorithm: str, kind: str, loop: Loop | str) -> None:
    """Make ``loop`` the fused loop of ``algorithm`` on problems of ``kind``."""
    FUSED[(algorithm, kind)] = loop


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
