from collections import deque

import numpy as np
import pytest

from robomaze.maze import (KINDS, Maze, can_reach_goal, directions, generate, moves_to_goal, optimal_moves, roll,
                           roll_all, solvable, tilt_model)

NE, NW, SW, SE = directions("diagonal")
N, E, S, W = directions("all")[4:]


def test_axis_roll_stops_at_wall():
    m = Maze.from_text("#######\n#S...G#\n#.....#\n#######\n")
    rest, path, captured = roll(m, (2, 1), E)
    assert rest == (2, 5) and not captured and path == [(2, c) for c in range(1, 6)]


def test_goal_pocket_captures_mid_roll():
    m = Maze.from_text("#######\n#S.G..#\n#######\n")
    rest, path, captured = roll(m, (1, 1), E)
    assert captured and rest == (1, 3) and path[-1] == (1, 3)


def test_diagonal_rests_in_a_corner_and_slides_along_walls():
    m = Maze.from_text("######\n#....#\n#....#\n#S..G#\n######\n")
    rest, path, captured = roll(m, (3, 1), NE)
    # diagonal until the north wall, then slides east along it into the NE corner
    assert rest == (1, 4) and not captured
    assert path[:3] == [(3, 1), (2, 2), (1, 3)]
    r, c = rest
    assert m.walls[r - 1, c] and m.walls[r, c + 1]


def test_no_diagonal_squeeze_between_touching_walls():
    # Ball at (2,1): north (1,1) and east (2,2) are walls, NE (1,2) is free.
    m = Maze.from_text("#####\n#..G#\n##..#\n#S#.#\n#####\n")
    rest, _, _ = roll(m, (3, 1), NE)
    assert rest == (3, 1)  # (2,1) wall north and (3,2) wall east: stuck in a corner


def test_wall_corner_tie_break_is_vertical_first():
    # V and H free, the diagonal cell a wall: the ball moves vertically first.
    m = Maze.from_text("#####\n#.#.#\n#S.G#\n#####\n")
    rest, path, _ = roll(m, (2, 1), NE)
    assert path[1] == (1, 1)


def test_vectorised_roll_matches_scalar_roll():
    for seed in range(12):
        m = generate(17, kind=KINDS[seed % 3], seed=seed)
        for d in directions("all"):
            table = roll_all(m.walls, m.goal, d)
            for r, c in np.argwhere(~m.walls):
                assert tuple(table[r, c]) == roll(m, (r, c), d)[0]


def _bfs_moves(m, action_set="diagonal"):
    seen, q = {m.start: 0}, deque([m.start])
    while q:
        s = q.popleft()
        for d in directions(action_set):
            t, _, cap = roll(m, s, d)
            if cap:
                return seen[s] + 1
            if t not in seen:
                seen[t] = seen[s] + 1
                q.append(t)
    return None


def test_optimal_moves_matches_plain_bfs_over_rolls():
    for seed in range(20):
        for unsolv in (False, True):
            m = generate(16, kind=KINDS[seed % 3], seed=seed, unsolvable=unsolv)
            for aset in ("diagonal", "all"):
                assert optimal_moves(m, action_set=aset) == _bfs_moves(m, aset)
                assert solvable(m, action_set=aset) == (_bfs_moves(m, aset) is not None)


def test_tilt_solvable_implies_connected_not_conversely():
    # Tilt dynamics are more restrictive than walking: a ball can't stop mid-corridor.
    corridor = Maze.from_text("#######\n#S.G..#\n#######\n")
    assert corridor.connected
    # Rolling east passes the goal pocket, so it is tilt-solvable.
    assert solvable(corridor, action_set="all")
    # With diagonal tilts only, the east-west corridor still works (slides along walls).
    assert solvable(corridor)
    for seed in range(30):
        g = generate(16, seed=seed)
        if solvable(g):
            assert g.connected
    # A sealed goal is neither walkable nor tilt-solvable.
    sealed = generate(16, seed=0, unsolvable=True)
    assert not sealed.connected and not solvable(sealed)


def test_moves_to_goal_is_consistent():
    m = generate(24, seed=2)
    d = moves_to_goal(m)
    assert d[m.goal] == 0 and d[m.start] == optimal_moves(m)
    assert np.array_equal(d >= 0, can_reach_goal(m))
    assert (d[m.walls] == -1).all()


def test_generated_mazes_are_tilt_solvable_with_min_moves():
    for seed in range(20):
        m = generate(16, kind=KINDS[seed % 3], seed=seed, min_moves=4)
        assert optimal_moves(m) >= 4


def test_tilt_model_probabilities_and_absorbing_goal():
    m = generate(16, seed=1)
    model = tilt_model(m, slip=0.2)
    assert np.allclose(model.prob.sum(axis=2), 1.0)
    g = model.state(m.goal)
    assert model.terminal[g] and (model.succ[g] == g).all() and (model.reward[g] == 0).all()
    assert model.n_actions == 5
    # action 0 = uniform over the four tilts
    assert np.allclose(model.prob[:, 0], 0.25)
    # action 1 (NE) executes NE with 1 - slip + slip/4
    assert np.allclose(model.prob[:, 1, 0], 0.8 + 0.05)
    with pytest.raises(ValueError, match="slip"):
        tilt_model(m, slip=1.5)
    with pytest.raises(ValueError, match="wall"):
        model.state((0, 0))


def test_walkable_but_not_tilt_solvable():
    # The goal sits below the start in an open room: walking reaches it, but no
    # diagonal tilt sequence ever rolls the ball over it; an axis tilt (S) does.
    m = Maze.from_text("#########\n#..S....#\n#..G..#.#\n#.....#.#\n###.#.#.#\n"
                       "#...#...#\n#...#...#\n#.......#\n#########\n")
    assert m.connected
    assert not solvable(m) and optimal_moves(m) is None
    assert solvable(m, action_set="all") and optimal_moves(m, action_set="all") == 1
