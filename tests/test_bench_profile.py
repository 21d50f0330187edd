"""``uavbench bench-profile``: perf's map of numba's compiled functions, and its CLI."""

from __future__ import annotations

import llvmlite.binding as ll
import numba
import numpy as np
import pytest

from uavbench.experiments.bench import profile


def test_a_function_compiled_here_is_in_the_map_at_its_address():
    @numba.njit  # compiled in this process: numba holds its object code
    def triple_sum(a):
        return 3.0 * a.sum()

    assert triple_sum(np.ones(4)) == 12.0
    library = next(iter(triple_sum.overloads.values())).library
    entries = profile.perf_map_entries()
    mine = [(address, size, name) for address, size, name in entries if "triple_sum" in name]
    assert mine, "the freshly compiled function is missing from the map"
    for address, size, name in mine:
        assert size > 0 and address == library.get_pointer_to_function(name)
    starts = [address for address, _, _ in entries]
    assert starts == sorted(starts)


def test_the_map_file_is_in_perfs_format_with_readable_names(tmp_path):
    @numba.njit
    def double_max(a):
        return 2.0 * a.max()

    double_max(np.ones(3))
    path = profile.write_perf_map(tmp_path / "perf-1.map")
    lines = path.read_text().splitlines()
    assert lines
    for line in lines:
        start, size, name = line.split(" ", 2)
        assert int(start, 16) > 0 and int(size, 16) > 0 and name
    assert any("double_max" in line and "_ZN" not in line.split(" ", 2)[2] for line in lines)


def test_readable_names_undo_numbas_mangling_and_keep_others():
    assert profile.readable("_ZN8uavbench10algorithms10pso_kernel11first_leastB2v1B38c8tJ") \
        == "uavbench.algorithms.pso_kernel.first_least"
    assert profile.readable("NRT_incref") == "NRT_incref"


def test_elf_functions_refuses_what_is_not_an_elf64_object():
    assert profile.elf_functions(b"not an object file at all, long enough") == []


def test_an_unknown_algorithm_or_a_missing_perf_is_one_line_and_exit_2(capsys, monkeypatch):
    with pytest.raises(SystemExit) as stop:
        profile.main(["nosuchalgorithm"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nosuchalgorithm" in err[0] and "pso" in err[0]
    monkeypatch.setattr(profile, "_which", lambda program: None)
    with pytest.raises(SystemExit) as stop:
        profile.main(["pso"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "perf not found" in err[0]


def test_the_map_names_the_fills_ifma_blocks_compiled_apart():
    from uavbench.algorithms import pcg_blocks

    entries = {name: (address, size) for address, size, name in profile.linked_entries()}
    assert set(entries) == {pcg_blocks.NAME, pcg_blocks.KIND}
    address, size = entries[pcg_blocks.NAME]
    assert size > 0 and address == ll.address_of_symbol(pcg_blocks.NAME)
    assert {name for _, _, name in profile.perf_map_entries()} >= set(entries)
