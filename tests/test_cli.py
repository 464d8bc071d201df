"""The command line as a user runs it: exit codes, JSON keys, one-line errors."""

import json
import subprocess
import sys

import pytest

from robomaze.cli import main
from robomaze.maze.generate import MIN_MOVES


def run_cli(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_solve_json_keys(capsys):
    code, out, _ = run_cli(capsys, "solve", "--size", "16", "--seed", "2", "--action-set", "all",
                           "--corner-tie", "deterministic", "--json")
    row = json.loads(out)
    assert code == 0
    for key in ("solvable", "solved", "refused", "moves", "optimal_moves", "agent", "seed", "layout_hash",
                "wall_time_s"):
        assert key in row
    # all 8 tilts and the deterministic corner rule: a deterministic optimum, realised exactly
    assert row["solved"] and row["moves"] == row["optimal_moves"] and not row["refused"]
    assert row["optimal_moves"] >= MIN_MOVES["hard"]  # the hard default


def test_solve_text_prints_path(capsys):
    code, out, _ = run_cli(capsys, "solve", "--size", "16", "--seed", "2")
    assert code == 0 and "solved in" in out and "S" in out and "G" in out


def test_solve_refuses_unsolvable(capsys):
    code, out, _ = run_cli(capsys, "solve", "--unsolvable", "--json")
    row = json.loads(out)
    assert code == 0 and row["refused"] and row["moves"] == 0 and not row["solvable"]


def test_solve_writes_figures(capsys, tmp_path):
    code, out, _ = run_cli(capsys, "solve", "--size", "16", "--json", "--figures", str(tmp_path))
    files = json.loads(out)["figures"]
    assert code == 0 and len(files) == 3
    for f in files:
        with open(f, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_solve_layout_file(capsys, tmp_path):
    p = tmp_path / "m.txt"
    p.write_text("#######\n#S..G.#\n#######\n")
    code, out, _ = run_cli(capsys, "solve", "--layout", str(p), "--json")
    assert code == 0 and json.loads(out)["moves"] == 1


@pytest.mark.parametrize("text, where", [
    ("####\n#S.#\n#..\n####\n", "line 3, column 4"),
    ("####\n#S?#\n#.G#\n####\n", "line 2, column 3"),
    ("####\n#..#\n#.G#\n####\n", "no start"),
])
def test_malformed_layout_is_one_line_error(tmp_path, text, where):
    p = tmp_path / "bad.txt"
    p.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "robomaze.cli", "solve", "--layout", str(p)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert "\n" not in err and "Traceback" not in err
    assert str(p) in err and where in err


def test_eval_json_keys(capsys):
    code, out, _ = run_cli(capsys, "eval", "--world", "grid", "--mazes", "4", "--unsolvable", "2", "--seed", "0",
                           "--size", "16", "--action-set", "all", "--corner-tie", "deterministic", "--json")
    row = json.loads(out)
    assert code == 0
    for key in ("n", "solvable_n", "solve_rate", "moves_over_optimal", "unsolvable_n", "refusal_rate",
                "wall_time_s", "difficulty", "refusal_rate_sealed", "refusal_rate_cut", "optimal_moves_mean",
                "false_refusals", "wall_time_per_maze_s"):
        assert key in row
    assert row["n"] == 6 and row["solve_rate"] == 1.0 and row["refusal_rate"] == 1.0
    assert row["refusal_rate_sealed"] == 1.0 and row["refusal_rate_cut"] == 1.0 and row["difficulty"] == "hard"
    assert row["moves_over_optimal"] == 1.0


def test_eval_scores_the_random_floor_on_the_same_mazes(capsys, tmp_path):
    rows = {}
    for agent in ("value-iteration", "random"):
        path = tmp_path / f"{agent}.jsonl"
        code, out, _ = run_cli(capsys, "eval", "--world", "grid", "--agent", agent, "--mazes", "12", "--seed", "3",
                               "--rows", str(path), "--json")
        assert code == 0 and json.loads(out)["agent"] == agent
        rows[agent] = [json.loads(line) for line in path.read_text().splitlines()]
    assert [r["layout_hash"] for r in rows["random"]] == [r["layout_hash"] for r in rows["value-iteration"]]
    solved = {a: sum(r["solved"] for r in rs) for a, rs in rows.items()}
    assert solved["value-iteration"] == 12 and solved["random"] <= 6  # hard mazes: the floor is low


def test_corner_tie_outside_the_grid_world_is_one_line_exit_2(capsys):
    code, _, err = run_cli(capsys, "solve", "--world", "physics", "--corner-tie", "deterministic")
    assert code == 2 and err.count("\n") == 1 and "--corner-tie deterministic applies to --world grid only" in err


def test_bad_difficulty_and_too_small_maze_are_one_line_exit_2(capsys):
    code, _, err = run_cli(capsys, "eval", "--difficulty", "brutal")
    assert code == 2 and err.count("\n") == 1 and "unknown difficulty 'brutal'" in err
    # 7x7 with the thesis's 5 actions cannot hold a hard maze: the error says what was found
    code, _, err = run_cli(capsys, "solve", "--size", "7", "--difficulty", "hard")
    assert code == 2 and err.count("\n") == 1 and "cannot hold difficulty 'hard'" in err and "most found" in err


def test_eval_layouts_dir(capsys, tmp_path):
    from robomaze.maze import generate

    for i in range(3):
        (tmp_path / f"m{i}.txt").write_text(generate(12, seed=i).to_text())
    code, out, _ = run_cli(capsys, "eval", "--layouts", str(tmp_path), "--json")
    assert code == 0 and json.loads(out)["n"] == 3


def test_run_row(capsys):
    code, out, _ = run_cli(capsys, "run", "--env", "robomaze/TiltMaze-v0", "--agent", "q-learning", "--seed", "1",
                           "--budget", "3000", "--json")
    row = json.loads(out)
    assert code == 0
    assert row["env"] == "robomaze/TiltMaze-v0" and row["agent"] == "q-learning" and row["seed"] == 1
    assert row["budget"] == 3000 and "solve_rate" in row["metrics"] and "versions" in row
    assert row["versions"]["gymnasium"]


def test_unknown_agent_and_env_are_clear_errors(capsys):
    code, _, err = run_cli(capsys, "run", "--env", "robomaze/TiltMaze-v0", "--agent", "alphazero")
    assert code == 2 and "unknown agent 'alphazero'" in err
    code, _, err = run_cli(capsys, "run", "--env", "robomaze/Nope-v0", "--agent", "random")
    assert code == 2 and "unknown env id" in err


def test_list(capsys):
    code, out, _ = run_cli(capsys, "list", "--json")
    table = json.loads(out)
    assert code == 0 and "value-iteration" in table["robomaze/TiltMaze-v0"]


def test_icub_world_refuses_a_non_thesis_action_set_in_one_line(capsys):
    code, _, err = run_cli(capsys, "eval", "--world", "icub", "--action-set", "pulse", "--mazes", "1")
    assert code == 2 and err.count("\n") == 1 and "the iCub world has the thesis's 5 actions" in err


def test_chunked_eval_resumes_and_matches_one_run(capsys, tmp_path):
    """A long eval split into runs (--rows, --resume): the kept mazes are not rerun, and the
    summary equals that of one run over all the mazes."""
    common = ("eval", "--world", "grid", "--size", "16", "--seed", "3", "--unsolvable", "2", "--json")
    code, out, _ = run_cli(capsys, *common, "--mazes", "4")
    assert code == 0
    whole = json.loads(out)
    rows = tmp_path / "rows.jsonl"
    code, out, _ = run_cli(capsys, *common, "--mazes", "2", "--unsolvable", "0", "--rows", str(rows),
                           "--max-minutes", "10")
    assert code == 0 and len(rows.read_text().splitlines()) == 2
    code, out, _ = run_cli(capsys, *common, "--mazes", "4", "--rows", str(rows), "--resume")
    assert code == 0
    resumed = json.loads(out)
    assert len(rows.read_text().splitlines()) == 6
    for key in ("n", "solved_n", "solve_rate", "moves_over_optimal", "refusal_rate", "refusal_rate_cut",
                "optimal_moves_mean"):
        assert resumed[key] == whole[key], key
    assert resumed["mazes_pending"] == 0
    code, _, err = run_cli(capsys, "eval", "--world", "grid", "--mazes", "1", "--resume")
    assert code == 2 and "--rows" in err
