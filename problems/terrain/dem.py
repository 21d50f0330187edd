"""Digital elevation models (DEMs): loading, cleaning, locating and caching (docs/fidelity.md §P4).

A DEM is a 2-D array ``H[row, col]`` of ground elevation in metres. x is the column axis and
y the row axis, both 1-based grid cells as in the reference code, so the ground under (x, y)
is ``H[round(y) - 1, round(x) - 1]`` with MATLAB's round (halves away from zero).

Every loader returns float64: a float32 GeoTIFF (or an int16 array) is cast to float64, which
is exact, and every cost is computed in float64 (the reference adds z + ground in single
precision; the two differ by about 1e-8 relative on finite costs). Negative elevations (sea)
and nodata cells (non-finite values, or GDAL's float32 nodata -3.4e38) are set to 0.

Where DEM files live, first hit wins: an explicit ``data_dir`` (from the config), the
environment variable ``UAVBENCH_DATA_DIR``, the per-user cache ``$XDG_CACHE_HOME/uavbench/dem``
(``~/.cache/uavbench/dem`` when XDG_CACHE_HOME is unset). ``uavbench download``
fills that directory.
"""

from __future__ import annotations

import functools
import logging
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from uavbench.paths import DATA_DIR_ENV, dem_directory

EMBEDDED = "jacksboro"              # matplotlib's sample DEM (344 x 403, int16 metres)
NODATA_BELOW = -1.0e30              # values at or below this are nodata (GDAL float32: -3.4e38)
SUFFIXES = (".npy", ".npz", ".tif", ".tiff")
NPZ_KEYS = ("H", "elevation")       # keys tried in order in an .npz; else its only array
GENERATED_PREFIX = "generated:"     # dem: generated:<version>:<kind>:<seed> (terrain.generator)

# ---- loading ----------------------------------------------------------------------------------


def clean(H: np.ndarray, source: str) -> np.ndarray:
    """Check the shape, cast to float64, nodata and negative cells to 0 (docs/fidelity.md §P4)."""
    H = np.asarray(H)
    if H.ndim != 2:
        raise ValueError(f"{source}: a DEM must be a 2-D array (rows, cols), got shape {H.shape}")
    if H.shape[0] < 2 or H.shape[1] < 2:
        raise ValueError(f"{source}: a DEM must be at least 2 x 2 cells, got shape {H.shape}")
    if not (np.issubdtype(H.dtype, np.number) and not np.issubdtype(H.dtype, np.complexfloating)):
        raise ValueError(f"{source}: a DEM must hold real numbers, got dtype {H.dtype}")
    H = H.astype(np.float64)  # float32 / int16 -> float64 is exact
    nodata = ~np.isfinite(H) | (H <= NODATA_BELOW)
    if nodata.all():
        raise ValueError(f"{source}: every cell is nodata (non-finite or <= {NODATA_BELOW:g})")
    H[nodata] = 0.0
    H[H < 0.0] = 0.0  # sea level: negative elevations are 0 (CreateModel.m: H(H < 0) = 0)
    return H


def _read_raw(path: Path) -> np.ndarray:
    suffix = path.suffix.lower()
    if suffix == ".npy":
        return np.load(path, allow_pickle=False)
    if suffix == ".npz":
        with np.load(path, allow_pickle=False) as archive:
            for key in NPZ_KEYS:
                if key in archive.files:
                    return archive[key]
            if len(archive.files) == 1:
                return archive[archive.files[0]]
            raise ValueError(f"{path}: an .npz DEM needs a key in {list(NPZ_KEYS)} or exactly one "
                             f"array; found keys {archive.files}")
    import tifffile  # GeoTIFF without GDAL or rasterio

    # tifffile warns that it cannot cast GDAL's nodata tag (-3.4e38) to float32; we clean anyway
    log = logging.getLogger("tifffile")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        return tifffile.imread(path, key=0)
    finally:
        log.setLevel(level)


def load_dem(path: str | os.PathLike) -> np.ndarray:
    """Read a DEM from .npy, .npz (key "H", else "elevation", else the only array) or GeoTIFF.

    Returns a new float64 array (float32 input is cast to float64; costs are computed in
    float64), with negative and nodata cells set to 0. Raises ValueError naming the file if it
    is missing, has an unknown extension, is not 2-D, is smaller than 2 x 2, or is all nodata.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: DEM file not found")
    if path.suffix.lower() not in SUFFIXES:
        raise ValueError(f"{path}: unknown DEM extension {path.suffix!r}; expected one of "
                         f"{list(SUFFIXES)}")
    try:
        raw = _read_raw(path)
    except ValueError:
        raise
    except Exception as error:  # a corrupt file: say which one
        raise ValueError(f"{path}: cannot read DEM ({type(error).__name__}: {error})") from None
    return clean(raw, str(path))


def embedded_dem() -> np.ndarray:
    """matplotlib's Jacksboro fault DEM (344 x 403, int16 metres), read-only float64 copy."""
    return _cached_embedded()


@functools.lru_cache(maxsize=1)
def _cached_embedded() -> np.ndarray:
    from matplotlib import cbook

    H = clean(cbook.get_sample_data("jacksboro_fault_dem.npz")["elevation"], EMBEDDED)
    H.setflags(write=False)
    return H


@functools.lru_cache(maxsize=8)
def _cached_load(path: str, mtime_ns: int, size: int) -> np.ndarray:
    """One read per (path, modification time, size): a sweep does not reread the TIFF per run."""
    check_known_dem(Path(path))
    H = load_dem(path)
    H.setflags(write=False)  # shared between callers: nobody may modify the cached array
    return H


def check_known_dem(path: Path) -> None:
    """A file named like a known DEM (the Christmas Island files) must be that DEM, byte for byte.

    Another map saved under the same name would otherwise give results labelled s1..s4.
    """
    from uavbench.problems.terrain.download import SOURCES

    if path.name in SOURCES:
        expected = SOURCES[path.name][1]
        actual = data_sha256(path)
        if actual != expected:
            raise ValueError(f"{path}: not the known {path.name} (sha256 {actual}, expected "
                             f"{expected}); run `uavbench download` or rename your own DEM")


@functools.lru_cache(maxsize=32)
def _sha256(path: str, mtime_ns: int, size: int) -> str:
    from uavbench.problems.terrain.download import sha256_of

    return sha256_of(path)


def data_sha256(path: str | os.PathLike) -> str:
    """The content sha256 of a data file, computed once per (path, mtime, size)."""
    stat = Path(path).stat()
    return _sha256(str(Path(path).resolve()), stat.st_mtime_ns, stat.st_size)


def dem_file(name_or_path: str | os.PathLike,
             data_dir: str | os.PathLike | None = None) -> Path | None:
    """The file a scenario's ``dem`` reads (the embedded sample's too); None if generated."""
    if str(name_or_path).lower() == EMBEDDED:
        from matplotlib import cbook

        return Path(cbook.get_sample_data("jacksboro_fault_dem.npz", asfileobj=False))
    if str(name_or_path).startswith(GENERATED_PREFIX):
        return None
    return locate_dem(name_or_path, data_dir)


def locate_dem(name_or_path: str | os.PathLike, data_dir: str | os.PathLike | None = None) -> Path:
    """The file a DEM name stands for: an existing path, else a bare name in the data directory."""
    candidate = Path(name_or_path).expanduser()
    if candidate.is_file():
        return candidate.resolve()
    if candidate.parent == Path("."):  # a bare file name: look in the data directory
        directory = dem_directory(data_dir)
        found = directory / candidate.name
        if found.is_file():
            return found.resolve()
        raise ValueError(f"DEM {str(name_or_path)!r} not found: looked for {candidate} and {found} "
                         f"(data directory from data_dir, ${DATA_DIR_ENV} or the user cache). "
                         f"Run `uavbench download` to fetch the Christmas "
                         f"Island DEMs, or use dem: {EMBEDDED} (embedded, no download).")
    raise ValueError(f"DEM file {str(candidate)!r} not found")


def resolve_dem(name_or_path: str | os.PathLike,
                data_dir: str | os.PathLike | None = None) -> np.ndarray:
    """The DEM array for a scenario's ``dem`` field; read-only, cached per resolved path.

    ``"jacksboro"`` is the embedded DEM; ``"generated:<version>:<kind>:<seed>"`` a procedural
    heightmap of the instance suite (``terrain.generator``); an existing path is that file; a
    bare file name is looked up in the data directory (see ``dem_directory``).
    """
    if str(name_or_path).lower() == EMBEDDED:
        return embedded_dem()
    if str(name_or_path).startswith(GENERATED_PREFIX):  # a procedural heightmap
        return _build_generated(str(name_or_path))
    path = locate_dem(name_or_path, data_dir)
    stat = path.stat()
    return _cached_load(str(path), stat.st_mtime_ns, stat.st_size)


# the builder of ``generated:<version>:<kind>:<seed>`` DEMs: the generator's, which sits a layer
# above this module (terrain.generator); the package (``terrain/__init__``) registers it
_generator: list[Callable[[str], np.ndarray]] = []


def register_generated(build: Callable[[str], np.ndarray]) -> None:
    """``build(name)`` makes the read-only heightmap of a ``generated:...`` dem field."""
    _generator[:] = [build]


def _build_generated(name: str) -> np.ndarray:
    """The heightmap of a ``generated:...`` dem field, by the registered generator."""
    if not _generator:
        raise ValueError(f"dem {name!r}: no generator registered for {GENERATED_PREFIX} DEMs "
                         f"(importing uavbench.problems.terrain registers it)")
    return _generator[0](name)

# ---- the ground under a point ---------------------------------------------------------------


def matlab_round(v: np.ndarray) -> np.ndarray:
    """MATLAB's round: halves away from zero (numpy's np.round rounds halves to even)."""
    v = np.asarray(v, dtype=np.float64)
    t = np.trunc(v)
    return t + np.sign(v) * (np.abs(v - t) >= 0.5)


def ground(H: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ground elevation ``H[round(y)-1, round(x)-1]`` and whether the cell exists.

    Off the map (or for non-finite coordinates) the ground is reported as 0 with
    ``on_map`` False; the costs treat such a waypoint as infeasible.
    """
    col = matlab_round(x) - 1.0
    row = matlab_round(y) - 1.0
    nrows, ncols = H.shape
    on_map = (col >= 0) & (col < ncols) & (row >= 0) & (row < nrows)  # False for NaN too
    c = np.where(on_map, col, 0).astype(np.intp)
    r = np.where(on_map, row, 0).astype(np.intp)
    return np.where(on_map, H[r, c], 0.0), on_map
