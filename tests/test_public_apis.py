"""The package leans on public APIs only, and its algorithms never see a problem."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP = {"tests", ".venv", ".ci-venv", "results", "outputs", "multirun", "build", "docs"}

# modules the package must not import: other projects' internals and hand-written IR
FORBIDDEN_MODULES = ("llvmlite", "numba.core", "numba.extending", "numba.np", "numba.cpython",
                     "numba.misc", "numba.typed.typedobjectutils")
# the numerical rooms reach no C struct: no ctypes there (the sweep's prctl call is libc's)
NUMERICAL = ("algorithms", "problems", "fused", "numerics")
# names that reach into numpy's or numba's private state
FORBIDDEN_NAMES = {"carray", "farray", "_locator_classes", "from_address", "state_address",
                   "_state_words", "NRT_incref"}


def package_files() -> list[Path]:
    return sorted(p for p in ROOT.rglob("*.py")
                  if not SKIP & set(p.relative_to(ROOT).parts[:-1]))


def imports(tree: ast.AST) -> list[str]:
    """Every module a file imports, at module level or inside a function."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            found += [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
    return found


def test_no_private_internals_of_numpy_or_numba():
    offences = []
    for path in package_files():
        tree = ast.parse(path.read_text(), str(path))
        numerical = path.relative_to(ROOT).parts[0] in NUMERICAL
        for module in imports(tree):
            bad_modules = FORBIDDEN_MODULES + (("ctypes",) if numerical else ())
            if any(module == bad or module.startswith(bad + ".") for bad in bad_modules):
                offences.append(f"{path.relative_to(ROOT)} imports {module}")
        for node in ast.walk(tree):
            name = node.attr if isinstance(node, ast.Attribute) else \
                node.id if isinstance(node, ast.Name) else None
            if name in FORBIDDEN_NAMES:
                offences.append(f"{path.relative_to(ROOT)}:{node.lineno} uses {name}")
    assert not offences, "\n".join(offences)


def test_the_checker_sees_a_forbidden_import_inside_a_function():
    tree = ast.parse("def f():\n    import ctypes\n    from numba.core import caching\n")
    assert {"ctypes", "numba.core", "numba.core.caching"} <= set(imports(tree))


def test_algorithms_never_import_problems_nor_name_the_terrain():
    offences = []
    for path in sorted((ROOT / "algorithms").rglob("*.py")):
        text = path.read_text()
        for module in imports(ast.parse(text, str(path))):
            if module.startswith(("uavbench.problems", "uavbench.fused")):
                offences.append(f"{path.relative_to(ROOT)} imports {module}")
        if '"terrain"' in text:
            offences.append(f'{path.relative_to(ROOT)} names "terrain"')
    assert not offences, "\n".join(offences)


def test_the_algorithm_contract_carries_no_problem_hooks():
    from dataclasses import fields

    from uavbench.algorithms.base import Algorithm

    names = {f.name for f in fields(Algorithm)}
    assert names == {"name", "label", "Params", "init", "ask", "tell", "best", "reconstructed"}
