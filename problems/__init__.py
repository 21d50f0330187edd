"""Problems behind one batched interface (``problems.base.Problem``), and their registry.

Each registry value builds a problem from its config fields (``configs/problem/*.yaml``).
"""

from __future__ import annotations

from collections.abc import Callable

from problems.base import Problem
from problems.benchmarks import Rastrigin, Sphere

PROBLEMS: dict[str, Callable[..., Problem]] = {
    "sphere": Sphere,
    "rastrigin": Rastrigin,
}


def get_problem_factory(kind: str) -> Callable[..., Problem]:
    try:
        return PROBLEMS[kind]
    except KeyError:
        raise ValueError(f"problem.kind: unknown kind {kind!r}; known: {sorted(PROBLEMS)}") from None
