"""Write the classic layouts robomaze evaluates "mazes people draw" on.

Perfect mazes with one-cell corridors (Kruskal), recursive division and a
spiral, 17x17 to 33x33, every one with a grid path from start to goal; start
and goal are the two ends of the longest shortest path from a random cell (a
double BFS), not placed by the tilt MDP, so the set is not biased towards what
the thesis's tilts can solve. Rerun: ``python scripts/make_classic_layouts.py``
(writes robomaze/assets/layouts/classic/*.txt).
"""

from __future__ import annotations

import os

import numpy as np

from robomaze.maze import Maze, bfs_distances
from robomaze.maze.generate import division_walls, kruskal_walls

OUT = os.path.join(os.path.dirname(__file__), "..", "robomaze", "assets", "layouts", "classic")


def spiral_walls(odd: int) -> np.ndarray:
    """A square spiral corridor of one-cell width, walls one cell thick."""
    walls = np.ones((odd, odd), dtype=bool)
    r, c = 1, 1
    dirs = ((0, 1), (1, 0), (0, -1), (-1, 0))
    walls[r, c] = False
    k = 0
    lo, hi = 1, odd - 2
    top, left, bottom, right = 1, 1, odd - 2, odd - 2
    while True:
        dr, dc = dirs[k % 4]
        moved = False
        while True:
            nr, nc = r + dr, c + dc
            nnr, nnc = nr + dr, nc + dc
            if not (top <= nr <= bottom and left <= nc <= right):
                break
            # stop two cells short of an open corridor, so a wall stays between turns
            if 0 <= nnr < odd and 0 <= nnc < odd and not walls[nnr, nnc]:
                break
            r, c = nr, nc
            walls[r, c] = False
            moved = True
        if not moved:
            break
        k += 1
    return walls


def far_pair(walls: np.ndarray, rng) -> tuple:
    free = np.argwhere(~walls)
    a = tuple(int(v) for v in free[rng.integers(len(free))])
    d = bfs_distances(walls, a)
    b = tuple(int(v) for v in np.argwhere(d == d.max())[0])
    d = bfs_distances(walls, b)
    c = tuple(int(v) for v in np.argwhere(d == d.max())[0])
    return b, c


def main() -> None:
    os.makedirs(OUT, exist_ok=True)
    rng = np.random.default_rng(0)
    made = []
    for size in (17, 25, 33):
        for kind, walls in (("kruskal", kruskal_walls(size, rng)), ("division", division_walls(size, rng)),
                            ("spiral", spiral_walls(size))):
            start, goal = far_pair(walls, rng)
            m = Maze(walls, start, goal)
            assert m.connected
            path = os.path.join(OUT, f"{kind}-{size}.txt")
            with open(path, "w") as fh:
                fh.write(m.to_text())
            made.append(path)
    print("\n".join(os.path.relpath(p) for p in made))


if __name__ == "__main__":
    main()
