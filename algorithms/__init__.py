"""Optimizers behind one ask/tell interface (``algorithms.base``), and their registry.

Adding an optimizer: one file with ``Params``, ``State``, ``init/ask/tell/best`` and an
``ALGORITHM`` entry; one line below; one ``configs/algorithm/<name>.yaml``.
"""

from __future__ import annotations

from algorithms import fwlpso, pso, spso
from algorithms.base import Algorithm

ALGORITHMS: dict[str, Algorithm] = {
    "pso": pso.ALGORITHM,
    "spso": spso.ALGORITHM,
    "fwlpso": fwlpso.ALGORITHM,
}


def get_algorithm(name: str) -> Algorithm:
    """The registry entry for ``name``; an unknown name is refused with the known ones."""
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise ValueError(f"algorithm: unknown name {name!r}; known: {sorted(ALGORITHMS)}") from None
