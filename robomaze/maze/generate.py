"""Seeded maze generation on top of labmaze (DeepMind Lab's maze generator).

Kinds:

* ``"perfect"``: labmaze's corridor maze with no rooms and no extra connections
  (a spanning tree of corridors: exactly one corridor route between two cells).
* ``"rooms"``: up to four rectangular rooms joined by corridors.
* ``"braided"``: a corridor maze with extra connections, hence loops.

labmaze only makes odd-sized grids; an even size ``n`` is generated at ``n - 1``
and padded with one more wall row (south) and column (east), so any size >= 7
works. Start and goal are placed by robomaze (not by labmaze's spawn tokens) so
that the maze is solvable *under tilt dynamics* (`robomaze.maze.tilt.solvable`),
with at least ``min_moves`` tilts between them when the layout allows it.
"""

from __future__ import annotations

import numpy as np

from .layout import Maze
from .tilt import moves_to_goal

KINDS = ("perfect", "rooms", "braided")
_MAX_TRIES = 64


def _labmaze_walls(size: int, kind: str, seed: int) -> np.ndarray:
    import labmaze  # imported lazily: labmaze is only needed to generate

    odd = size if size % 2 == 1 else size - 1
    common = dict(height=odd, width=odd, random_seed=int(seed), spawns_per_room=0, objects_per_room=0)
    if kind == "perfect":
        m = labmaze.RandomMaze(max_rooms=0, simplify=False, extra_connection_probability=0.0, **common)
    elif kind == "rooms":
        room_max = max(3, min(7, (odd - 3) // 3))
        m = labmaze.RandomMaze(max_rooms=4, room_min_size=3, room_max_size=room_max, simplify=True,
                               extra_connection_probability=0.05, **common)
    elif kind == "braided":
        m = labmaze.RandomMaze(max_rooms=0, simplify=False, extra_connection_probability=0.25, **common)
    else:
        raise ValueError(f"unknown maze kind {kind!r}: expected one of {KINDS}")
    grid = np.array([list(row) for row in str(m.entity_layer).splitlines() if row != ""])
    walls = grid == "*"
    if walls.shape != (odd, odd):
        raise RuntimeError(f"labmaze returned a {walls.shape} grid for size {odd}")
    if odd != size:
        walls = np.pad(walls, ((0, 1), (0, 1)), constant_values=True)
    return walls


def generate(size: int = 16, *, kind: str = "perfect", seed: int = 0, min_moves: int = 4,
             unsolvable: bool = False, action_set: str = "diagonal") -> Maze:
    """A seeded maze of ``size`` x ``size`` cells; same arguments, same maze.

    ``unsolvable=True`` seals the goal off: its four neighbours become walls, so no
    tilt (nor any path) can reach it. Used to test that agents refuse to start.
    """
    if int(size) != size or size < 7:
        raise ValueError(f"maze size must be an integer >= 7, got {size!r}")
    if kind not in KINDS:
        raise ValueError(f"unknown maze kind {kind!r}: expected one of {KINDS}")
    if min_moves < 1:
        raise ValueError(f"min_moves must be >= 1, got {min_moves}")
    size = int(size)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), size, KINDS.index(kind)]))
    for _ in range(_MAX_TRIES):
        walls = _labmaze_walls(size, kind, int(rng.integers(2**31 - 1)))
        free = np.argwhere(~walls)
        if len(free) < 4:
            continue
        goal = tuple(int(v) for v in free[rng.integers(len(free))])
        if unsolvable:
            walls = walls.copy()
            for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                r, c = goal[0] + dr, goal[1] + dc
                if 0 <= r < size and 0 <= c < size:
                    walls[r, c] = True
            candidates = [tuple(int(v) for v in p) for p in np.argwhere(~walls) if tuple(p) != goal]
            if not candidates:
                continue
            start = candidates[rng.integers(len(candidates))]
            return Maze(walls, start, goal, name=f"{kind}-{size}-s{seed}-sealed")
        probe = Maze(walls, tuple(free[0]) if tuple(free[0]) != goal else tuple(free[1]), goal)
        dist = moves_to_goal(probe, action_set=action_set)
        reachable = dist[dist > 0]
        if reachable.size == 0 or reachable.max() < min_moves:
            continue
        # Starts from the harder half of the reachable cells (in tilts), never
        # easier than min_moves.
        floor = max(min_moves, int(np.median(reachable)))
        cand = np.argwhere(dist >= floor)
        r, c = cand[rng.integers(len(cand))]
        return Maze(walls, (int(r), int(c)), goal, name=f"{kind}-{size}-s{seed}")
    raise RuntimeError(f"could not place start and goal {min_moves}+ tilts apart in a {size}x{size} "
                       f"{kind} maze after {_MAX_TRIES} layouts (seed {seed}); lower min_moves")
