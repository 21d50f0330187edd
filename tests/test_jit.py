"""``uavbench.jit``: a kernel's numba cache is stamped with every kernel file's source.

numba stamps a cached function with its own file only; the sweeps inline the terrain cost
from another file, so without the wider stamp an edit of the cost alone would leave the
sweeps' cached machine code pricing with the old cost.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from uavbench import jit

ROOT = Path(jit.__file__).resolve().parent
SKIP = {".venv", ".ci-venv", "build", "tests", ".git", "results", "outputs"}


def test_the_list_names_exactly_the_files_that_compile_with_a_cache():
    cached = sorted(p.relative_to(ROOT).as_posix() for p in ROOT.rglob("*.py")
                    if not SKIP & set(p.relative_to(ROOT).parts)
                    and "cache=True" in p.read_text(encoding="utf-8") and p.name != "jit.py")
    assert cached == sorted(jit.KERNEL_FILES)


def _locator(dispatcher):
    dispatcher.enable_caching()
    return dispatcher._cache._impl.locator


def test_a_sweeps_cache_stamp_changes_with_the_cost_kernels_source(monkeypatch):
    from uavbench.algorithms.pso_kernel import sync_terrain_sweep

    locator = _locator(sync_terrain_sweep)
    assert isinstance(locator, jit._WholeStamp)
    before = locator.get_source_stamp()
    assert locator.get_source_stamp() == before  # stable while nothing changes
    # another kernel file's source changes (here: its digest): the sweep's stamp changes
    monkeypatch.setattr(jit, "kernels_digest", lambda: b"another cost kernel")
    assert locator.get_source_stamp() != before


def test_a_cached_kernel_outside_the_list_is_refused():
    def stray(x):
        return x

    with pytest.raises(ValueError, match="not in KERNEL_FILES"):
        jit.njit(cache=True)(stray)
    assert jit.njit(stray)(3) == 3  # without a cache, any function compiles


def test_the_stamp_covers_the_code_the_kernels_link_by_symbol(tmp_path, monkeypatch):
    # pcg_blocks.py is compiled by LLVM apart and called by name: its source is stamped
    assert "algorithms/pcg_blocks.py" in jit.LINKED_FILES
    for name in jit.LINKED_FILES:
        assert "cache=True" not in (ROOT / name).read_text(encoding="utf-8")
    copy = tmp_path / "tree"
    for name in jit.KERNEL_FILES + jit.LINKED_FILES:
        (copy / name).parent.mkdir(parents=True, exist_ok=True)
        (copy / name).write_bytes((ROOT / name).read_bytes())
    monkeypatch.setattr(jit, "ROOT", copy)
    before = jit.kernels_digest()
    linked = copy / jit.LINKED_FILES[0]
    linked.write_text(linked.read_text(encoding="utf-8") + "\n# edited\n", encoding="utf-8")
    assert jit.kernels_digest() != before
