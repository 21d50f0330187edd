"""``njit`` for the suite's compiled kernels, with a cache that cannot go stale across files.

numba's on-disk cache (``cache=True``) is keyed on the source of the file that defines a
function, and on nothing else. The kernels call, and inline, functions of other files (the
optimizers' sweeps inline the terrain cost of ``problems/terrain/kernel.py``): after an edit
or a ``git checkout`` that changed only the callee's file, the caller's cached machine code
would keep the old callee, and a sweep would price with a cost the source no longer has.

Here every kernel's cache stamp also covers the source of every file in ``KERNEL_FILES``:
any change to any of them recompiles all of them. The stamp is numba's own (the sha256 of
the defining file) combined with those files' sha256; a kernel file outside the list is
refused at decoration, and tests/test_jit.py checks that the list names exactly the files
that compile with ``cache=True``. ``LINKED_FILES`` are stamped too: code the kernels call by
symbol (``algorithms/pcg_blocks.py``, compiled by LLVM apart), whose signature a cached
caller must match. Import ``njit`` from here, never from numba, in a kernel.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from numba import njit as _numba_njit
from numba.core import caching

ROOT = Path(__file__).resolve().parent
KERNEL_FILES = (
    "algorithms/acvdepso_kernel.py",
    "algorithms/de_kernel.py",
    "algorithms/fermat_weber_kernel.py",
    "algorithms/ga_kernel.py",
    "algorithms/normal.py",
    "algorithms/numpy_float.py",
    "algorithms/pso_kernel.py",
    "algorithms/redraw_kernel.py",
    "algorithms/shade_kernel.py",
    "algorithms/swarm_kernel.py",
    "algorithms/uniform.py",
    "problems/terrain/kernel.py",
)
LINKED_FILES = ("algorithms/pcg_blocks.py",)  # called by symbol from the kernels


def kernels_digest() -> bytes:
    """sha256 over the sources of every kernel and linked file (each file's hash, in
    order)."""
    stats = tuple((ROOT / name).stat() for name in KERNEL_FILES + LINKED_FILES)
    return _digest(tuple((s.st_mtime_ns, s.st_size) for s in stats))


@functools.lru_cache(maxsize=8)
def _digest(stamps: tuple) -> bytes:  # keyed on the files' times and sizes, as numba's hash
    total = hashlib.sha256()
    for name in KERNEL_FILES + LINKED_FILES:
        total.update(hashlib.sha256((ROOT / name).read_bytes()).digest())
    return total.digest()


def _ours(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().relative_to(ROOT).as_posix() in KERNEL_FILES
    except ValueError:
        return False


class _WholeStamp:
    """A locator mixin: this package's kernels are stamped with every kernel file's source."""

    def get_source_stamp(self):
        return hashlib.sha256(super().get_source_stamp() + kernels_digest()).digest()

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _ours(py_file):
            return None  # another package's function: numba's own locators
        return super().from_function(py_func, py_file)


class _UserProvided(_WholeStamp, caching.UserProvidedCacheLocator):
    pass


class _InTree(_WholeStamp, caching.InTreeCacheLocator):
    pass


class _UserWide(_WholeStamp, caching.UserWideCacheLocator):
    pass


def _register() -> None:
    """Put this package's locators first, in numba's own order (NUMBA_CACHE_DIR, then next
    to the source, then the user-wide directory)."""
    classes = caching.CacheImpl._locator_classes
    if _UserProvided not in classes:
        classes[:0] = [_UserProvided, _InTree, _UserWide]


_register()


def njit(*args, **kwargs):
    """numba's ``njit``; with ``cache=True`` the function's file must be in ``KERNEL_FILES``."""
    if kwargs.get("cache"):
        def decorate(function):
            if not _ours(function.__code__.co_filename):
                raise ValueError(f"uavbench.jit: {function.__code__.co_filename} compiles with "
                                 f"cache=True but is not in KERNEL_FILES")
            return _numba_njit(*args, **kwargs)(function)
        return decorate
    return _numba_njit(*args, **kwargs)
