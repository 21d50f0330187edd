"""DEM loading, the x = column / y = row convention, data-directory resolution, downloads."""

from __future__ import annotations

import hashlib
import io
import logging
import os

import numpy as np
import pytest
import tifffile

from uavbench.problems.terrain import dem as demmod
from uavbench.problems.terrain.dem import (
    dem_directory,
    embedded_dem,
    ground,
    load_dem,
    matlab_round,
    resolve_dem,
)
from uavbench.problems.terrain.download import download, fetch, sha256_of


def tiny() -> np.ndarray:
    """3 rows x 4 cols, H[r, c] = 10 r + c + 1."""
    return 10.0 * np.arange(3)[:, None] + np.arange(4)[None, :] + 1.0


# ---- loading ------------------------------------------------------------------------------------


def test_npy_is_cast_to_float64_with_negative_and_nodata_zeroed(tmp_path):
    H = tiny().astype(np.float32)
    H[0, 0], H[1, 1], H[2, 2], H[2, 3] = -5.0, -3.4028235e38, np.nan, np.inf
    np.save(tmp_path / "m.npy", H)
    out = load_dem(tmp_path / "m.npy")
    assert out.dtype == np.float64 and out.shape == (3, 4)
    assert out[0, 0] == 0 and out[1, 1] == 0 and out[2, 2] == 0 and out[2, 3] == 0
    assert out[0, 1] == 2.0 and out[2, 1] == 22.0


def test_npz_key_order_H_then_elevation_then_only_array(tmp_path):
    np.savez(tmp_path / "a.npz", elevation=np.ones((2, 2)), H=2 * np.ones((2, 2)))
    np.savez(tmp_path / "b.npz", other=np.ones((2, 3)), elevation=3 * np.ones((2, 2)))
    np.savez(tmp_path / "c.npz", whatever=4 * np.ones((2, 2), dtype=np.int16))
    np.savez(tmp_path / "d.npz", p=np.ones((2, 2)), q=np.ones((2, 2)))
    assert load_dem(tmp_path / "a.npz")[0, 0] == 2.0
    assert load_dem(tmp_path / "b.npz")[0, 0] == 3.0
    assert load_dem(tmp_path / "c.npz").dtype == np.float64
    with pytest.raises(ValueError, match=r"d\.npz.*\['H', 'elevation'\]"):
        load_dem(tmp_path / "d.npz")


def test_geotiff_float32_with_gdal_nodata(tmp_path):
    H = tiny().astype(np.float32)
    H[0, 3] = -3.4028235e38
    tifffile.imwrite(tmp_path / "m.tif", H)
    out = load_dem(tmp_path / "m.tif")
    assert out.dtype == np.float64 and out[0, 3] == 0.0 and out[1, 2] == 13.0


@pytest.mark.parametrize("make, message", [
    (lambda p: None, "not found"),
    (lambda p: p.write_text("1,2"), "unknown DEM extension"),
    (lambda p: np.save(p, np.ones((2, 2, 2))), "2-D"),
    (lambda p: np.save(p, np.ones((1, 5))), "at least 2 x 2"),
    (lambda p: np.save(p, np.full((3, 3), np.nan)), "nodata"),
])
def test_bad_dem_files_are_refused_naming_the_file(tmp_path, make, message):
    path = tmp_path / ("bad.csv" if message == "unknown DEM extension" else "bad.npy")
    make(path)
    with pytest.raises(ValueError, match=message) as info:
        load_dem(path)
    assert "bad." in str(info.value)


# ---- the ground convention ------------------------------------------------------------------


def test_matlab_round_halves_away_from_zero():
    v = np.array([2.5, 3.5, -2.5, 0.49999999999999994, 1.4999999, 2.0, -0.5])
    assert matlab_round(v).tolist() == [3.0, 4.0, -3.0, 0.0, 1.0, 2.0, -1.0]


def test_ground_is_x_column_y_row_one_based():
    H = tiny()
    x = np.array([1.0, 4.0, 2.5, 1.49, 1.0, 3.0])
    y = np.array([1.0, 3.0, 1.0, 2.5, 2.49, 0.4])
    g, on_map = ground(H, x, y)
    # (1,1) -> H[0,0]; (4,3) -> H[2,3]; x 2.5 -> col 3 -> H[0,2]; y 2.5 -> row 3 -> H[2,0]
    assert g[:5].tolist() == [1.0, 24.0, 3.0, 21.0, 11.0]
    assert on_map[:5].all() and not on_map[5] and g[5] == 0.0
    # off the map past the last column, and NaN
    assert not ground(H, np.array([4.5, np.nan]), np.array([1.0, 1.0]))[1].any()


# ---- embedded DEM, directories, cache ----------------------------------------------------------


def test_embedded_dem_is_jacksboro():
    H = embedded_dem()
    assert H.shape == (344, 403) and H.dtype == np.float64 and not H.flags.writeable
    assert 200 < H.min() < H.max() < 1100
    assert resolve_dem("jacksboro") is H and resolve_dem("JACKSBORO") is H


def test_data_directory_precedence(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv("UAVBENCH_DATA_DIR", raising=False)
    assert dem_directory() == tmp_path / "xdg" / "uavbench" / "dem"
    monkeypatch.setenv("UAVBENCH_DATA_DIR", str(tmp_path / "env"))
    assert dem_directory() == tmp_path / "env"
    assert dem_directory(tmp_path / "explicit") == tmp_path / "explicit"


def test_resolve_bare_name_in_data_dir_and_cache(tmp_path, monkeypatch):
    monkeypatch.delenv("UAVBENCH_DATA_DIR", raising=False)
    np.save(tmp_path / "map.npy", tiny())
    first = resolve_dem("map.npy", tmp_path)
    assert first is resolve_dem(str(tmp_path / "map.npy"))  # cached on the resolved path
    assert not first.flags.writeable
    monkeypatch.setenv("UAVBENCH_DATA_DIR", str(tmp_path))
    assert resolve_dem("map.npy") is first
    # a rewritten file is read again
    np.save(tmp_path / "map.npy", 2 * tiny())
    stat = (tmp_path / "map.npy").stat()
    os.utime(tmp_path / "map.npy", ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
    assert resolve_dem("map.npy")[0, 0] == 2.0


def test_missing_dem_says_where_it_looked_and_how_to_download(tmp_path):
    with pytest.raises(ValueError) as info:
        resolve_dem("ChrismasTerrain.tif", tmp_path)
    text = str(info.value)
    assert str(tmp_path / "ChrismasTerrain.tif") in text
    assert "uavbench download" in text


def test_tifffile_warning_is_silenced_and_level_restored(data_dir, caplog):
    log = logging.getLogger("tifffile")
    before = log.level
    with caplog.at_level(logging.WARNING, logger="tifffile"):
        load_dem(data_dir / "ChrismasTerrain2.tif")
    assert not [r for r in caplog.records if r.name == "tifffile"]
    assert log.level == before


def test_real_christmas_dems(data_dir):
    H1 = load_dem(data_dir / "ChrismasTerrain.tif")
    H2 = load_dem(data_dir / "ChrismasTerrain2.tif")
    assert H1.shape == (879, 1045) and H2.shape == (1001, 923)
    assert H1.min() > 0 and H2.min() == 0.0 and (H2 == 0).sum() >= 53173
    raw = tifffile.imread(data_dir / "ChrismasTerrain.tif")
    assert np.array_equal(H1, raw.astype(np.float64))  # float32 -> float64 is exact
    assert np.array_equal(load_dem(data_dir / "ChrismasTerrain2.npz"), H2)


# ---- downloads (no network: file:// URLs and a fake opener) --------------------------------


def _source(tmp_path, payload=b"elevation bytes"):
    src = tmp_path / "remote.tif"
    src.write_bytes(payload)
    return src.as_uri(), hashlib.sha256(payload).hexdigest()


def test_fetch_verifies_and_writes_atomically(tmp_path):
    url, sha = _source(tmp_path)
    target = tmp_path / "dem" / "ChrismasTerrain.tif"
    assert fetch(url, target, sha) == target
    assert target.read_bytes() == b"elevation bytes" and sha256_of(target) == sha
    assert sorted(p.name for p in target.parent.iterdir()) == ["ChrismasTerrain.tif"]


def test_fetch_refuses_a_checksum_mismatch_and_keeps_the_old_file(tmp_path):
    url, _ = _source(tmp_path)
    target = tmp_path / "dem" / "x.tif"
    target.parent.mkdir()
    target.write_bytes(b"old")
    with pytest.raises(ValueError, match="sha256 mismatch"):
        fetch(url, target, "0" * 64)
    assert target.read_bytes() == b"old"
    assert [p.name for p in target.parent.iterdir()] == ["x.tif"]  # no temporary file left


def test_an_interrupted_download_leaves_nothing(tmp_path):
    class Broken(io.BytesIO):
        def read(self, n=-1):
            if self.tell() > 0:
                raise ConnectionResetError("cut")
            return super().read(4)

    def opener(url, timeout):
        return Broken(b"partial content")

    target = tmp_path / "dem" / "y.tif"
    with pytest.raises(ConnectionResetError):
        fetch("https://example.invalid/y.tif", target, "0" * 64, opener=opener)
    assert list(target.parent.iterdir()) == []


def test_download_fills_the_data_dir_then_keeps_verified_files(tmp_path):
    url, sha = _source(tmp_path)
    lines = []
    paths = download(tmp_path / "d", sources={"A.tif": (url, sha)}, report=lines.append)
    assert paths == [tmp_path / "d" / "A.tif"] and paths[0].read_bytes() == b"elevation bytes"
    download(tmp_path / "d", sources={"A.tif": (url, sha)}, report=lines.append)
    assert "present, sha256 ok" in lines[-1]


def test_download_sources_are_the_spec_files():
    assert set(demmod.SUFFIXES) >= {".tif", ".npz", ".npy"}
    from uavbench.problems.terrain.download import SOURCES

    assert SOURCES["ChrismasTerrain.tif"] == (
        "https://raw.githubusercontent.com/duongpm/SPSO/main/ChrismasTerrain.tif",
        "481f16efbea8270a6d609ad5dc147063e8acbd88482ea0bc36d99b1e99bda197")
    assert SOURCES["ChrismasTerrain2.tif"][1] == \
        "e2cd6ec557e2ebdd761b4e8f94713edb5a86b12afeff86be935863dde542cce5"


def test_downloaded_checksums_match_the_shared_files(data_dir):
    from uavbench.problems.terrain.download import SOURCES

    for name, (_, sha) in SOURCES.items():
        assert sha256_of(data_dir / name) == sha
