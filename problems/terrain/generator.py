"""Seeded, versioned generation of terrain scenarios: heightmaps and threat layouts.

Everything here is a pure function of its arguments and a ``numpy.random.Generator``, built
from elementwise IEEE operations (+, -, *, /, sqrt, comparisons, min/max) whose results are
exactly rounded on every machine: no FFT, no trigonometry, no summation whose order a BLAS or
SIMD build could change. The same (version, kind, seed) gives the same bits everywhere.

- ``fractal_heightmap``: recursive midpoint displacement (the diamond-square algorithm of
  Fournier, Fussell & Carpenter, "Computer rendering of stochastic models", CACM 1982, and
  Miller, "The definition and rendering of terrain maps", SIGGRAPH 1986): corners drawn,
  then every square's centre (diamond step) and every edge midpoint (square step) set to the
  mean of its neighbours plus a uniform displacement whose amplitude shrinks by
  ``roughness`` per level (roughness = 2**-H for the Hurst exponent H).
- ``draw_layout``: start and end in threat-free discs near opposite sides of the map, one
  threat across the straight start-end line, the others placed uniformly and kept apart;
  redrawn (deterministically, from the same generator) until ``find_path`` proves a path.
- ``find_path``: a breadth-first wavefront on a coarse grid of the xy-plane around the
  inflated threats, then string pulling with exact segment-circle clearance; the polyline's
  corners must number at most K, so K waypoints at a fixed height reach the end (z is above
  ground in this suite's costs, so a fixed height inside the band never meets the terrain).

A bump of ``GENERATOR_VERSION`` is due whenever any output of this module changes.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass

import numpy as np

from uavbench.problems.terrain.dem import GENERATED_PREFIX  # dem: generated:<version>:<kind>:<seed>

GENERATOR_VERSION = 1


# ---- procedural terrain ---------------------------------------------------------------------


@dataclass(frozen=True)
class Fractal:
    """A diamond-square heightmap kind: (2**exponent + 1) cells a side, elevation in metres."""

    roughness: float = 0.5     # amplitude factor per subdivision level, in (0, 1)
    relief: float = 400.0      # metres between the lowest and the highest cell
    base: float = 50.0         # metres of the lowest cell
    exponent: int = 8          # 257 x 257 cells

    def __post_init__(self) -> None:
        if not 0.0 < self.roughness < 1.0:
            raise ValueError(f"Fractal.roughness: expected a number in (0, 1), "
                             f"got {self.roughness!r}")
        if not (self.relief > 0.0 and self.base >= 0.0):
            raise ValueError(f"Fractal: relief must be > 0 and base >= 0, got relief "
                             f"{self.relief!r}, base {self.base!r}")
        if not 2 <= self.exponent <= 12:
            raise ValueError(f"Fractal.exponent: expected an integer in [2, 12], "
                             f"got {self.exponent!r}")

    @property
    def shape(self) -> tuple[int, int]:
        n = 2 ** self.exponent + 1
        return (n, n)


# the suite's terrain kinds (``terrain.suite`` re-exports them). Procedural kinds: name ->
# heightmap recipe (257 x 257 cells)
FRACTALS: dict[str, Fractal] = {
    "smooth": Fractal(roughness=0.45, relief=400.0),
    "rough": Fractal(roughness=0.70, relief=400.0),
}
# real DEMs: kind -> (dem field, shape (rows, cols)); the shapes let layouts be drawn without
# the files (a test checks them against the files where they are present)
REAL_DEMS: dict[str, tuple[str, tuple[int, int]]] = {
    "jacksboro": ("jacksboro", (344, 403)),
    "christmas1": ("ChrismasTerrain.tif", (879, 1045)),
    "christmas2": ("ChrismasTerrain2.tif", (1001, 923)),
}
TERRAINS = (*FRACTALS, *REAL_DEMS)
TERRAIN_CODES = {kind: code for code, kind in enumerate(TERRAINS)}  # stream words: fixed order


def _uniform(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Uniform in [-1, 1): ``Generator.random`` is (53 random bits) * 2**-53 on every machine."""
    return 2.0 * rng.random(shape) - 1.0


def fractal_heightmap(kind: Fractal, rng: np.random.Generator) -> np.ndarray:
    """A (n, n) float64 heightmap, n = 2**exponent + 1, from ``rng`` (module docstring)."""
    n = kind.shape[0]
    H = np.zeros((n, n))
    H[:: n - 1, :: n - 1] = _uniform(rng, (2, 2))            # the four corners
    step, amplitude = n - 1, 1.0
    while step > 1:
        half = step // 2
        # diamond step: each square's centre = mean of its 4 corners + displacement
        mean = (H[:-1:step, :-1:step] + H[:-1:step, step::step]
                + H[step::step, :-1:step] + H[step::step, step::step]) * 0.25
        H[half::step, half::step] = mean + amplitude * _uniform(rng, mean.shape)
        # square step: each edge midpoint = mean of its 3 or 4 diamond neighbours + displacement
        for r0, c0 in ((0, half), (half, 0)):
            rows = np.arange(r0, n, step)[:, None]
            cols = np.arange(c0, n, step)[None, :]
            total = np.zeros((rows.size, cols.size))
            count = np.zeros_like(total)
            for dr, dc in ((-half, 0), (half, 0), (0, -half), (0, half)):
                r, c = rows + dr, cols + dc
                inside = (r >= 0) & (r < n) & (c >= 0) & (c < n)
                total = total + np.where(inside, H[np.clip(r, 0, n - 1), np.clip(c, 0, n - 1)],
                                         0.0)
                count = count + inside
            H[r0::step, c0::step] = total / count + amplitude * _uniform(rng, total.shape)
        amplitude *= kind.roughness
        step = half
    # scale to [base, base + relief] metres
    lo, hi = H.min(), H.max()
    return (H - lo) / (hi - lo) * kind.relief + kind.base


def generated_name(kind: str, seed: int) -> str:
    """The ``dem`` field value of a procedural heightmap of this generator version."""
    return f"{GENERATED_PREFIX}{GENERATOR_VERSION}:{kind}:{seed}"


def parse_generated(name: str) -> tuple[str, int]:
    """``generated:<version>:<kind>:<seed>`` -> (kind, seed); refuses another version."""
    parts = name.split(":")
    if len(parts) != 4 or parts[0] + ":" != GENERATED_PREFIX or not parts[3].isdigit():
        raise ValueError(f"dem {name!r}: expected {GENERATED_PREFIX}<version>:<kind>:<seed>, "
                         f"e.g. {generated_name('rough', 0)!r}")
    if parts[1] != str(GENERATOR_VERSION):
        raise ValueError(f"dem {name!r}: generator version {parts[1]!r} is not this suite's "
                         f"version {GENERATOR_VERSION}")
    if parts[2] not in FRACTALS:
        raise ValueError(f"dem {name!r}: unknown procedural kind {parts[2]!r}; known: "
                         f"{sorted(FRACTALS)}")
    return parts[2], int(parts[3])


def stream(*words: int) -> np.random.Generator:
    """The generator of one named stream: SeedSequence hashing is the same on every machine."""
    return np.random.default_rng(np.random.SeedSequence([GENERATOR_VERSION, *words]))


@functools.lru_cache(maxsize=16)
def generated_dem(name: str) -> np.ndarray:
    """The read-only heightmap a ``generated:<version>:<kind>:<seed>`` dem field stands for."""
    kind, seed = parse_generated(name)
    H = fractal_heightmap(FRACTALS[kind], stream(0, TERRAIN_CODES[kind], seed))
    H.setflags(write=False)
    return H


def array_sha256(H: np.ndarray) -> str:
    """sha256 of a heightmap's float64 little-endian bytes, row-major."""
    return hashlib.sha256(np.ascontiguousarray(H, dtype="<f8").tobytes()).hexdigest()


# ---- threat layouts -------------------------------------------------------------------------


@dataclass(frozen=True)
class Density:
    """How many threats, how large (fractions of the map's shorter side), how far apart."""

    count: tuple[int, int]             # inclusive range of the number of threats
    radius: tuple[float, float]        # R / min(nrows, ncols)
    gap: float = 0.03                  # least gap between two threat circles / min side


@dataclass(frozen=True)
class LayoutRules:
    """Placement rules shared by every layout; each a named field with its default."""

    side_margin: float = 0.08          # start/end distance from their side / that extent
    along: tuple[float, float] = (0.2, 0.8)  # start/end position along their side (fraction)
    safe_radius: float = 0.10          # threat-free disc around start and end / min side
    blocker_at: tuple[float, float] = (0.35, 0.65)  # the first threat sits on the start-end
    #                                    line at this fraction of it (the line is never free)
    clearance: float = 2.0             # cells beyond R the proof keeps (the cost's drone size: 1)
    grid_cells: int = 96               # coarse search grid along the longer side
    height: float = 150.0              # the proof path's z above ground (inside z_bounds)
    tries_per_threat: int = 200        # rejection draws per threat before the layout is redrawn
    max_layouts: int = 500             # layouts drawn before giving up (a generator bug)


@dataclass(frozen=True, eq=False)
class Layout:
    """Start, end (x, y, z above ground), threats (T, 3) [cx, cy, R] and a proof polyline."""

    start: np.ndarray
    end: np.ndarray
    threats: np.ndarray
    corners: np.ndarray                # (C, 2) interior corners of a threat-free polyline
    attempts: int                      # layouts drawn to get this one (1: the first)


def _round(v: np.ndarray | float, decimals: int = 1) -> np.ndarray:
    return np.round(np.asarray(v, dtype=np.float64), decimals)


def _endpoints(shape: tuple[int, int], rules: LayoutRules,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Start and end near a pair of opposite sides (x: left/right, y: bottom/top), swapped by
    a coin flip."""
    nrows, ncols = shape
    axis = int(rng.integers(2))                       # 0: across x, 1: across y
    extent = (ncols, nrows)
    lo_t, hi_t = rules.along
    a, b = rng.random(2)
    across = extent[axis]
    along = extent[1 - axis]
    near = 1.0 + rules.side_margin * (across - 1.0)
    far = across - rules.side_margin * (across - 1.0)
    pa = 1.0 + (lo_t + (hi_t - lo_t) * a) * (along - 1.0)
    pb = 1.0 + (lo_t + (hi_t - lo_t) * b) * (along - 1.0)
    p, q = (np.array([near, pa]), np.array([far, pb])) if axis == 0 else \
        (np.array([pa, near]), np.array([pb, far]))
    if rng.random() < 0.5:
        p, q = q, p
    return _round(p), _round(q)


def _distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = a - b
    return np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1])


def _threats(shape: tuple[int, int], start: np.ndarray, end: np.ndarray, density: Density,
             rules: LayoutRules, rng: np.random.Generator) -> np.ndarray | None:
    """Threat circles by rejection; None when one cannot be placed (the layout is redrawn)."""
    nrows, ncols = shape
    scale = float(min(nrows, ncols))
    count = int(rng.integers(density.count[0], density.count[1] + 1))
    safe, gap = rules.safe_radius * scale, density.gap * scale
    placed: list[np.ndarray] = []
    for index in range(count):
        for _ in range(rules.tries_per_threat):
            r = scale * (density.radius[0] + (density.radius[1] - density.radius[0]) * rng.random())
            if index == 0:  # the blocker: on the straight line, so the direct path is never free
                t = rules.blocker_at[0] + (rules.blocker_at[1] - rules.blocker_at[0]) * rng.random()
                c = start + (end - start) * t
            else:
                c = 1.0 + rng.random(2) * (np.array([ncols, nrows], dtype=np.float64) - 1.0)
            c, r = _round(c), float(_round(r))
            ok = (_distance(c, start) >= r + safe) and (_distance(c, end) >= r + safe)
            ok = ok and all(_distance(c, t[:2]) >= r + t[2] + gap for t in placed)
            if ok:
                placed.append(np.array([c[0], c[1], r]))
                break
        else:
            return None
    return np.array(placed).reshape(-1, 3)


def segments_clear(a: np.ndarray, B: np.ndarray, threats: np.ndarray,
                   clearance: float) -> np.ndarray:
    """(M,) whether each segment a -> B[m] stays at least R + clearance from every centre."""
    if threats.shape[0] == 0:
        return np.ones(B.shape[0], dtype=bool)
    d = B - a                                                     # (M, 2)
    c = threats[None, :, :2] - a                                  # (1, T, 2)
    dd = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]                    # (M,)
    dot = c[..., 0] * d[:, None, 0] + c[..., 1] * d[:, None, 1]   # (M, T)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dd[:, None] > 0, np.clip(dot / dd[:, None], 0.0, 1.0), 0.0)
    ex = c[..., 0] - t * d[:, None, 0]
    ey = c[..., 1] - t * d[:, None, 1]
    reach = threats[None, :, 2] + clearance
    return (ex * ex + ey * ey >= reach * reach).all(axis=1)


def _wavefront(free: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    """8-connected breadth-first steps from ``source`` over ``free`` cells (-1: unreached)."""
    steps = np.full(free.shape, -1, dtype=np.int64)
    steps[source] = 0
    frontier = np.zeros_like(free)
    frontier[source] = True
    d = 0
    while frontier.any():
        grown = np.zeros_like(frontier)
        padded = np.pad(frontier, 1)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                grown |= padded[1 + dr:padded.shape[0] - 1 + dr, 1 + dc:padded.shape[1] - 1 + dc]
        frontier = grown & free & (steps < 0)
        d += 1
        steps[frontier] = d
    return steps


NEIGHBOURS = ((-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1))


def find_path(shape: tuple[int, int], start: np.ndarray, end: np.ndarray, threats: np.ndarray,
              rules: LayoutRules = LayoutRules()) -> np.ndarray | None:
    """A threat-free polyline start -> end as (P, 2) points, or None when the grid finds none.

    Coarse grid nodes whose centre lies R + clearance + one cell diagonal from every threat
    are free (so a step between free nodes keeps R + clearance); the wavefront from the end
    reaches the start's node or not; the node path found by walking down the steps is then
    pulled taut: from each kept point, the furthest later point seen by a clear segment.
    """
    nrows, ncols = shape
    g = rules.grid_cells
    h = (max(nrows, ncols) - 1.0) / (g - 1)
    gx, gy = int((ncols - 1.0) // h) + 1, int((nrows - 1.0) // h) + 1
    xs, ys = 1.0 + h * np.arange(gx), 1.0 + h * np.arange(gy)
    nodes = np.stack(np.broadcast_arrays(xs[None, :], ys[:, None]), axis=-1)   # (gy, gx, 2)
    diagonal = h * np.sqrt(2.0)
    free = np.ones((gy, gx), dtype=bool)
    for cx, cy, r in threats:
        free &= _distance(nodes, np.array([cx, cy])) >= r + rules.clearance + diagonal

    def node_of(p: np.ndarray) -> tuple[int, int]:
        return (int(np.clip(np.rint((p[1] - 1.0) / h), 0, gy - 1)),
                int(np.clip(np.rint((p[0] - 1.0) / h), 0, gx - 1)))

    s, e = node_of(start), node_of(end)
    if not (free[s] and free[e]):
        return None
    steps = _wavefront(free, e)
    if steps[s] < 0:
        return None
    # walk down the steps from the start's node to the end's node (first neighbour in order)
    cells = [s]
    while cells[-1] != e:
        r, c = cells[-1]
        for dr, dc in NEIGHBOURS:
            rr, cc = r + dr, c + dc
            if 0 <= rr < gy and 0 <= cc < gx and steps[rr, cc] == steps[r, c] - 1:
                cells.append((rr, cc))
                break
    points = np.vstack([start[:2], [nodes[rc] for rc in cells], end[:2]])
    # string pulling: keep the furthest point visible from the last kept one
    kept, i = [0], 0
    while i < len(points) - 1:
        clear = segments_clear(points[i], points[i + 1:], threats, rules.clearance)
        if not clear[0]:
            return None  # the first step is always clear by construction; refuse if not
        i = i + 1 + int(np.flatnonzero(clear)[-1])
        kept.append(i)
    return points[kept]


def spread(polyline: np.ndarray, k: int) -> np.ndarray:
    """K points on a polyline (P, 2): its P - 2 interior corners, the rest splitting the
    longest pieces (ties: the earliest), so the K-waypoint path is the same polyline."""
    corners = polyline.shape[0] - 2
    if corners > k:
        raise ValueError(f"spread: the polyline has {corners} corners, more than K = {k}")
    seg = polyline[1:] - polyline[:-1]
    length = np.sqrt(seg[:, 0] * seg[:, 0] + seg[:, 1] * seg[:, 1])
    pieces = np.ones(seg.shape[0], dtype=np.int64)
    for _ in range(k - corners):
        pieces[int(np.argmax(length / pieces))] += 1
    out = []
    for j in range(seg.shape[0]):
        for m in range(pieces[j]):
            if j > 0 or m > 0:
                out.append(polyline[j] + seg[j] * (m / pieces[j]))
    return np.array(out)


def draw_layout(shape: tuple[int, int], density: Density, k: int, rng: np.random.Generator,
                rules: LayoutRules = LayoutRules()) -> Layout:
    """Draw layouts from ``rng`` until one has a proof path of at most ``k`` corners."""
    for attempt in range(1, rules.max_layouts + 1):
        start, end = _endpoints(shape, rules, rng)
        threats = _threats(shape, start, end, density, rules, rng)
        if threats is None:
            continue
        polyline = find_path(shape, start, end, threats, rules)
        if polyline is None or polyline.shape[0] - 2 > k:
            continue
        z = rules.height
        return Layout(start=np.array([*start, z]), end=np.array([*end, z]), threats=threats,
                      corners=polyline[1:-1], attempts=attempt)
    raise RuntimeError(f"draw_layout: no feasible layout in {rules.max_layouts} draws on a map "
                       f"of shape {shape} with {density}")
