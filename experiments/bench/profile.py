"""Where a run's time goes, by compiled function: ``uavbench bench-profile ALG [--runs N]``.

Linux ``perf`` samples numba's machine code but cannot name it: numba hands perf no
symbols. This tool compiles the kernels afresh (into a new numba cache directory, so each
library's object code is at hand), writes ``/tmp/perf-PID.map`` from their symbols (perf's
map for JIT code: start, size and name, one function a line), records
``perf record -e cpu-clock`` on N runs of ALG on s1 (N = 500, T = 150; the embedded twin
without the DEM) and prints perf's report by function. The compile takes about a minute.

This is how the "cost without reference counts" round found numba's ``NRT_incref`` and
``NRT_decref`` in a quarter of the cost's samples (README, Performance). It needs ``perf``
(Debian: linux-perf) and ``kernel.perf_event_paranoid`` <= 2.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = "UAVBENCH_PROFILE_CHILD"
MODULE = "uavbench.experiments.bench.profile"


def elf_functions(blob: bytes) -> list[tuple[str, int]]:
    """(name, size) of every sized function symbol of an ELF64 little-endian object."""
    if blob[:4] != b"\x7fELF" or blob[4] != 2 or blob[5] != 1:
        return []
    shoff, = struct.unpack_from("<Q", blob, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", blob, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", blob, shoff + i * shentsize)
                for i in range(shnum)]
    found = []
    for _, kind, _, _, offset, size, link, _, _, entsize in sections:
        if kind != 2 or not entsize:  # SHT_SYMTAB
            continue
        strings = sections[link][4]
        for at in range(offset, offset + size, entsize):
            name_at, info, _, _, _, length = struct.unpack_from("<IBBHQQ", blob, at)
            if info & 0xF == 2 and length:  # STT_FUNC with a size
                end = blob.index(b"\0", strings + name_at)
                found.append((blob[strings + name_at:end].decode(), length))
    return found


def perf_map_entries() -> list[tuple[int, int, str]]:
    """(address, size, name) of every function of the compiled numba libraries alive in
    this process whose object code numba still holds (those compiled here, not loaded from
    its cache: numba keeps no object code for those)."""
    import gc

    from numba.core.registry import CPUDispatcher

    entries, seen = [], set()
    for obj in gc.get_objects():
        if type(obj) is not CPUDispatcher:  # (isinstance fails on a dead weak proxy)
            continue
        for result in list(obj.overloads.values()):
            library = result.library
            if id(library) in seen:
                continue
            seen.add(id(library))
            try:  # numba's own object code of the library (a private API; absent if cached)
                blob = library._get_compiled_object()
            except (RuntimeError, AttributeError):
                continue
            for name, size in elf_functions(blob):
                address = library.get_pointer_to_function(name)
                if address:
                    entries.append((address, size, name))
    return sorted(set(entries + linked_entries()))


def linked_entries() -> list[tuple[int, int, str]]:
    """(address, size, name) of the code the kernels call by symbol (``pcg_blocks``: the
    uniform fill's IFMA blocks), compiled by LLVM apart from numba."""
    import llvmlite.binding as ll

    from uavbench.algorithms import pcg_blocks

    found = []
    for name, size in elf_functions(pcg_blocks.object_code()):
        address = ll.address_of_symbol(name)
        if address:
            found.append((address, size, name))
    return found


def readable(name: str) -> str:
    """numba's mangled ``_ZN8uavbench10algorithms...`` as ``uavbench.algorithms...``;
    any other name as it is."""
    if not name.startswith("_ZN"):
        return name
    parts, at = [], 3
    while at < len(name) and name[at].isdigit():
        digits = at
        while name[at].isdigit():
            at += 1
        length = int(name[digits:at])
        parts.append(name[at:at + length])
        at += length
    return ".".join(parts) or name


def write_perf_map(path: Path | None = None) -> Path:
    """``perf_map_entries`` in perf's format, at /tmp/perf-PID.map unless ``path``."""
    path = path or Path(f"/tmp/perf-{os.getpid()}.map")
    path.write_text("".join(f"{a:x} {s:x} {readable(n)}\n" for a, s, n in perf_map_entries()))
    return path


def main(argv: list[str] | None = None) -> None:
    from uavbench.algorithms import ALGORITHMS
    from uavbench.checks import ArgumentParser

    argv = sys.argv[1:] if argv is None else argv
    parser = ArgumentParser(prog="uavbench bench-profile", description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("algorithm", choices=sorted(ALGORITHMS))
    parser.add_argument("--runs", type=int, default=40, help="runs recorded (default 40)")
    parser.add_argument("--data-dir", default=None, help="directory of the Christmas Island DEMs")
    parser.add_argument("--top", type=int, default=25, help="functions printed (default 25)")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.top < 1:
        parser.error(f"--runs and --top must be >= 1, got {args.runs} and {args.top}")
    perf = _which("perf")
    if perf is None:
        parser.error("perf not found: install linux-perf (Debian) or your system's perf")
    if os.environ.get(CHILD) != "1":  # compile afresh: numba keeps no object code it loaded
        env = {**os.environ, CHILD: "1", "NUMBA_DISABLE_CACHING": "1",
               "NUMBA_CACHE_DIR": str(Path(tempfile.mkdtemp(prefix="uavbench-profile-"))
                                      / "numba")}
        os.execve(sys.executable, [sys.executable, "-m", MODULE, *argv], env)
    _profile(perf, args)


def _which(program: str) -> str | None:
    from shutil import which

    return which(program)


def _profile(perf: str, args: argparse.Namespace) -> None:
    from uavbench.algorithms import ALGORITHMS
    from uavbench.experiments.bench.protocol import scenario_problem
    from uavbench.experiments.runner import Budget, run
    from uavbench.experiments.seeding import run_rng
    from uavbench.problems import build_problem

    problem, note = scenario_problem("s1", args.data_dir)
    if args.algorithm == "spso":  # SPSO's own encoding, as the bench runs it
        from uavbench.experiments.bench.protocol import _fields

        problem = build_problem({**_fields(problem, args.data_dir), "encoding": "spherical"})
    algorithm = ALGORITHMS[args.algorithm]

    def one_run():
        rng = run_rng(0, args.algorithm, problem.name)
        return run(algorithm, algorithm.Params(), problem, Budget(iterations=150), rng, 1000,
                   True)

    print(f"compiling the kernels afresh (about a minute); problem {problem.name} {note}",
          flush=True)
    one_run()
    mapped = write_perf_map()
    numba_cache = Path(os.environ["NUMBA_CACHE_DIR"])  # the parent's fresh directory
    record = numba_cache.parent / "perf.data"
    recorder = subprocess.Popen([perf, "record", "-e", "cpu-clock", "-F", "4000", "-p",
                                 str(os.getpid()), "-o", str(record)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    time.sleep(1.0)  # perf attaches
    if recorder.poll() is not None:
        said = recorder.stderr.read().decode().strip().splitlines()
        shutil.rmtree(numba_cache.parent, ignore_errors=True)
        sys.exit(f"uavbench bench-profile: perf record failed: {said[-1] if said else ''}"
                 " (kernel.perf_event_paranoid must be <= 2)")
    t0 = time.perf_counter()
    for _ in range(args.runs):
        one_run()
    wall = time.perf_counter() - t0
    recorder.send_signal(signal.SIGINT)
    recorder.wait()
    report = subprocess.run([perf, "report", "-i", str(record), "--sort", "sym", "--stdio"],
                            capture_output=True, text=True).stdout
    rows = [line for line in report.splitlines() if line.strip() and not line.startswith("#")]
    shutil.rmtree(numba_cache, ignore_errors=True)  # the compiled kernels; perf.data stays
    print(f"{args.runs} runs of {algorithm.label} in {wall:.2f} s; perf map {mapped} "
          f"({len(mapped.read_text().splitlines())} functions); samples by function:")
    for line in rows[:args.top]:
        print("  " + line.strip()[:150])
    print(f"the samples stay in {record} (perf report -i {record})")


if __name__ == "__main__":
    main()
