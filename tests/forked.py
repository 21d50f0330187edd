"""The uavbench CLI run in a forked child of the test process.

A child forked after the parent imported the package is a fresh process for what a test of
the command line checks (its exit code, its stdout and stderr, what it writes), at a fork's
cost instead of a new interpreter's imports. Tests that need a process of their own (kill
-9, a broken installed plug-in, environment variables read at import) start one instead.
"""

from __future__ import annotations

import io
import os
import selectors
import subprocess
import sys
import traceback
from pathlib import Path


def forked_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``python -m uavbench ARGS`` in ``cwd``, as a forked child: its code, stdout, stderr."""
    from uavbench.cli import main  # imported here, once, by the parent

    out_r, out_w = os.pipe()
    err_r, err_w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: the command as __main__ runs it, then gone
        code = 1
        try:
            os.close(out_r)
            os.close(err_r)
            os.dup2(out_w, 1)
            os.dup2(err_w, 2)
            sys.stdout = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), line_buffering=True)
            sys.stderr = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), line_buffering=True)
            os.chdir(cwd)
            sys.argv = ["uavbench", *args]
            try:
                code = int(main(list(args)) or 0)
            except SystemExit as stop:  # as the interpreter reports sys.exit
                if isinstance(stop.code, str):
                    print(stop.code, file=sys.stderr)
                code = stop.code if isinstance(stop.code, int) else int(stop.code is not None)
            except BaseException:  # noqa: BLE001 - an uncaught error, as the interpreter shows it
                traceback.print_exc()
                code = 1
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    os.close(out_w)
    os.close(err_w)
    chunks: dict[int, list[bytes]] = {out_r: [], err_r: []}
    with selectors.DefaultSelector() as selector:
        for fd in chunks:
            selector.register(fd, selectors.EVENT_READ)
        while selector.get_map():
            for key, _ in selector.select():
                data = os.read(key.fd, 65536)
                if data:
                    chunks[key.fd].append(data)
                else:
                    selector.unregister(key.fd)
                    os.close(key.fd)
    _, status = os.waitpid(pid, 0)
    return subprocess.CompletedProcess(["uavbench", *args], os.waitstatus_to_exitcode(status),
                                       b"".join(chunks[out_r]).decode(),
                                       b"".join(chunks[err_r]).decode())
