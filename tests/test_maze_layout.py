import numpy as np
import pytest

from robomaze.maze import KINDS, Maze, MazeFormatError, as_maze, generate, load_layouts, rasterize

SMALL = """\
#######
#S....#
#.###.#
#...#G#
#######
"""


def test_text_round_trip():
    m = Maze.from_text(SMALL)
    assert m.shape == (5, 7) and m.start == (1, 1) and m.goal == (3, 5)
    assert m.walls[0].all() and not m.walls[1, 2]
    assert m.to_text() == SMALL
    assert Maze.from_text(m.to_text()) == m


def test_labmaze_characters_accepted():
    text = SMALL.replace("#", "*").replace(".", " ").replace("S", "P")
    assert Maze.from_text(text) == Maze.from_text(SMALL)


def test_list_map_round_trip():
    m = Maze.from_text(SMALL)
    rows = m.to_list()
    assert rows[1][1] == "r" and rows[3][5] == "g" and rows[0][0] == 1 and rows[1][2] == 0
    assert Maze.from_list(rows) == m


@pytest.mark.parametrize("text, line, column, words", [
    ("####\n#S.#\n#..\n#G.#\n####\n", 3, 4, "ragged row"),
    ("####\n#SX#\n#.G#\n####\n", 2, 3, "unknown character 'X'"),
    ("####\n#..#\n#.G#\n####\n", None, None, "no start"),
    ("####\n#S.#\n#..#\n####\n", None, None, "no goal"),
    ("####\n#SS#\n#.G#\n####\n", 2, 3, "second start"),
    ("####\n#SG#\n#.G#\n####\n", 3, 3, "second goal"),
])
def test_malformed_text_names_line_and_column(text, line, column, words):
    with pytest.raises(MazeFormatError) as err:
        Maze.from_text(text, source="m.txt")
    assert err.value.line == line and err.value.column == column
    assert words in str(err.value) and str(err.value).startswith("m.txt")
    if line is not None:
        assert f"line {line}, column {column}" in str(err.value)


def test_empty_layout_and_bad_list_maps():
    with pytest.raises(MazeFormatError, match="empty"):
        Maze.from_text("\n\n")
    with pytest.raises(MazeFormatError, match="ragged"):
        Maze.from_list([[1, 1, 1], [1, "r"], [1, "g", 1]])
    with pytest.raises(MazeFormatError, match="'c' cells"):
        Maze.from_list([[1, 1, 1, 1], [1, "r", "c", 1], [1, "g", 0, 1], [1, 1, 1, 1]])
    with pytest.raises(MazeFormatError, match="unknown map entry 7"):
        Maze.from_list([[1, 1, 1, 1], [1, "r", 7, 1], [1, "g", 0, 1], [1, 1, 1, 1]])


def test_start_or_goal_inside_a_wall_is_rejected():
    walls = Maze.from_text(SMALL).walls
    with pytest.raises(ValueError, match="start .* inside a wall"):
        Maze(walls, (0, 0), (3, 5))
    with pytest.raises(ValueError, match="goal .* outside"):
        Maze(walls, (1, 1), (9, 9))


def test_file_errors_name_the_file(tmp_path):
    p = tmp_path / "bad.txt"
    p.write_text("###\n#S#\n#.\n")
    with pytest.raises(MazeFormatError, match=r"bad\.txt, line 3"):
        Maze.from_file(p)
    with pytest.raises(MazeFormatError, match="cannot read layout"):
        Maze.from_file(tmp_path / "missing.txt")
    with pytest.raises(MazeFormatError, match="not a directory"):
        load_layouts(tmp_path / "nowhere")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(MazeFormatError, match="no \\*.txt layout files"):
        load_layouts(empty)
    (empty / "a.txt").write_text(SMALL)
    assert load_layouts(empty) == [Maze.from_text(SMALL)]


def test_as_maze_accepts_every_form(tmp_path):
    m = Maze.from_text(SMALL)
    p = tmp_path / "m.txt"
    p.write_text(SMALL)
    assert as_maze(m) is m
    assert as_maze(SMALL) == m and as_maze(str(p)) == m and as_maze(p) == m and as_maze(m.to_list()) == m
    with pytest.raises(MazeFormatError, match="not found"):
        as_maze(str(tmp_path / "nope.txt"))
    with pytest.raises(TypeError):
        as_maze(42)


def test_bfs_and_shortest_path():
    m = Maze.from_text(SMALL)
    path = m.shortest_path()
    assert path[0] == m.start and path[-1] == m.goal and len(path) == 7
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in zip(path, path[1:]))
    assert all(not m.walls[c] for c in path)
    sealed = Maze.from_text("#####\n#S#G#\n#####\n")
    assert sealed.shortest_path() is None and not sealed.connected


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("size", [16, 32, 50])
def test_generator_sizes_and_determinism(kind, size):
    a = generate(size, kind=kind, seed=5)
    b = generate(size, kind=kind, seed=5)
    assert a == b and a.shape == (size, size)
    assert a.walls[0].all() and a.walls[:, 0].all()  # closed border
    assert a.connected
    assert generate(size, kind=kind, seed=6) != a


def test_generator_kinds_differ_in_structure():
    # Braided mazes have loops: more free cells than a spanning tree needs.
    def cycles(m):
        free = ~m.walls
        edges = (free[1:, :] & free[:-1, :]).sum() + (free[:, 1:] & free[:, :-1]).sum()
        return edges - (free.sum() - 1)

    perfect = np.mean([cycles(generate(31, kind="perfect", seed=s)) for s in range(5)])
    braided = np.mean([cycles(generate(31, kind="braided", seed=s)) for s in range(5)])
    assert braided > perfect


def test_unsolvable_generator_seals_the_goal():
    m = generate(16, seed=3, unsolvable=True)
    r, c = m.goal
    assert m.walls[r - 1, c] and m.walls[r + 1, c] and m.walls[r, c - 1] and m.walls[r, c + 1]
    assert not m.connected


def test_generator_rejects_bad_arguments():
    with pytest.raises(ValueError, match="size"):
        generate(5)
    with pytest.raises(ValueError, match="kind"):
        generate(16, kind="spiral")


def test_rasterize_majority():
    walls = np.zeros((4, 4), bool)
    walls[:2, :2] = True
    assert np.array_equal(rasterize(walls, 2), [[True, False], [False, False]])
    up = rasterize(walls, 8)
    assert up.shape == (8, 8) and up[:4, :4].all() and not up[4:, :].any()
    g = generate(32, seed=1)
    assert np.array_equal(g.rasterize(32), g.walls)
    with pytest.raises(ValueError):
        rasterize(walls, 1)
