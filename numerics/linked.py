"""numba's on-disk cache for a module whose compiled functions call another file's.

numba keys a file's cached machine code on that file alone, yet a compiled function that
calls another module's compiled function carries that callee inside its own machine code:
edit the callee's file and the caller's cache is stale. ``cache_is_fresh`` keeps the
sha256 of every source a module links beside numba's in-tree cache and, when it changes,
marks the module modified (its mtime: numba's documented trigger for recompiling a file's
functions). Where the package cannot be written the module compiles in each process
instead (``cache=False``).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def sources_digest(sources: tuple[Path, ...]) -> str:
    """sha256 over the sha256 of each source, in order."""
    total = hashlib.sha256()
    for path in sources:
        total.update(hashlib.sha256(path.read_bytes()).digest())
    return total.hexdigest()


def cache_is_fresh(stamp: Path, source: Path, sources: tuple[Path, ...]) -> bool:
    """Whether ``source``'s compiled functions may use numba's cache: True once its cache
    is known to be compiled against the present ``sources`` (those its functions link,
    itself included). A new digest is recorded in ``stamp`` after ``source``'s mtime is
    moved on, so that numba recompiles it; False where either cannot be written."""
    digest = sources_digest(sources)
    try:
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return True
        stamp.parent.mkdir(exist_ok=True)
        os.utime(source)  # a modified source: numba drops this file's cached functions
        tmp = stamp.with_name(f"{stamp.name}.{os.getpid()}.tmp")
        tmp.write_text(digest + "\n")
        tmp.replace(stamp)
        return True
    except OSError:
        return False


def linked_cache(module_file: str, *linked: str | Path) -> bool:
    """``cache_is_fresh`` for the module at ``module_file`` whose compiled functions call
    those of the ``linked`` files: its stamp in its ``__pycache__``, its own source and the
    linked ones digested. The value for its functions' ``@njit(cache=...)``."""
    source = Path(module_file).resolve()
    return cache_is_fresh(source.parent / "__pycache__" / f"{source.stem}.sources.sha256",
                          source, (source, *(Path(p).resolve() for p in linked)))
