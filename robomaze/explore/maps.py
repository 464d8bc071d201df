"""Exploration maps: procedural kinds (cave, rooms, office, open) and map files.

A map is a boolean wall grid ``walls[row, col]`` (row 0 at the top), one cell
``cell_size`` metres square. Every map has a wall border and exactly one free
region: free pockets cut off from the largest 4-connected free region are
filled, so "the true free area" (the coverage denominator) is what a robot
can reach.
"""

from __future__ import annotations

import os

import cv2
import numpy as np

KINDS = ("cave", "rooms", "office", "open")
WALL_CHARS = {"#", "*"}
FREE_CHARS = {".", " "}
START_CHARS = {"S", "P"}


class MapFormatError(ValueError):
    """A map file or text that does not parse; the message names the source and place."""


def _border(walls: np.ndarray) -> np.ndarray:
    walls[0, :] = walls[-1, :] = True
    walls[:, 0] = walls[:, -1] = True
    return walls


def largest_free_region(walls: np.ndarray) -> np.ndarray:
    """``walls`` with every free cell outside the largest 4-connected free region made wall."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats((~walls).astype(np.uint8), connectivity=4)
    if n <= 1:
        raise ValueError("the map has no free cell")
    keep = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return labels != keep


def cave(rng: np.random.Generator, n: int, *, fill: float = 0.45, iterations: int = 5) -> np.ndarray:
    """Cellular-automaton cave (the 4-5 rule) on a half-resolution grid, upsampled x2:
    passages of one to a few metres at 0.2 m cells."""
    m = max(8, n // 2)
    walls = rng.random((m, m)) < fill
    kernel = np.ones((3, 3), np.float32)
    for _ in range(iterations):
        _border(walls)
        count = cv2.filter2D(walls.astype(np.float32), -1, kernel, borderType=cv2.BORDER_CONSTANT)
        walls = count >= 5  # a cell is rock when 5 or more of its 3x3 block are rock
    walls = cv2.resize(walls.astype(np.uint8), (n, n), interpolation=cv2.INTER_NEAREST).astype(bool)
    return _border(walls)


def rooms(rng: np.random.Generator, n: int, *, grid: int = 21) -> np.ndarray:
    """labmaze's `RandomMaze` (rooms joined by one-cell corridors) scaled to ``n`` cells;
    walls thinned by one cell each side so that a wall is ~0.6 m, not ~1 m."""
    import labmaze

    maze = labmaze.RandomMaze(height=grid, width=grid, max_rooms=6, room_min_size=3, room_max_size=7,
                              spawns_per_room=0, objects_per_room=0,
                              random_seed=int(rng.integers(2**31 - 1)))
    text = str(maze.entity_layer).splitlines()
    coarse = np.array([[ch == "*" for ch in row] for row in text if row], dtype=np.uint8)
    walls = cv2.resize(coarse, (n, n), interpolation=cv2.INTER_NEAREST)
    walls = cv2.erode(walls, np.ones((3, 3), np.uint8)).astype(bool)
    return _border(walls)


def office(rng: np.random.Generator, n: int, *, corridor: int = 8, door: int = 5) -> np.ndarray:
    """One horizontal and one vertical corridor (1.6 m); the four blocks between them are
    rows of rooms 3-6 m wide with 1-cell walls, each with a 1 m door onto a corridor, and
    some doors between neighbouring rooms."""
    walls = np.zeros((n, n), bool)
    _border(walls)
    lo, hi = n // 3, 2 * n // 3
    hr = int(rng.integers(lo, hi - corridor))
    vc = int(rng.integers(lo, hi - corridor))
    row_spans = [(0, hr), (hr + corridor, n - 1)]  # inclusive wall rows of each block
    col_spans = [(0, vc), (vc + corridor, n - 1)]
    for r0, r1 in row_spans:
        for c0, c1 in col_spans:
            _rooms_in_block(walls, rng, r0, r1, c0, c1, hr, vc, corridor, door)
    return walls


def _rooms_in_block(walls, rng, r0, r1, c0, c1, hr, vc, corridor, door) -> None:
    h, w = r1 - r0, c1 - c0
    along_cols = w >= h  # split along the longer side so every room touches a corridor side
    length = w if along_cols else h
    cuts = [0]
    while length - cuts[-1] > 30:
        cuts.append(cuts[-1] + int(rng.integers(15, 31)))
    if length - cuts[-1] < 15 and len(cuts) > 1:
        cuts.pop()
    cuts.append(length)
    walls[r0, c0:c1 + 1] = walls[r1, c0:c1 + 1] = True
    walls[r0:r1 + 1, c0] = walls[r0:r1 + 1, c1] = True
    # the block side facing the horizontal corridor, and the one facing the vertical corridor
    h_side = r1 if r1 == hr else r0
    v_side = c1 if c1 == vc else c0
    for a, b in zip(cuts[:-1], cuts[1:]):
        if along_cols:
            ca, cb = c0 + a, c0 + b
            walls[r0:r1 + 1, cb] = True
            _door(walls, rng, h_side, None, ca, cb, door)
            if b != length and rng.random() < 0.3:
                _door(walls, rng, None, cb, r0, r1, door)
        else:
            ra, rb = r0 + a, r0 + b
            walls[rb, c0:c1 + 1] = True
            _door(walls, rng, None, v_side, ra, rb, door)
            if b != length and rng.random() < 0.3:
                _door(walls, rng, rb, None, c0, c1, door)


def _door(walls, rng, row, col, a, b, door) -> None:
    """Cut a ``door``-cell gap in the wall row ``row`` (between columns a..b) or column ``col``."""
    if b - a - 2 < door:
        return
    s = int(rng.integers(a + 1, b - door))
    n = walls.shape[0]
    if row is not None and 0 < row < n - 1:
        walls[row, s:s + door] = False
    elif col is not None and 0 < col < n - 1:
        walls[s:s + door, col] = False


def open_area(rng: np.random.Generator, n: int) -> np.ndarray:
    """An open hall with 6-12 scattered boxes and pillars (0.4-2.4 m)."""
    walls = np.zeros((n, n), bool)
    for _ in range(int(rng.integers(6, 13))):
        size = rng.integers(2, 13, size=2)
        r, c = rng.integers(3, n - 3 - size)
        if rng.random() < 0.5:
            walls[r:r + size[0], c:c + size[1]] = True
        else:
            rr, cc = np.ogrid[:n, :n]
            walls |= (rr - r) ** 2 + (cc - c) ** 2 <= (size[0] / 2) ** 2
    return _border(walls)


_GENERATORS = {"cave": cave, "rooms": rooms, "office": office, "open": open_area}


def generate(kind: str, rng: np.random.Generator, n: int = 100) -> np.ndarray:
    """A ``n`` x ``n`` wall grid of ``kind``, reduced to its largest free region."""
    if kind not in _GENERATORS:
        raise ValueError(f"map kind must be one of {KINDS}, got {kind!r}")
    if n < 20:
        raise ValueError(f"a procedural map needs at least 20 x 20 cells, got {n}")
    for _ in range(20):
        walls = largest_free_region(_GENERATORS[kind](rng, n))
        if (~walls).mean() > 0.25:  # a degenerate cave draw: draw again from the same stream
            return walls
    raise ValueError(f"could not draw a {kind} map with a quarter of it free")


def parse_text(text: str, *, source: str = "<text>") -> tuple[np.ndarray, tuple[int, int] | None]:
    """``#``/``*`` wall, ``.``/space free, ``S``/``P`` an optional start: the maze layout characters."""
    lines = text.splitlines()
    while lines and not lines[0].strip():
        lines.pop(0)
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise MapFormatError(f"{source}: the map is empty")
    width = len(lines[0])
    walls = np.zeros((len(lines), width), bool)
    start = None
    for r, line in enumerate(lines):
        if len(line) != width:
            raise MapFormatError(f"{source}, line {r + 1}: ragged row of {len(line)} characters "
                                 f"where the first has {width}")
        for c, ch in enumerate(line):
            if ch in WALL_CHARS:
                walls[r, c] = True
            elif ch in START_CHARS:
                if start is not None:
                    raise MapFormatError(f"{source}, line {r + 1}, column {c + 1}: a second start cell")
                start = (r, c)
            elif ch not in FREE_CHARS and ch != "G":
                raise MapFormatError(f"{source}, line {r + 1}, column {c + 1}: unknown character {ch!r} "
                                     "(expected '#' wall, '.' free, 'S' start)")
    if walls.all():
        raise MapFormatError(f"{source}: the map has no free cell")
    return walls, start


def load_map(spec: str, *, scale: int = 1) -> tuple[np.ndarray, tuple[int, int] | None]:
    """A map from a ``.png`` (dark pixels, < 128, are wall), a text file, or map text itself.

    Each character or pixel becomes ``scale`` x ``scale`` cells. Returns (walls, start or None).
    """
    if isinstance(scale, bool) or not isinstance(scale, (int, np.integer)) or scale < 1:
        raise ValueError(f"map_scale must be a positive integer, got {scale!r}")
    start = None
    if not str(spec).strip():
        raise MapFormatError("the map is empty")
    if "\n" not in spec and spec.lower().endswith(".png"):
        if not os.path.isfile(spec):
            raise MapFormatError(f"{spec}: no such map file")
        img = cv2.imread(spec, cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise MapFormatError(f"{spec}: not a readable PNG image")
        walls = np.asarray(img) < 128
    elif "\n" not in spec and os.path.splitext(spec)[1] in (".txt", ".map", ""):
        if not os.path.isfile(spec):
            raise MapFormatError(f"{spec}: no such map file (give a .png, a text file, or map text)")
        with open(spec, encoding="utf-8") as fh:
            walls, start = parse_text(fh.read(), source=spec)
    else:
        walls, start = parse_text(spec)
    if scale > 1:
        walls = np.kron(walls, np.ones((scale, scale), bool))
        if start is not None:
            start = (start[0] * scale + scale // 2, start[1] * scale + scale // 2)
    if min(walls.shape) < 5:
        raise MapFormatError(f"the map is {walls.shape[0]} x {walls.shape[1]} cells; it needs at least 5 x 5")
    walls = _border(walls.copy())
    if start is not None and walls[start]:
        raise ValueError(f"the map's start cell {start} is inside a wall")
    return walls, start
