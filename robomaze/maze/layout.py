"""The `Maze` value: a wall grid with a start and a goal cell.

Every world of the ball-maze family (grid, MuJoCo board, iCub) reports the ball's
cell in these coordinates: ``(row, col)`` with row 0 at the top (north) of the
text layout and col 0 at the left (west).
"""

from __future__ import annotations

import hashlib
import os
from collections import deque
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

Cell = tuple[int, int]

# Text characters. robomaze's own format first, then labmaze's entity layer.
WALL_CHARS = {"#", "*"}
FREE_CHARS = {".", " "}
START_CHARS = {"S", "P"}
GOAL_CHARS = {"G"}


class MazeFormatError(ValueError):
    """A layout could not be read; the message names the source, line and column."""

    def __init__(self, message: str, *, source: str | None = None, line: int | None = None,
                 column: int | None = None):
        self.source = source
        self.line = line
        self.column = column
        where = []
        if source:
            where.append(str(source))
        if line is not None:
            where.append(f"line {line}")
        if column is not None:
            where.append(f"column {column}")
        prefix = ", ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)


@dataclass(frozen=True, eq=False)
class Maze:
    """A rectangular maze.

    Attributes:
        walls: 2-D boolean array, True = wall, indexed ``[row, col]``.
        start: the ball's start cell ``(row, col)``.
        goal: the goal cell ``(row, col)`` (a pocket that captures the ball).
    """

    walls: np.ndarray
    start: Cell
    goal: Cell
    name: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        walls = np.asarray(self.walls)
        if walls.ndim != 2 or walls.shape[0] < 2 or walls.shape[1] < 2:
            raise ValueError(f"walls must be a 2-D array of at least 2x2 cells, got shape {walls.shape}")
        if walls.dtype != np.bool_:
            if not np.isin(walls, (0, 1)).all():
                raise ValueError("walls must be boolean (or 0/1)")
            walls = walls.astype(bool)
        walls = walls.copy()
        walls.setflags(write=False)
        object.__setattr__(self, "walls", walls)
        for label in ("start", "goal"):
            cell = tuple(int(v) for v in getattr(self, label))
            if len(cell) != 2:
                raise ValueError(f"{label} must be a (row, col) pair, got {getattr(self, label)!r}")
            r, c = cell
            if not (0 <= r < walls.shape[0] and 0 <= c < walls.shape[1]):
                raise ValueError(f"{label} {cell} lies outside the {walls.shape[0]}x{walls.shape[1]} maze")
            if walls[r, c]:
                raise ValueError(f"{label} {cell} lies inside a wall")
            object.__setattr__(self, label, cell)
        if self.start == self.goal:
            raise ValueError(f"start and goal are the same cell {self.start}")

    # ------------------------------------------------------------------ shape
    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.walls.shape)  # type: ignore[return-value]

    @property
    def free(self) -> np.ndarray:
        return ~self.walls

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Maze):
            return NotImplemented
        return (self.start == other.start and self.goal == other.goal
                and self.walls.shape == other.walls.shape and bool((self.walls == other.walls).all()))

    def __hash__(self) -> int:
        return hash(self.layout_hash)

    @property
    def layout_hash(self) -> str:
        """A short stable hash of walls, start and goal (names a layout in results)."""
        return hashlib.sha1(self.to_text().encode()).hexdigest()[:12]

    # ------------------------------------------------------------------- text
    def to_text(self) -> str:
        rows = []
        for r in range(self.shape[0]):
            chars = []
            for c in range(self.shape[1]):
                if (r, c) == self.start:
                    chars.append("S")
                elif (r, c) == self.goal:
                    chars.append("G")
                else:
                    chars.append("#" if self.walls[r, c] else ".")
            rows.append("".join(chars))
        return "\n".join(rows) + "\n"

    @classmethod
    def from_text(cls, text: str, *, source: str | None = None, name: str = "") -> "Maze":
        """Parse ``#`` wall, ``.`` free, ``S`` start, ``G`` goal.

        labmaze's entity layer (``*`` wall, space free, ``P`` spawn, ``G`` goal) is
        accepted too. Blank lines before and after the grid are ignored; trailing
        whitespace is not (a space is a free cell in labmaze's format), except the
        line terminator.
        """
        lines = text.splitlines()
        first = 0
        while first < len(lines) and lines[first].strip() == "":
            first += 1
        last = len(lines)
        while last > first and lines[last - 1].strip() == "":
            last -= 1
        body = lines[first:last]
        if not body:
            raise MazeFormatError("the layout is empty", source=source)
        width = len(body[0])
        walls = np.zeros((len(body), width), dtype=bool)
        starts: list[tuple[int, int, int, int]] = []  # (row, col, line, column)
        goals: list[tuple[int, int, int, int]] = []
        for r, line in enumerate(body):
            lineno = first + r + 1
            if len(line) != width:
                raise MazeFormatError(
                    f"ragged row: {len(line)} characters where the first row has {width}",
                    source=source, line=lineno, column=min(len(line), width) + 1)
            for c, ch in enumerate(line):
                if ch in WALL_CHARS:
                    walls[r, c] = True
                elif ch in FREE_CHARS:
                    pass
                elif ch in START_CHARS:
                    starts.append((r, c, lineno, c + 1))
                elif ch in GOAL_CHARS:
                    goals.append((r, c, lineno, c + 1))
                else:
                    raise MazeFormatError(
                        f"unknown character {ch!r} (expected one of '#', '.', 'S', 'G' or labmaze's '*', ' ', 'P')",
                        source=source, line=lineno, column=c + 1)
        for label, found in (("start", starts), ("goal", goals)):
            if not found:
                raise MazeFormatError(f"no {label} cell ('{'S' if label == 'start' else 'G'}')", source=source)
            if len(found) > 1:
                _, _, ln, col = found[1]
                raise MazeFormatError(f"a second {label} cell (the first is at line {found[0][2]}, "
                                      f"column {found[0][3]})", source=source, line=ln, column=col)
        (sr, sc, _, _), (gr, gc, _, _) = starts[0], goals[0]
        return cls(walls, (sr, sc), (gr, gc), name=name)

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> "Maze":
        path = os.fspath(path)
        try:
            with open(path, encoding="utf-8") as fh:
                text = fh.read()
        except OSError as exc:
            raise MazeFormatError(f"cannot read layout: {exc.strerror}", source=path) from exc
        return cls.from_text(text, source=path, name=os.path.splitext(os.path.basename(path))[0])

    @classmethod
    def from_list(cls, rows: Sequence[Sequence[object]], *, source: str | None = None) -> "Maze":
        """Accept gymnasium-robotics style maps: 1 wall, 0 free, "r" start, "g" goal.

        ``"c"`` (a cell that may hold either) is not a fixed start or goal and is
        rejected with an explanation rather than guessed.
        """
        if not rows or not all(isinstance(r, (list, tuple)) for r in rows):
            raise MazeFormatError("a list map must be a non-empty list of rows (lists)", source=source)
        width = len(rows[0])
        chars = []
        for r, row in enumerate(rows):
            if len(row) != width:
                raise MazeFormatError(f"ragged row: {len(row)} entries where the first row has {width}",
                                      source=source, line=r + 1)
            line = []
            for c, v in enumerate(row):
                if isinstance(v, (bool, np.bool_)):
                    v = int(v)
                if v == 1 and not isinstance(v, str):
                    line.append("#")
                elif v == 0 and not isinstance(v, str):
                    line.append(".")
                elif v in ("r", "R"):
                    line.append("S")
                elif v in ("g", "G"):
                    line.append("G")
                elif v in ("c", "C"):
                    raise MazeFormatError("'c' cells (start or goal chosen at reset) are not supported: "
                                          "mark one 'r' and one 'g'", source=source, line=r + 1, column=c + 1)
                else:
                    raise MazeFormatError(f"unknown map entry {v!r} (expected 1, 0, 'r' or 'g')",
                                          source=source, line=r + 1, column=c + 1)
            chars.append("".join(line))
        return cls.from_text("\n".join(chars), source=source)

    def to_list(self) -> list[list[object]]:
        out: list[list[object]] = []
        for r in range(self.shape[0]):
            row: list[object] = []
            for c in range(self.shape[1]):
                row.append("r" if (r, c) == self.start else "g" if (r, c) == self.goal
                           else int(self.walls[r, c]))
            out.append(row)
        return out

    # ------------------------------------------------------------ path search
    def bfs_distances(self, source: Cell | None = None) -> np.ndarray:
        """4-connected BFS distance over free cells from ``source`` (default start); -1 = unreachable."""
        return bfs_distances(self.walls, self.start if source is None else source)

    def shortest_path(self) -> list[Cell] | None:
        """A shortest 4-connected path of cells from start to goal, or None."""
        dist = bfs_distances(self.walls, self.goal)
        if dist[self.start] < 0:
            return None
        path = [self.start]
        cur = self.start
        while cur != self.goal:
            r, c = cur
            for dr, dc in ((-1, 0), (0, 1), (1, 0), (0, -1)):
                nr, nc = r + dr, c + dc
                if 0 <= nr < self.shape[0] and 0 <= nc < self.shape[1] and dist[nr, nc] == dist[r, c] - 1:
                    cur = (nr, nc)
                    break
            path.append(cur)
        return path

    @property
    def connected(self) -> bool:
        """True if a 4-connected free path joins start and goal (ignores tilt dynamics)."""
        return bool(self.bfs_distances()[self.goal] >= 0)

    def with_cells(self, *, start: Cell | None = None, goal: Cell | None = None) -> "Maze":
        return Maze(self.walls, self.start if start is None else start,
                    self.goal if goal is None else goal, name=self.name)

    def rasterize(self, n: int) -> np.ndarray:
        """Resample the wall grid to an ``n`` x ``n`` occupancy grid (True = wall).

        Each output cell takes the majority of the maze area it covers (ties count
        as wall), which is what a camera that sees the board and discretises it at
        ``n`` x ``n`` recovers at best.
        """
        return rasterize(self.walls, n)


def bfs_distances(walls: np.ndarray, source: Cell) -> np.ndarray:
    h, w = walls.shape
    dist = np.full((h, w), -1, dtype=np.int64)
    if walls[source]:
        return dist
    dist[source] = 0
    queue = deque([source])
    while queue:
        r, c = queue.popleft()
        d = dist[r, c] + 1
        for nr, nc in ((r - 1, c), (r, c + 1), (r + 1, c), (r, c - 1)):
            if 0 <= nr < h and 0 <= nc < w and not walls[nr, nc] and dist[nr, nc] < 0:
                dist[nr, nc] = d
                queue.append((nr, nc))
    return dist


def rasterize(walls: np.ndarray, n: int) -> np.ndarray:
    if int(n) != n or n < 2:
        raise ValueError(f"grid size must be an integer >= 2, got {n!r}")
    n = int(n)
    h, w = walls.shape
    # Supersample so every output cell covers a whole number of samples.
    k = int(np.lcm(n, np.lcm(h, w)))
    if k > 4096:
        k = n * max(1, int(np.ceil(max(h, w) / n)) * 8)
    rows = (np.arange(k) * h) // k
    cols = (np.arange(k) * w) // k
    fine = walls[np.ix_(rows, cols)].astype(np.float64)
    s = k // n
    fine = fine[: s * n, : s * n]
    frac = fine.reshape(n, s, n, s).mean(axis=(1, 3))
    return frac >= 0.5


def load_layouts(directory: str | os.PathLike) -> list[Maze]:
    """Every ``*.txt`` layout file in a directory, sorted by name."""
    directory = os.fspath(directory)
    if not os.path.isdir(directory):
        raise MazeFormatError("not a directory of layout files", source=directory)
    names = sorted(f for f in os.listdir(directory) if f.endswith(".txt"))
    if not names:
        raise MazeFormatError("no *.txt layout files found", source=directory)
    return [Maze.from_file(os.path.join(directory, f)) for f in names]


def as_maze(layout: "Maze | str | os.PathLike | Iterable[Iterable[object]]") -> Maze:
    """Coerce a `Maze`, layout text, a file path or a list map to a `Maze`."""
    if isinstance(layout, Maze):
        return layout
    if isinstance(layout, os.PathLike):
        return Maze.from_file(layout)
    if isinstance(layout, str):
        if "\n" not in layout and os.path.exists(layout):
            return Maze.from_file(layout)
        if "\n" not in layout and layout.endswith(".txt"):
            raise MazeFormatError("layout file not found", source=layout)
        return Maze.from_text(layout)
    if isinstance(layout, (list, tuple)):
        return Maze.from_list(layout)  # type: ignore[arg-type]
    raise TypeError(f"cannot make a Maze from {type(layout).__name__}")
