"""Shared fixtures: ``data_dir``, the Christmas Island DEMs for the tests that need them.

The DEMs are read from ../shared/data next to the repository (never copied into it), or from
$UAVBENCH_TEST_DATA; a test that asks for ``data_dir`` is skipped where they are absent.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

DEM_FILES = ("ChrismasTerrain.tif", "ChrismasTerrain2.tif")


@pytest.fixture(scope="session")
def data_dir() -> Path:
    env = os.environ.get("UAVBENCH_TEST_DATA")
    path = Path(env) if env else Path(__file__).parents[2] / "shared" / "data"
    missing = [name for name in DEM_FILES if not (path / name).is_file()]
    if missing:
        pytest.skip(f"test DEMs {missing} not found in {path} (set UAVBENCH_TEST_DATA)")
    return path
