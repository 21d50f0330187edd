"""``uavbench suite``: the frozen instance suite (``uavbench.problems.terrain.suite``).

    uavbench suite list                       # name, then sha256, one line per instance
    uavbench suite show g1-rough-dense-k20-2 --out rough.png
    uavbench suite verify [--data-dir DIR]    # each proof path's cost, by the problem itself

``verify`` evaluates every instance's proof path with the instance's own problem (numba
kernel, both cost variants) and fails (exit 1) if a cost is not finite; instances whose
Christmas Island DEM is absent are skipped and counted.

``show --out`` is the image file to write; its suffix picks the format (``.png``, ``.pdf``,
``.svg``, any that matplotlib writes). A directory, a path without a known suffix, or a parent
that cannot be created is refused in one line (exit 2) before anything is drawn.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from uavbench.checks import ArgumentParser
from uavbench.problems.terrain.suite import Instance, get_instance, listing, needs_download, suite


def proof_costs(instance: Instance, data_dir: str | None = None) -> dict[str, float]:
    """The proof path's cost under each cost variant (spso, paper), by ``evaluate``."""
    x = instance.proof_vector()[None, :]
    return {cost: float(instance.problem(data_dir, cost=cost).evaluate(x)[0])
            for cost in ("spso", "paper")}


def dem_available(instance: Instance, data_dir: str | None = None) -> bool:
    if not needs_download(instance):
        return True
    from uavbench.problems.terrain.dem import locate_dem

    try:
        locate_dem(instance.dem, data_dir)
    except ValueError:
        return False
    return True


def draw(instance: Instance, data_dir: str | None = None):
    """A top view: DEM contours, threat circles, start, end and the proof path."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    problem = instance.problem(data_dir)
    H = problem.dem
    rows, cols = H.shape
    fig = Figure(figsize=(7.0, 6.0 * rows / cols + 0.9), layout="constrained")
    ax = fig.subplots()
    # cell (row, col) is centred on (col + 1, row + 1): x is the column, y the row
    filled = ax.contourf(np.arange(1, cols + 1), np.arange(1, rows + 1), H, levels=16,
                         cmap="terrain")
    fig.colorbar(filled, ax=ax, label="elevation (m)", shrink=0.8)
    for cx, cy, r in instance.threats:
        ax.add_patch(Circle((cx, cy), r, facecolor="red", alpha=0.3, edgecolor="darkred", lw=1))
    path = np.vstack([instance.start, instance.path, instance.end])
    cost = float(problem.evaluate(instance.proof_vector()[None, :])[0])
    ax.plot(path[:, 0], path[:, 1], "o-", color="black", ms=3, lw=1.4,
            label=f"feasible path, K = {instance.waypoints} (cost {cost:.6g})")
    ax.plot(*instance.start[:2], "s", ms=9, color="blue", label="start")
    ax.plot(*instance.end[:2], "*", ms=14, color="magenta", label="end")
    ax.set_xlim(0.5, cols + 0.5)
    ax.set_ylim(0.5, rows + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (cells)")
    ax.set_ylabel("y (cells)")
    ax.set_title(f"{instance.name} ({len(instance.threats)} threats; dem {instance.dem})\n"
                 f"sha256 {instance.sha256[:16]}...", fontsize=9)
    fig.legend(loc="outside lower center", ncols=3, fontsize=8)
    return fig


def image_path(out: Path) -> Path:
    """``--out`` of ``show``: a file path whose suffix matplotlib can write, not a directory,
    its parent created; else a one-line ValueError."""
    from matplotlib.figure import Figure

    formats = sorted(Figure().canvas.get_supported_filetypes())
    out = Path(out)
    if out.is_dir():
        raise ValueError(f"--out: {out} is a directory; expected the image file to write "
                         f"(e.g. {out / 'instance.png'})")
    suffix = out.suffix.lower().lstrip(".")
    if suffix not in formats:
        raise ValueError(f"--out: {out} has no image suffix; expected one of "
                         f"{['.' + f for f in formats]}")
    in_the_way = next((p for p in out.parents if p.exists() and not p.is_dir()), None)
    if in_the_way is not None:
        raise ValueError(f"--out: {in_the_way} is an existing file, not a directory to hold "
                         f"{out.name}")
    if out.exists() and not os.access(out, os.W_OK):
        raise ValueError(f"--out: {out} exists and is not writable")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"--out: cannot create the directory {out.parent} "
                         f"({error.strerror or error})") from None
    return out


def verify(data_dir: str | None = None) -> tuple[list[str], int, int]:
    """(lines, failures, skipped): every available instance's proof costs."""
    lines, failures, skipped = [], 0, 0
    for instance in suite():
        if not dem_available(instance, data_dir):
            skipped += 1
            lines.append(f"{instance.name} skipped (DEM {instance.dem} not found)")
            continue
        costs = proof_costs(instance, data_dir)
        ok = all(np.isfinite(v) for v in costs.values())
        failures += not ok
        lines.append(f"{instance.name} {'ok' if ok else 'INFEASIBLE'} "
                     + " ".join(f"{k}={v:.6g}" for k, v in costs.items()))
    return lines, failures, skipped


def write_out(text: str) -> None:
    """Print ``text``; a reader that stops early (``| head``) ends the listing quietly, with
    exit status 0: it has what it asked for (Python's documented SIGPIPE note)."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def main(argv: Sequence[str] | None = None) -> int:
    parser = ArgumentParser(prog="uavbench suite", description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    verbs = parser.add_subparsers(dest="verb", required=True)
    verbs.add_parser("list", help="one line per instance: name, then sha256")
    show = verbs.add_parser("show", help="draw an instance to a PNG")
    show.add_argument("name")
    show.add_argument("--out", required=True, type=Path, help="the PNG to write")
    show.add_argument("--data-dir", default=None, help="DEM directory (Christmas Island)")
    check = verbs.add_parser("verify", help="evaluate every instance's proof path")
    check.add_argument("--data-dir", default=None, help="DEM directory (Christmas Island)")
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        data_dir = getattr(args, "data_dir", None)
        if data_dir is not None and Path(data_dir).exists() and not Path(data_dir).is_dir():
            raise ValueError(f"--data-dir: {data_dir} is an existing file; expected the "
                             f"directory of the DEM files")
        if args.verb == "list":
            write_out(listing())
        elif args.verb == "show":
            instance = get_instance(args.name)
            out = image_path(args.out)
            fig = draw(instance, args.data_dir)
            try:
                fig.savefig(out, dpi=110)
            except OSError as error:
                raise ValueError(f"--out: cannot write {out} ({error.strerror or error})") \
                    from None
            print(f"wrote {out}")
        else:
            t0 = time.perf_counter()
            lines, failures, skipped = verify(args.data_dir)
            print("\n".join(lines))
            print(f"{len(lines) - skipped - failures} feasible, {failures} infeasible, "
                  f"{skipped} skipped (DEM absent) in {time.perf_counter() - t0:.2f} s")
            return 1 if failures else 0
    except ValueError as error:
        print(f"uavbench suite: error: {' '.join(str(error).split())}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
