"""Problems behind one batched interface (``problems.base.Problem``), and their registry.

Each registry value builds a problem from its config fields (``configs/problem/*.yaml``).
"""

from __future__ import annotations

from collections.abc import Callable

from problems.base import Problem
from problems.benchmarks import Rastrigin, Sphere
from problems.facade import make_player_problem
from problems.terrain import make_problem as make_terrain_problem

PROBLEMS: dict[str, Callable[..., Problem]] = {
    "sphere": Sphere,
    "rastrigin": Rastrigin,
    "facade": make_player_problem,
    "terrain": make_terrain_problem,
}


def get_problem_factory(kind: str) -> Callable[..., Problem]:
    try:
        return PROBLEMS[kind]
    except KeyError:
        raise ValueError(f"problem.kind: unknown kind {kind!r}; "
                         f"known: {sorted(PROBLEMS)}") from None


def build_problem(config: dict, encoding: str | None = None) -> Problem:
    """Build a problem from its config fields (``kind`` picks the factory).

    ``encoding`` (from the algorithm's config: SPSO searches spherical segment vectors)
    replaces the problem's own ``encoding`` field where the problem has one.
    """
    fields = {k: v for k, v in dict(config).items() if k != "kind"}
    if "kind" not in config:
        raise ValueError(f"problem: missing field 'kind'; known kinds: {sorted(PROBLEMS)}")
    if encoding is not None and "encoding" in fields:
        fields["encoding"] = encoding
    factory = get_problem_factory(config["kind"])
    try:
        return factory(**fields)
    except TypeError as error:
        raise ValueError(f"problem {config.get('name', config['kind'])!r}: {error}") from None
