"""Issue 14: several views of one board fused cell by cell (`robomaze.vision.fusion`)."""

import numpy as np
import pytest

from robomaze.vision import GridInconsistentError, GridUncertainError, PadHiddenError
from robomaze.vision.fusion import UNCERTAIN_MARGIN, GridEvidence, fuse


def _view(margin, start=(1, 1), goal=(3, 3), **kw):
    return GridEvidence(margin=np.asarray(margin, dtype=np.float32), start=start, goal=goal, **kw)


def _board(value=-0.8):
    m = np.full((5, 5), value, dtype=np.float32)
    m[0, :] = m[-1, :] = m[:, 0] = m[:, -1] = 0.9  # walls round a free 3x3 room
    return m


def test_one_clear_view_is_returned_as_it_is_and_an_unclear_one_is_refused():
    out = fuse([_view(_board())])
    assert out.walls.sum() == 16 and out.start == (1, 1) and out.goal == (3, 3)
    m = _board()
    m[2, 2] = 0.1  # a wall by a hair: a guess
    with pytest.raises(GridUncertainError) as info:
        fuse([_view(m)])
    assert info.value.reason == "grid_uncertain" and info.value.details["cells"] == [(2, 2)]


def test_a_second_view_decides_a_cell_the_first_could_not():
    unclear = _board()
    unclear[2, 2] = 0.1
    out = fuse([_view(unclear), _view(_board())])
    assert not out.walls[2, 2] and abs(out.margin[2, 2]) >= UNCERTAIN_MARGIN


def test_two_views_that_disagree_confidently_refuse_rather_than_pick_one():
    hidden = _board()
    hidden[2, 2] = 0.9  # a corridor hidden whole behind a wall reads as a confident wall
    with pytest.raises(GridUncertainError):
        fuse([_view(hidden), _view(_board())])


def test_pads_come_from_the_views_that_saw_them():
    out = fuse([_view(_board(), start=None), _view(_board(), goal=None)])
    assert out.start == (1, 1) and out.goal == (3, 3)
    with pytest.raises(PadHiddenError) as info:
        fuse([_view(_board(), start=None), _view(_board(), start=None)])
    assert info.value.details["pad"] == "start"


def test_a_pad_seen_in_neighbouring_cells_is_fused_by_its_shares_and_far_apart_is_inconsistent():
    # A 16-maze's pad spans 2 x 2 grid cells: two views see different parts of it.
    a, b = np.zeros((5, 5), np.float32), np.zeros((5, 5), np.float32)
    a[1, 1], a[1, 2] = 0.5, 0.4
    b[1, 2], b[2, 2] = 0.6, 0.2
    out = fuse([_view(_board(), start=(1, 1), start_share=a), _view(_board(), start=(1, 2), start_share=b)])
    assert out.start == (1, 2)
    c = np.zeros((5, 5), np.float32)
    c[3, 1] = 0.9
    with pytest.raises(GridInconsistentError):
        fuse([_view(_board(), start=(1, 2), start_share=a), _view(_board(), start=(3, 1), start_share=c, goal=(1, 3))])


def test_fuse_checks_its_input():
    with pytest.raises(ValueError, match="at least one"):
        fuse([])
    with pytest.raises(ValueError, match="grid sizes"):
        fuse([_view(_board()), _view(np.zeros((4, 4)))])


def test_a_pipeline_adopts_a_fused_reading_and_reads_the_ball_in_its_view():
    from robomaze.maze import generate
    from robomaze.vision import NotCalibratedError, VisionPipeline
    from robomaze.vision.synth import random_scene

    maze = generate(16, seed=5)
    scene = random_scene(maze, np.random.default_rng(3), jitter_deg=6.0)
    off, on = scene.frames()
    pipe = VisionPipeline(32)
    with pytest.raises(NotCalibratedError):
        pipe.adopt(_view(np.full((32, 32), -0.9)))
    res = pipe.analyse_offline(off)
    assert res.evidence is not None and (res.evidence.walls == res.grid).all()
    again = pipe.adopt(fuse([res.evidence, res.evidence]))
    assert (again.grid == res.grid).all() and again.start == res.start and again.diagnostics["fused"]
    assert pipe.analyse_online(on).ball_cell == pipe.analyse_online(on).ball_cell
    with pytest.raises(ValueError, match="grid"):
        pipe.adopt(fuse([_view(_board())]))


def _stub_reread(monkeypatch, read, online):
    """`vision_score.score_scene`'s re-read loop with the pipeline stubbed: ``read(scene)`` ->
    (first-view failure, evidence); ``online(row, scene)`` -> the scored row. Returns the module,
    a scene factory (``scene(tilt)``) and the list of evidence the pipeline adopted."""
    import robomaze.bench.vision_score as vs
    from robomaze.vision.scene import RenderedScene

    adopted = []

    class Pipe:
        def adopt(self, ev):
            adopted.append(ev)

    def read_offline(scene, n, **kw):
        failure, ev = read(scene)
        return {"maze": "m", "size": 5, "failure": failure, "view_deg": 30.0, "_evidence": ev}, Pipe()

    monkeypatch.setattr(vs, "_read_offline", read_offline)
    monkeypatch.setattr(vs, "_score_online", lambda row, pipe, scene, n, *, repeats: online(row, scene))
    frames = np.zeros((4, 4, 3), np.uint8)

    def scene(tilt=None):
        return RenderedScene(maze=None, offline=frames, online=frames, ball_grid=(1.0, 1.0), hidden_marker=None,
                             layout=None, camera=None, conditions={"tilt": tilt},
                             reread=lambda tilt_deg, turn_deg=0.0: scene((tilt_deg, turn_deg)))

    return vs, scene, adopted


def test_the_reread_loop_fuses_every_view_with_evidence_and_skips_views_out_of_frame(monkeypatch):
    # The eval's re-read (vision_score.score_scene) with the pipeline stubbed: the first view
    # is unclear at one cell, the 10-degree view loses a marker, the turned one is clear.
    unclear = _board()
    unclear[2, 2] = 0.1
    views = {None: ("grid_uncertain", _view(unclear)), (10.0, 0.0): ("board_out_of_view", None),
             (10.0, 45.0): (None, _view(_board()))}
    vs, scene, adopted = _stub_reread(
        monkeypatch, lambda sc: views[sc.conditions.get("tilt")],
        lambda row, sc: dict(row, exact_grid=True, scored_tilt=sc.conditions["tilt"]))
    row = vs.score_scene(scene(), 5, reread="tilt")
    assert row["failure"] is None and row["first_failure"] == "grid_uncertain" and row["fused"]
    assert row["views"] == 3 and row["views_with_evidence"] == 2 and row["scored_tilt"] == (10.0, 45.0)
    assert len(adopted) == 1 and not adopted[0].walls[2, 2] and "_evidence" not in row
    one = vs.score_scene(scene(), 5, reread="none")
    assert one["failure"] == "grid_uncertain" and one["views"] == 1 and "_evidence" not in one


def test_a_hidden_ball_asks_for_the_next_tilt_and_the_grid_is_fused_over_both_views(monkeypatch):
    def online(row, sc):  # the ball shows only once the board is tilted
        if sc.conditions["tilt"] is None:
            return dict(row, failure="ball_missing")
        return dict(row, exact_grid=True, scored_tilt=sc.conditions["tilt"])

    vs, scene, adopted = _stub_reread(monkeypatch, lambda sc: (None, _view(_board())), online)
    row = vs.score_scene(scene(), 5, reread="tilt")
    assert row["failure"] is None and row["first_failure"] == "ball_missing" and row["views"] == 2
    assert row["scored_tilt"] == (10.0, 0.0) and row["fused"] and len(adopted) == 1
    off = vs.score_scene(scene(), 5, reread="tilt", reread_ball=False)  # the refusal stands, counted
    assert off["failure"] == "ball_missing" and off["views"] == 1 and not off["reread"]
