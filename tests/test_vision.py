"""The vision pipeline on synthetic frames: every stage, every refusal.

Frames come from `robomaze.vision.synth` (the board drawn in the shared palette,
projected by a pinhole camera with noise and lighting changes), so the ground
truth is exact and each test takes milliseconds.
"""

import cv2
import numpy as np
import pytest

from robomaze.maze import generate
from robomaze.maze.draw import MARKER_RGB, WALL_RGB
from robomaze.vision import (BallNotFoundError, BoardNotFoundError, EmptyImageError, ImageFormatError,
                             MarkerGeometryError, MarkersNotFoundError, NotCalibratedError, SaturatedImageError,
                             VisionError, VisionPipeline)
from robomaze.vision.ball import hough_circles
from robomaze.vision.colour import GOAL, PATH, SIDE, START, WALL, check_frame, classify, red_mask, to_hsv
from robomaze.vision.geometry import BoardLayout, CameraModel
from robomaze.vision.markers import find_markers, order_corners, red_regions, red_regions_coarse
from robomaze.vision.synth import BoardSpec, CameraPose, Lighting, board_homography, random_scene, render

MAZE = generate(16, seed=5)


def _truth_cell(maze_rc, n, size=16):
    return int(maze_rc[0] * n / size), int(maze_rc[1] * n / size)


def _footprint_ok(cell, truth, n, size=16):
    return (int((cell[0] + 0.5) * size / n), int((cell[1] + 0.5) * size / n)) == tuple(truth)


@pytest.fixture(scope="module")
def scene():
    return random_scene(MAZE, np.random.default_rng(3), jitter_deg=6.0)


@pytest.fixture(scope="module")
def frames(scene):
    return scene.frames()


# --------------------------------------------------------------- frames in
@pytest.mark.parametrize("bad, match", [
    (np.zeros((480, 640, 3), np.float32), "dtype uint8"),
    (np.zeros((480, 640), np.uint8), r"shape \(H, W, 3\)"),
    (np.zeros((480, 640, 4), np.uint8), r"shape \(H, W, 3\)"),
    (np.zeros((10, 10, 3), np.uint8), "smaller than"),
    (np.zeros((0, 640, 3), np.uint8), "smaller than"),
    ([[1, 2, 3]], "numpy array"),
])
def test_bad_image_format_is_named(bad, match):
    with pytest.raises(ImageFormatError, match=match) as err:
        check_frame(bad)
    assert err.value.reason == "bad_image"


def test_empty_and_saturated_images_are_refused():
    for flat in (np.zeros((480, 640, 3), np.uint8), np.full((480, 640, 3), (230, 200, 40), np.uint8)):
        with pytest.raises(EmptyImageError, match="no contrast"):
            VisionPipeline().analyse_offline(flat)
    white = np.full((480, 640, 3), 255, np.uint8)
    white[::7, ::3] = 0  # some contrast, but mostly clipped
    with pytest.raises(SaturatedImageError, match="clipped to white") as err:
        VisionPipeline().analyse_offline(white)
    assert err.value.reason == "saturated_image"


# ------------------------------------------------------------------ colour
def test_classify_palette_and_wall_faces():
    # path, wall top, dark wall face, start, goal (values measured on the MuJoCo top camera)
    px = np.array([[[255, 254, 51], [52, 182, 78], [21, 72, 31], [52, 117, 255], [39, 39, 39]]], np.uint8)
    px = np.repeat(px, 20, axis=0)
    labels = classify(to_hsv(px))
    assert labels[0].tolist() == [PATH, WALL, SIDE, START, GOAL]


def test_red_mask_matches_two_range_threshold():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (120, 120, 3), dtype=np.uint8)
    hsv = to_hsv(img)
    two = cv2.inRange(hsv, (0, 120, 45), (9, 255, 255)) | cv2.inRange(hsv, (166, 120, 45), (179, 255, 255))
    one = red_mask(img)
    # the swapped conversion rounds hue differently on a handful of boundary pixels
    assert (one != two).mean() < 0.002 and (two > 0).sum() > 300


# ------------------------------------------------------------------ markers
def test_order_corners_labels_by_geometry():
    pts = np.array([[300.0, 310.0], [20.0, 30.0], [310.0, 25.0], [15.0, 300.0]])
    out = order_corners(pts[[2, 0, 3, 1]])
    assert out.tolist() == [[20.0, 30.0], [310.0, 25.0], [300.0, 310.0], [15.0, 300.0]]


@pytest.mark.parametrize("pts, match", [
    ([[0, 0], [100, 0], [0, 100], [30, 30]], "convex"),  # one point inside the others' triangle
    ([[0, 0], [50, 1], [100, 2], [150, 3]], "collinear"),
    ([[0, 0], [1, 1], [2, 2]], "exactly 4"),
])
def test_bad_corner_sets_are_refused(pts, match):
    with pytest.raises(MarkerGeometryError, match=match) as err:
        order_corners(np.array(pts, dtype=float))
    assert err.value.reason == "markers_not_convex"


def test_connected_components_shapes_and_blob_filter():
    mask = np.zeros((200, 300), np.uint8)
    cv2.circle(mask, (50, 50), 10, 255, -1)
    cv2.circle(mask, (250, 150), 6, 255, -1)
    cv2.rectangle(mask, (100, 90), (220, 100), 255, -1)  # a red strip, as an arm would be
    mask[5, 5] = 255  # speckle
    regions = red_regions(mask, min_area=10)
    assert len(regions) == 3
    disc = [r for r in regions if r.blob_like]
    assert len(disc) == 2
    assert abs(disc[0].centroid[0] - 50) < 0.3 and abs(disc[0].centroid[1] - 50) < 0.3
    assert abs(disc[0].area - np.pi * 10.5 ** 2) < 40
    # The same regions from an RGB frame via the half-resolution search, measured at full size.
    frame = np.full((200, 300, 3), (230, 200, 40), np.uint8)
    frame[mask > 0] = MARKER_RGB
    coarse = red_regions_coarse(frame, min_area=10)
    assert len(coarse) == 3
    for a, b in zip(regions, coarse):
        assert a.area == b.area and np.allclose(a.centroid, b.centroid, atol=1e-6)


def test_hough_circles_returns_n_by_3():
    img = np.zeros((48, 48), np.uint8)
    cv2.circle(img, (24, 20), 8, 255, -1)
    found = hough_circles(cv2.GaussianBlur(img, (5, 5), 1.0), min_radius=5, max_radius=12)
    assert found.ndim == 2 and found.shape[1] == 3 and len(found) >= 1
    assert np.hypot(found[0, 0] - 24, found[0, 1] - 20) < 2.0
    assert hough_circles(np.zeros((48, 48), np.uint8), min_radius=5, max_radius=12).shape == (0, 3)


# ---------------------------------------------------------------- pipeline
@pytest.mark.parametrize("n", [16, 32])
def test_offline_reads_the_exact_grid(frames, n):
    res = VisionPipeline(n).analyse_offline(frames[0])
    assert np.array_equal(res.grid, MAZE.rasterize(n))
    assert _footprint_ok(res.start, MAZE.start, n) and _footprint_ok(res.goal, MAZE.goal, n)
    assert res.maze.connected == MAZE.connected
    assert res.homography.shape == (3, 3) and res.corners.shape == (4, 2)
    assert 0.9 <= res.confidence <= 1.0


def test_grid_50_is_close_but_misaligned(frames):
    # 16 maze cells do not divide into 50 grid cells: cells straddling a wall
    # edge are near 50/50 and some flip; the grid-size study measures how many.
    res = VisionPipeline(50).analyse_offline(frames[0])
    acc = (res.grid == MAZE.rasterize(50)).mean()
    assert 0.97 <= acc


def test_online_reads_the_ball(scene, frames):
    pipe = VisionPipeline(32)
    off = pipe.analyse_offline(frames[0])
    now = pipe.analyse_online(frames[1])
    assert now.ball_cell == _truth_cell(scene.ball, 32)
    assert now.ball_confirmed
    assert np.hypot(now.ball_position[0] - scene.ball[0] * 2, now.ball_position[1] - scene.ball[1] * 2) < 0.15
    assert np.array_equal(now.grid, off.grid) and now.start == off.start
    assert pipe.ball_cell(frames[1]) == now.ball_cell


@pytest.mark.parametrize("seed", range(6))
def test_random_perspective_noise_and_lighting(seed):
    rng = np.random.default_rng(100 + seed)
    maze = generate(16, kind=("perfect", "rooms", "braided")[seed % 3], seed=seed)
    sc = random_scene(maze, rng, jitter_deg=10.0)
    off, on = sc.frames()
    pipe = VisionPipeline(32)
    res = pipe.analyse_offline(off)
    assert np.array_equal(res.grid, maze.rasterize(32))
    assert _footprint_ok(res.start, maze.start, 32) and _footprint_ok(res.goal, maze.goal, 32)
    assert pipe.analyse_online(on).ball_cell == _truth_cell(sc.ball, 32)


@pytest.mark.parametrize("gain", [0.55, 1.35])
def test_dim_and_bright_light(gain):
    pose = CameraPose(yaw_deg=4, pitch_deg=-3, roll_deg=2)
    frame = render(MAZE, pose, Lighting(gain=gain, gradient=(0.2, -0.2), noise_sigma=4),
                   rng=np.random.default_rng(1))
    assert np.array_equal(VisionPipeline(32).analyse_offline(frame).grid, MAZE.rasterize(32))


def test_camera_model_path_matches_flat_board():
    # The synthetic camera is a pinhole (f 800 px, centred), the board flat: the
    # PnP path must read the same grid and the ball to a small fraction of a cell.
    pose = CameraPose(yaw_deg=6, pitch_deg=-5, roll_deg=3, distance=2.1)
    spec = BoardSpec()
    ball = (7.42, 3.42)
    off = render(MAZE, pose, spec=spec)
    on = render(MAZE, pose, spec=spec, ball=ball)
    o = spec.marker_offset
    layout = BoardLayout(markers=((o, o), (1 - o, o), (1 - o, 1 - o), (o, 1 - o)),
                         maze_rect=(spec.maze_margin, spec.maze_margin, 1 - spec.maze_margin, 1 - spec.maze_margin))
    cam = CameraModel(800.0, 800.0, 320.0, 240.0)
    pipe = VisionPipeline(32, layout=layout, camera=cam)
    assert np.array_equal(pipe.analyse_offline(off).grid, MAZE.rasterize(32))
    now = pipe.analyse_online(on)
    assert np.hypot(now.ball_position[0] - 2 * ball[0], now.ball_position[1] - 2 * ball[1]) < 0.1
    assert pipe.offline.diagnostics["mode"] == "camera+layout"
    with pytest.raises(ValueError, match="BoardLayout"):
        VisionPipeline(32, camera=cam)


def test_red_arm_in_view_is_not_a_marker(frames):
    frame = frames[0].copy()
    cv2.line(frame, (230, 478), (430, 470), (162, 35, 29), 14)  # iCub shells render this dark red
    assert np.array_equal(VisionPipeline(32).analyse_offline(frame).grid, MAZE.rasterize(32))
    # An arm over a marker merges with it into one non-blob region: refused, not misread.
    cv2.line(frame, (0, 470), (200, 400), (162, 35, 29), 25)
    with pytest.raises(MarkersNotFoundError, match="found 3"):
        VisionPipeline(32).analyse_offline(frame)


# ---------------------------------------------------------------- refusals
@pytest.mark.parametrize("hidden", range(4))
def test_hidden_marker_is_reported_offline_and_online(scene, frames, hidden):
    off = render(MAZE, scene.pose, scene.light, hidden_marker=hidden, rng=np.random.default_rng(0))
    with pytest.raises(MarkersNotFoundError, match="found 3 of the 4") as err:
        VisionPipeline(32).analyse_offline(off)
    assert err.value.details["found"] == 3 and err.value.reason == "markers_missing"
    pipe = VisionPipeline(32)
    pipe.analyse_offline(frames[0])
    on = render(MAZE, scene.pose, scene.light, ball=scene.ball, hidden_marker=hidden, rng=np.random.default_rng(0))
    with pytest.raises(MarkersNotFoundError, match="hidden"):
        pipe.analyse_online(on)


def test_non_convex_markers_are_refused(scene):
    frame = render(MAZE, scene.pose, scene.light, hidden_marker=2, rng=np.random.default_rng(0))
    # A fourth red disc inside the triangle of the other three.
    h = board_homography(scene.pose)
    p = h @ np.array([0.3, 0.3, 1.0])
    cv2.circle(frame, (int(p[0] / p[2]), int(p[1] / p[2])), 11, MARKER_RGB, -1)
    with pytest.raises(MarkerGeometryError, match="convex"):
        VisionPipeline(32).analyse_offline(frame)


def test_no_ball_and_not_calibrated(frames):
    pipe = VisionPipeline(32)
    with pytest.raises(NotCalibratedError):
        pipe.analyse_online(frames[1])
    pipe.analyse_offline(frames[0])
    with pytest.raises(BallNotFoundError, match="no ball"):
        pipe.analyse_online(frames[0])


def test_maze_coloured_border_is_not_cropped_silently(scene):
    spec = BoardSpec(border_rgb=WALL_RGB)  # a green rim, like the MuJoCo board's
    frame = render(MAZE, scene.pose, scene.light, spec=spec, rng=np.random.default_rng(0))
    with pytest.raises(BoardNotFoundError, match="BoardLayout"):
        VisionPipeline(32).analyse_offline(frame)
    o = spec.marker_offset
    layout = BoardLayout(markers=((o, o), (1 - o, o), (1 - o, 1 - o), (o, 1 - o)), maze_rect=(0.1, 0.1, 0.9, 0.9))
    assert np.array_equal(VisionPipeline(32, layout=layout).analyse_offline(frame).grid, MAZE.rasterize(32))


def test_no_board_between_markers():
    frame = np.full((480, 640, 3), (200, 196, 188), np.uint8)
    for x, y in ((100, 60), (540, 60), (540, 420), (100, 420)):
        cv2.circle(frame, (x, y), 12, MARKER_RGB, -1)
    with pytest.raises(BoardNotFoundError, match="no maze"):
        VisionPipeline(32).analyse_offline(frame)


def test_errors_are_value_errors_with_reasons():
    reasons = set()
    for cls in (ImageFormatError, EmptyImageError, SaturatedImageError, MarkersNotFoundError, MarkerGeometryError,
                BoardNotFoundError, BallNotFoundError, NotCalibratedError):
        assert issubclass(cls, VisionError) and issubclass(cls, ValueError)
        reasons.add(cls.reason)
    assert len(reasons) == 8


def test_bad_pipeline_arguments():
    with pytest.raises(ValueError, match="grid_size"):
        VisionPipeline(2)
    with pytest.raises(ValueError, match="maze_rect"):
        BoardLayout(markers=((0, 0), (1, 0), (1, 1), (0, 1)), maze_rect=(0.5, 0.1, 0.4, 0.9))


def test_find_markers_reports_how_many(frames):
    mask = red_mask(frames[0])
    corners, regions = find_markers(mask)
    assert corners.shape == (4, 2) and len(regions) == 4
    mask2 = mask.copy()
    x, y, w, h = regions[0].bbox
    mask2[y:y + h, x:x + w] = 0
    with pytest.raises(MarkersNotFoundError) as err:
        find_markers(mask2)
    assert err.value.details["found"] == 3


def test_marker_cut_by_the_frame_edge_is_refused():
    # Shift the board so the top-left marker straddles the image border: its
    # centroid would no longer be its centre, and the grid would shift silently.
    pose = CameraPose(offset=(0.34, 0.14))
    frame = render(MAZE, pose)
    with pytest.raises(MarkersNotFoundError, match="cut by the image edge"):
        VisionPipeline(32).analyse_offline(frame)


def test_lit_wall_faces_are_told_from_tops_by_geometry():
    # One column of a wall-top view, camera towards +y (down): a wall top (rows
    # 0-31), its lit face band (32-59, looks like a top), a 4-pixel floor strip,
    # then the next wall's top (64-95). The face band hangs 28 px towards the camera.
    from robomaze.vision.rectify import mark_wall_faces

    labels = np.full((96, 8), PATH, np.uint8)
    labels[:60] = WALL
    labels[64:] = WALL
    shift = np.zeros((96, 8, 2))
    shift[..., 1] = 28.0
    out = mark_wall_faces(labels, shift)
    assert (out[:32] == WALL).all()  # the top: its segment stays on the wall and its face
    assert (out[32:60] == SIDE).all()  # the face: its segment crosses the floor strip
    assert (out[64:] == WALL).all() and (out[60:64] == PATH).all()
