"""Dynamic grid world (robomaze.gridnav) and its envs: maps, search, obstacles, conflicts, views, errors."""

import numpy as np
import pytest

from robomaze.gridnav import GridWorld, astar, bfs_distances, load_map, make_map, map_set, parse_map
from robomaze.gridnav.mapf import cbs, first_conflict, prioritised, validate
from robomaze.gridnav.search import astar_many, astar_pyastar2d


def test_map_kinds_and_densities():
    rng = np.random.default_rng(0)
    assert make_map("free", 30, 0.0, rng).sum() == 0
    r = make_map("random", 100, 0.15, rng)
    assert r.shape == (100, 100) and r.sum() == 1500
    reg = make_map("regular", 100, 0.392, rng)
    # 5 x 5 blocks, 3-wide corridors: rows 3..7 blocked at columns 3..7, row 0..2 free
    assert reg[3:8, 3:8].all() and not reg[:3].any() and not reg[8:11, :].any()
    with pytest.raises(ValueError, match="map kind"):
        make_map("maze", 10, 0.1, rng)
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        make_map("random", 10, 1.0, rng)


def test_map_sets():
    rng = np.random.default_rng(1)
    m = map_set("random", rng)
    assert 17 <= m.shape[0] <= 21 and abs(m.mean() - 0.2) < 0.01
    assert map_set("warehouse", rng).shape == (33, 46)
    maze = map_set("maze", rng)
    assert maze.shape == (21, 21) and 0.2 < maze.mean() < 0.7
    with pytest.raises(ValueError, match="map set"):
        map_set("city", rng)


def test_text_maps(tmp_path):
    grid = parse_map("#####\n#..S#\n#.#G#\n#####\n")
    assert grid.shape == (4, 5) and grid[2, 2] and not grid[1, 1]
    movingai = "type octile\nheight 3\nwidth 4\nmap\n.@..\n..T.\n....\n"
    g2 = parse_map(movingai)
    assert g2.tolist() == [[False, True, False, False], [False, False, True, False], [False] * 4]
    p = tmp_path / "x.map"
    p.write_text(movingai)
    assert (load_map(str(p)) == g2).all()
    with pytest.raises(ValueError, match="unknown MovingAI character"):
        parse_map("type octile\nheight 1\nwidth 2\nmap\n.x\n")
    with pytest.raises(ValueError, match="does not exist"):
        load_map("/nonexistent.map")


def test_astar_matches_bfs_and_pyastar2d():
    rng = np.random.default_rng(3)
    grid = make_map("random", 40, 0.25, rng)
    free = np.argwhere(~grid)
    for _ in range(20):
        s, g = map(tuple, free[rng.choice(len(free), 2, replace=False)])
        d = bfs_distances(grid, s)[g]
        p = astar(grid, s, g)
        if d < 0:
            assert p is None
            continue
        assert len(p) - 1 == d and p[0] == s and p[-1] == g
        assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 and not grid[b] for a, b in zip(p, p[1:]))
        q = astar_pyastar2d(grid, s, g)
        assert q is not None and len(q) == len(p)
    flat = grid.ravel().astype(np.uint8)
    starts = np.flatnonzero(~grid.ravel())[:10]
    goals = np.flatnonzero(~grid.ravel())[-10:]
    cells, off = astar_many(flat, 40, 40, starts, goals)
    for k in range(10):
        d = bfs_distances(grid, divmod(int(starts[k]), 40))[divmod(int(goals[k]), 40)]
        assert off[k + 1] - off[k] == (d + 1 if d >= 0 else 0)


def _corridor_world(n_obst=0):
    grid = parse_map("#######\n#.....#\n#######\n")
    return GridWorld(grid, fov=3, frames=2)


def test_robot_conflicts_walls_and_swaps():
    w = GridWorld(np.zeros((3, 5), bool), fov=3, frames=1)
    # two robots facing each other in row 1: a swap is a conflict, both stay
    w.reset([w.flat((1, 1)), w.flat((1, 2))], [w.flat((1, 4)), w.flat((1, 0))], 0, np.random.default_rng(0))
    w.step([4, 3], np.random.default_rng(0))
    assert w.cell(w.rpos[0]) == (1, 1) and w.cell(w.rpos[1]) == (1, 2) and list(w.code) == [3, 3]
    # following: robot 0 moves into the cell robot 1 leaves
    w.step([4, 1], np.random.default_rng(0))
    assert w.cell(w.rpos[0]) == (1, 2) and w.cell(w.rpos[1]) == (0, 2) and list(w.code) == [0, 0]
    # off the map is a static conflict
    w.step([0, 1], np.random.default_rng(0))
    assert w.code[1] == 1 and w.cell(w.rpos[1]) == (0, 2)
    # two robots entering one cell: both stay
    w.step([0, 2], np.random.default_rng(0))  # robot 1 wants (1, 2) where robot 0 idles
    assert w.code[1] == 3 and w.cell(w.rpos[1]) == (0, 2)


def test_obstacles_follow_their_paths_and_turn_back():
    grid = np.zeros((1, 8), bool)
    w = GridWorld(grid, fov=1, frames=1, p_wait=1.0)
    w.reset([w.flat((0, 7))], [w.flat((0, 6))], 1, np.random.default_rng(5))
    path = w.opath[0, :w.olen[0]].tolist()
    seen = [int(w.opos[0])]
    for _ in range(3 * len(path)):
        w.step([0], np.random.default_rng(0))
        seen.append(int(w.opos[0]))
    assert all(c in path for c in seen)
    assert all(abs(a - b) <= 1 for a, b in zip(seen, seen[1:]))
    assert 7 not in seen  # never enters the robot's cell


def test_obstacle_blocks_robot_and_waits_for_it():
    # robot at (0,0) wants (0,1); an obstacle's path runs through (0,1)
    grid = np.zeros((1, 3), bool)
    w = GridWorld(grid, fov=1, frames=1, p_wait=1.0)
    w.reset([0], [2], 0, np.random.default_rng(0))
    w.opath = np.array([[2, 1]], np.int64)
    w.olen = np.array([2])
    w.ok = np.array([0])
    w.odir = np.array([1])
    w.opos = np.array([2])
    w.occ_o = np.zeros(3, np.int64)
    w.occ_o[2] = 1
    w.step([4], np.random.default_rng(0))  # obstacle moves 2 -> 1 first, robot is then blocked
    assert int(w.opos[0]) == 1 and w.code[0] == 2 and int(w.rpos[0]) == 0


def test_view_channels_and_guidance_gain():
    w = GridWorld(np.zeros((9, 9), bool), fov=5, frames=2)
    w.reset([w.flat((4, 0))], [w.flat((4, 8))], 0, np.random.default_rng(0))
    v = w.stack[0, -1].copy()
    assert v.shape == (4, 5, 5)
    assert v[0, :, :2].all() and not v[0, :, 2:].any()  # two columns off the map on the left
    assert v[3, 2, 3:].all()  # the path runs right along the middle row
    w.step([4], np.random.default_rng(0))
    assert w.gain[0] == 1 and w.ptr[0] == 2
    assert (w.stack[0, 0] == v).all()  # older frame kept


def test_prioritised_and_cbs_are_valid():
    rng = np.random.default_rng(2)
    grid = make_map("random", 12, 0.1, rng)
    w = GridWorld(grid, fov=3)
    free = w.free_cells
    starts = rng.choice(free, 6, replace=False)
    goals = rng.choice(free, 6, replace=False)
    paths, failed = prioritised(grid, starts, goals, 60)
    assert not failed.any()
    validate(grid, starts, goals, paths)
    sol = cbs(grid, starts, goals, 60, time_limit_s=20)
    assert sol is not None
    validate(grid, starts, goals, sol)
    assert sum(p.size for p in sol) <= sum(p.size for p in paths)  # CBS is optimal
    # a real swap conflict is found
    assert first_conflict([np.array([0, 1]), np.array([1, 0])])[1] == "e"
