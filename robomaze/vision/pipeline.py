"""The vision pipeline of the thesis (chapter 3): offline board reading, online ball reading.

Offline (no ball on the board): HSV, red threshold, connected regions, the four
largest are the corner markers, labelled by geometry; inverse homography to a
top-down view; border crop; path/wall thresholds; an n x n grid by cell
majority; start and goal from their pads.

Online (ball on the board): the five largest red regions are the four markers
and the ball (the one inside the other four's quadrilateral); the homography is
recomputed from this frame's markers (the board may have tilted), the ball is
mapped through it and confirmed by a Hough circle on the rectified patch.

Frames are RGB uint8 arrays (what MuJoCo renders); anything else, and any frame
the pipeline cannot justify a reading of, raises a `VisionError` subclass.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from robomaze.maze import Maze

from .ball import BallReading, find_ball, read_ball, redness
from .blocks import snap_to_blocks
from .colour import (DEFAULT_THRESHOLDS, FACE_BAND, ColourThresholds, apply_gains, check_frame, classify, red_mask,
                     refit_faces, to_hsv, white_balance_gains)
from .colour import GOAL as GOAL_CLASS
from .colour import START as START_CLASS
from .colour import PATH as PATH_CLASS
from .colour import WALL as WALL_CLASS
from .colour import RED as RED_CLASS
from .errors import (BallNotFoundError, BoardNotFoundError, BoardOutOfViewError, MarkersNotFoundError, GridInconsistentError,
                     GridUncertainError, MarkerGeometryError,
                     GridUnverifiableError, NotCalibratedError, PadHiddenError, PadNotFoundError, ViewTooObliqueError,
                     VisionError)
from .fusion import UNCERTAIN_MARGIN, GridEvidence, uncertain_cells
from .geometry import BoardLayout, CameraModel, camera_pose, metric_to_grid, plane_homography
from .markers import (find_markers, match_expected, min_region_area, red_regions, red_regions_coarse,
                      split_markers_and_ball)
from .rectify import (BOARD_PX, CORE_MARGIN, cell_fractions, extract_grid, mark_wall_faces, find_maze_box, find_pad, grid_homography, marker_square_homography,
                      px_per_cell, warp_grid)

GRID_SIZES = (16, 32, 50)
FLOOR_CLASSES = (PATH_CLASS, START_CLASS, GOAL_CLASS, RED_CLASS)  # what a visible floor shows
DEFAULT_GRID = 32
# Off the board's normal beyond this, the eye camera's grids were mostly wrong when not refused
# (measured: 16 of the 21 silent wrong grids of 195 eye scenes lay beyond 38 degrees; see vision.md).
MAX_VIEW_DEG = 38.0
# An ambiguous cell's vote (`colour.FACE_BAND`) counts at most this much either way: under
# `fusion.UNCERTAIN_MARGIN`, so one view alone cannot decide it.
AMBIGUOUS_MARGIN = 0.1
AMBIGUOUS_FLOOR = 0.1  # ... and only where less than this share of the cell's core shows floor
AMBIGUOUS_REACH = 0.8  # ... and a wall face could cover its core (face length, cells)
# A ball region smaller than this share of the ball's projected disc is refused (ball_missing):
# a speck of red-looking noise is not a ball, and a ball that much hidden is read after a tilt.
# Measured (session 4, cached eye views): right readings down to 0.165 of the disc; a 3-pixel
# region read 20 cells from the ball at 0.08 (scene 515's 45-degree re-read view).
MIN_BALL_SHARE = 0.15


@dataclass(frozen=True, eq=False)
class VisionResult:
    """What the pipeline read from a frame.

    Attributes:
        grid: (n, n) bool, True = wall, ``[row, col]``.
        start, goal: pad cells ``(row, col)`` in the grid.
        homography: 3x3, image pixels (x, y) -> grid units (col, row) of this frame.
        corners: (4, 2) marker centres in pixels: top-left, top-right, bottom-right, bottom-left.
        maze_box: the maze area (x0, y0, x1, y1) in the marker-square view (a board property).
        ball_cell, ball_position: the ball's cell and (row, col) in grid units (online only).
        ball_confirmed: a Hough circle agrees with the ball's red region.
        confidence: 0..1 (share of cells whose majority vote is clear, halved if the
            ball's Hough confirmation failed).
        diagnostics: timings and per-stage figures.
        evidence: the offline reading's per-cell vote margins and pads (`robomaze.vision.fusion`).
    """

    grid: np.ndarray
    start: tuple[int, int]
    goal: tuple[int, int]
    homography: np.ndarray
    corners: np.ndarray
    maze_box: tuple[float, float, float, float]
    grid_size: int
    ball_cell: tuple[int, int] | None = None
    ball_position: tuple[float, float] | None = None
    ball_confirmed: bool | None = None
    confidence: float = 1.0
    diagnostics: dict = field(default_factory=dict)
    evidence: GridEvidence | None = None

    @property
    def maze(self) -> Maze:
        """The extracted grid as a `Maze` (what the planners of robomaze.agents.maze take)."""
        try:
            return Maze(self.grid, self.start, self.goal, name=f"vision-{self.grid_size}")
        except ValueError as exc:
            raise BoardNotFoundError(f"the extracted grid is not a valid maze: {exc}") from exc


def _raise_if_off_frame(frame: np.ndarray, th: ColourThresholds, exc: MarkersNotFoundError) -> None:
    """Markers are missing: if the board's own colours (path, walls) run off the frame's
    edge, say the board is out of view (a `BoardOutOfViewError`) rather than hidden."""
    if isinstance(exc, BoardOutOfViewError):
        return
    ring = np.concatenate([frame[0], frame[-1], frame[:, 0], frame[:, -1]])[None]
    labels = classify(to_hsv(np.ascontiguousarray(ring)), th, bright_level=255.0)
    share = float(np.isin(labels, (PATH_CLASS, WALL_CLASS)).mean())
    if share > 0.02:
        raise BoardOutOfViewError(f"{exc}; the board's colours run off the frame's edge ({100 * share:.0f}% of it): "
                                  "the board is not wholly in view", **exc.details) from exc


class VisionPipeline:
    """Keeps the offline reading of a board; reads the ball on each online frame.

    ``layout`` (board geometry) and ``camera`` (intrinsics) are optional: see
    `robomaze.vision.geometry`. Without them the maze's border is found by colour
    and the board is treated as flat.

    ``refuse_uncertain``: refuse (`GridUncertainError`) a reading with any cell whose
    vote is unclear (margin < `fusion.UNCERTAIN_MARGIN`) instead of returning the
    majority (off by default: the thesis's grid study reads at 16 and 50 cells, where
    grid cells straddle maze cells by design; ``vision-eval`` turns it on).

    ``face_band``: a wall-coloured cell whose brightness lies between this frame's
    faces and tops (`colour.FACE_BAND`) is ambiguous, its vote capped at
    `AMBIGUOUS_MARGIN` (too close to call); None: the earlier midpoint rule.
    ``snap_blocks``: where the reading is made of k x k blocks (a 16-maze read at
    32: `blocks.infer_block`, from the reading alone), each block's cells take the
    block's mean vote, so one misread cell of a block is outvoted by its three
    neighbours and a split block is too close to call (False: cell by cell).
    ``min_ball_share``: the smallest ball region read, as a share of the ball's
    projected disc (`MIN_BALL_SHARE`; camera mode; None: 3 pixels, as before).
    ``ball_background``: a ball found by redness must stand out of the empty
    board's redness at its place (`_ball_background`; False: redness alone).

    >>> pipe = VisionPipeline(grid_size=32)
    >>> board = pipe.analyse_offline(empty_board_frame)   # doctest: +SKIP
    >>> now = pipe.analyse_online(frame_with_ball)        # doctest: +SKIP
    >>> now.ball_cell, now.maze                           # doctest: +SKIP
    """

    def __init__(self, grid_size: int = DEFAULT_GRID, *, thresholds: ColourThresholds = DEFAULT_THRESHOLDS,
                 layout: BoardLayout | None = None, camera: CameraModel | None = None, cell_px: int | None = None,
                 keep_images: bool = False, max_view_deg: float | None = MAX_VIEW_DEG, refuse_uncertain: bool = False,
                 face_band: tuple[float, float] | None = FACE_BAND, snap_blocks: bool = True,
                 min_ball_share: float | None = MIN_BALL_SHARE, ball_background: bool = True):
        if int(grid_size) != grid_size or grid_size < 4:
            raise ValueError(f"grid_size must be an integer >= 4, got {grid_size!r}")
        if camera is not None and layout is None:
            raise ValueError("a CameraModel needs a BoardLayout too (the markers' metric positions)")
        self.grid_size = int(grid_size)
        self.thresholds = thresholds
        self.layout, self.camera = layout, camera
        self.cell_px = px_per_cell(self.grid_size) if cell_px is None else int(cell_px)
        if self.cell_px < 2:
            raise ValueError(f"cell_px must be >= 2, got {cell_px}")
        if max_view_deg is not None and not 0.0 < max_view_deg <= 90.0:
            raise ValueError(f"max_view_deg must lie in (0, 90] degrees or be None, got {max_view_deg!r}")
        self.keep_images = keep_images
        self.max_view_deg = max_view_deg
        self.refuse_uncertain = bool(refuse_uncertain)
        if face_band is not None and not 0.0 <= face_band[0] <= face_band[1] <= 1.0:
            raise ValueError(f"face_band must be (lo, hi) with 0 <= lo <= hi <= 1, or None, got {face_band!r}")
        self.face_band = None if face_band is None else (float(face_band[0]), float(face_band[1]))
        self.snap_blocks = bool(snap_blocks)
        if min_ball_share is not None and not 0.0 <= min_ball_share < 1.0:
            raise ValueError(f"min_ball_share must lie in [0, 1) or be None, got {min_ball_share!r}")
        self.min_ball_share = min_ball_share
        self.ball_background = bool(ball_background)
        self._view: dict | None = None  # the last offline frame's geometry (for `adopt`)
        self.view_deg: float | None = None  # the last frame's camera angle off the board's normal (camera mode)
        self.offline: VisionResult | None = None
        self.images: dict[str, np.ndarray] = {}
        self._marker_area: np.ndarray | None = None
        self._marker_radius_px: np.ndarray | None = None
        self._marker_redness = 128.0
        self._floor_redness = 0.0
        self._gains = np.ones(3)
        self._camera_centre: np.ndarray | None = None
        self._offline_red: np.ndarray | None = None

    def _homographies(self, corners: np.ndarray, box) -> dict[str, np.ndarray]:
        """Image -> grid units for the wall tops ("grid"), the floor and the ball's centre."""
        n = self.grid_size
        if self.camera is not None:
            lay = self.layout
            rot, t = camera_pose(corners, lay, self.camera)
            to_grid = metric_to_grid(lay, n)
            self._camera_centre = -rot.T @ t  # board frame, metres (z into the board: above = negative)
            return {"grid": to_grid @ plane_homography(rot, t, self.camera, lay.wall_height),
                    "floor": to_grid @ plane_homography(rot, t, self.camera, 0.0),
                    "ball": to_grid @ plane_homography(rot, t, self.camera, lay.ball_radius)}
        h = grid_homography(marker_square_homography(corners, BOARD_PX), box, n)
        return {"grid": h, "floor": h, "ball": h}

    def _check_view(self) -> None:
        """Refuse a view further off the board's normal than ``max_view_deg`` (measured at
        the maze's centre from this frame's camera pose): the board is then read from too
        low a camera for its walls, and another tilt is needed (`ViewTooObliqueError`)."""
        x0, y0, x1, y1 = self.layout.maze_rect
        c = self._camera_centre
        dx, dy = float(c[0]) - 0.5 * (x0 + x1), float(c[1]) - 0.5 * (y0 + y1)
        self.view_deg = float(np.degrees(np.arctan2(np.hypot(dx, dy), -float(c[2]))))
        if self.max_view_deg is not None and self.view_deg > self.max_view_deg:
            raise ViewTooObliqueError(
                f"the camera looks {self.view_deg:.1f} degrees off the board's normal (limit {self.max_view_deg:g}): "
                "from this low a view walls hide whole corridors and pads; tilt the board towards the camera and "
                "re-read", view_deg=round(self.view_deg, 2), max_view_deg=self.max_view_deg,
                towards_camera=[round(dx, 4), round(dy, 4)])

    def _face_shift(self, n: int) -> np.ndarray:
        """Per pixel of the wall-top view, the (dx, dy) in pixels from a wall's top edge
        to where its face's foot appears, towards the camera: (C - q) * h / H for
        a camera at height H above the floor and walls of height h."""
        lay, k = self.layout, self.cell_px
        x0, y0, x1, y1 = lay.maze_rect
        side = n * k
        px = (np.arange(side) + 0.5) / side
        qx, qy = np.meshgrid(x0 + px * (x1 - x0), y0 + px * (y1 - y0))
        c = self._camera_centre
        height = -float(c[2])
        if height <= lay.wall_height:
            raise BoardNotFoundError("the camera is not above the wall tops: the board cannot be read from here")
        f = lay.wall_height / (height - lay.wall_height)
        return np.stack([(c[0] - qx) * f * side / (x1 - x0), (c[1] - qy) * f * side / (y1 - y0)], axis=-1)

    # ---------------------------------------------------------------- offline
    def analyse_offline(self, frame: np.ndarray) -> VisionResult:
        t0 = time.perf_counter()
        frame = check_frame(frame)
        n, th = self.grid_size, self.thresholds
        hsv = to_hsv(frame)
        mask = red_mask(frame, th)
        min_area = min_region_area(frame.shape)
        try:
            corners, regions = find_markers(mask, min_area=min_area)
        except MarkersNotFoundError as exc:
            _raise_if_off_frame(frame, th, exc)
            raise
        board = None
        if self.layout is not None:
            box = self.layout.maze_box(BOARD_PX)
        else:
            board = cv2.warpPerspective(frame, marker_square_homography(corners, BOARD_PX), (BOARD_PX, BOARD_PX),
                                        flags=cv2.INTER_LINEAR)
            # Balance the light first (measured on the view's centre, which is maze):
            # a warm light makes a grey border look like the yellow path.
            q = BOARD_PX // 4
            centre = np.ascontiguousarray(board[q:-q, q:-q])
            board = apply_gains(board, white_balance_gains(centre, classify(to_hsv(centre), th)))
            box = find_maze_box(board, th)
        hs = self._homographies(corners, box)
        if self.camera is not None:
            self._check_view()
        rect = warp_grid(frame, hs["grid"], n, self.cell_px)
        # White balance measured on the board's own path and wall tops, then
        # every colour test runs on the balanced views (see white_balance_gains).
        gains = white_balance_gains(rect, classify(to_hsv(rect), th))
        rect = apply_gains(rect, gains)
        rect_hsv = to_hsv(rect)
        labels = classify(rect_hsv, th)
        face_info, ambiguous, shift = {}, None, None
        if self.camera is not None and self.layout.wall_height > 0:
            shift = self._face_shift(n)
            labels = mark_wall_faces(labels, shift)
            labels, face_info = refit_faces(labels, rect_hsv[..., 2], n, band=self.face_band)
            ambiguous = face_info.pop("ambiguous", None)
            if ambiguous is not None:
                face_info["ambiguous_band_cells"] = int(ambiguous.sum())  # before the floor and reach tests
            # Where a wall's face hangs over more than a grid cell, a corridor behind it
            # can be hidden whole, and only a face's shading tells it from a wall top.
            # If this light shades faces like tops, such a reading cannot be checked.
            reach = float(np.hypot(shift[..., 0], shift[..., 1]).max()) / self.cell_px
            face_info["face_reach_cells"] = round(reach, 3)
            if reach > 1.0 and not face_info.get("face_refit"):
                ratio = face_info.get("face_value", float("nan")) / max(1.0, face_info.get("top_value", 1.0))
                raise GridUnverifiableError(
                    f"wall faces hang over up to {reach:.1f} grid cells from this camera, so a corridor behind a "
                    f"wall can be hidden whole, and under this light faces are as bright as wall tops (ratio "
                    f"{ratio:.2f}): the grid cannot be checked; re-read from another tilt or light",
                    face_reach_cells=reach, face_top_ratio=ratio)
        walls, diag, margin = extract_grid(labels, n, with_margin=True)
        if ambiguous is not None and ambiguous.any():
            # Only where the cell's own floor is out of sight does its vote rest on how
            # bright its wall colour is (where floor shows, the floor decides).
            ambiguous &= cell_fractions(labels, n, FLOOR_CLASSES, margin=CORE_MARGIN) < AMBIGUOUS_FLOOR
            # ... and only where a wall's face reaches far enough to cover the cell's core
            # were the cell free: elsewhere a free cell would show some floor, so one that
            # shows none is a wall whatever its brightness.
            k = self.cell_px
            reach = np.hypot(shift[..., 0], shift[..., 1])[: n * k, : n * k].reshape(n, k, n, k).mean(axis=(1, 3)) / k
            ambiguous &= reach >= AMBIGUOUS_REACH
            margin = np.where(ambiguous, np.clip(margin, -AMBIGUOUS_MARGIN, AMBIGUOUS_MARGIN), margin)
            diag["ambiguous_cells"] = int(ambiguous.sum())
        if self.snap_blocks:
            margin, diag["block"] = snap_to_blocks(margin)
        walls = margin >= 0
        diag.update(min_cell_margin=float(np.abs(margin).min()),
                    uncertain_cells=int((np.abs(margin) < UNCERTAIN_MARGIN).sum()))
        diag.update(white_balance=[round(float(g), 4) for g in gains], **face_info)
        if diag["classified_fraction"] < 0.6:
            raise BoardNotFoundError(f"only {100 * diag['classified_fraction']:.0f}% of the maze area has path or "
                                     "wall colour: not a maze board, or badly lit")
        if self.camera is not None:
            floor = apply_gains(warp_grid(frame, hs["floor"], n, self.cell_px), gains)
            floor_labels = classify(to_hsv(floor), th)
        else:
            floor, floor_labels = rect, labels
        if self.keep_images:  # kept before the pads are looked for: a refused frame can be inspected too
            self.images = {"frame": frame, "hsv": hsv, "red_mask": mask, "rectified": rect, "labels": labels,
                           "floor": floor, "floor_labels": floor_labels}
            if board is not None:
                self.images["board"] = board
        # This view's geometry and light, kept before the pads are looked for: a view
        # refused for a pad or an unclear cell still reads the ball once its grid is
        # decided by other views too (`adopt`).
        self._view = {"homography": hs["grid"], "corners": corners, "maze_box": box, "diagnostics": diag,
                      "floor": hs["floor"]}
        self.offline = None  # an earlier frame's reading no longer matches this view's state
        self._marker_area = np.array([r.area for r in regions], dtype=float)  # per corner, TL TR BR BL
        self._marker_radius_px = np.sqrt(self._marker_area / np.pi)
        self._gains = gains
        # The paint's redness under this light, measured on the markers (the ball's threshold online).
        red = redness(frame, gains)
        self._offline_red = red  # the empty board's redness: what a ball region must stand out of online
        self._marker_redness = float(np.median(red[mask > 0])) if (mask > 0).any() else 128.0
        # The yellow path is somewhat red too (more so under a warm light): a ball region's
        # core must stand out of the path's redness (`find_ball`).
        path = floor_labels == PATH_CLASS
        self._floor_redness = float(np.percentile(redness(floor)[path], 99.9)) if path.any() else 0.0
        pads, areas, shares, failure = {}, {}, {}, None
        for name, cls in (("start", START_CLASS), ("goal", GOAL_CLASS)):
            try:
                pads[name], areas[name], shares[name] = find_pad(floor_labels, walls, cls, name, with_fraction=True)
            except (PadNotFoundError, GridInconsistentError) as exc:
                pads[name] = shares[name] = None
                failure = failure or exc
        evidence = GridEvidence(margin=margin, start=pads["start"], goal=pads["goal"], view_deg=self.view_deg,
                                start_share=shares["start"], goal_share=shares["goal"])
        if failure is not None:
            exc = failure
            if isinstance(exc, PadNotFoundError) and self.camera is not None:
                # Say why: on an oblique camera a pad behind a wall is out of sight.
                hidden = int((~walls & (cell_fractions(floor_labels, n, FLOOR_CLASSES) < 0.1)).sum())
                exc = PadHiddenError(f"{exc}; this camera sees no floor in {hidden} free cells, so the pad is "
                                     "probably hidden behind a wall: re-read from another tilt",
                                     pad=exc.details.get("pad"), hidden_free_cells=hidden)
            exc.evidence = evidence
            if exc is failure:
                raise exc
            raise exc from failure
        start, goal = pads["start"], pads["goal"]
        if start == goal:
            raise BoardNotFoundError(f"start and goal pads read as the same cell {start}")
        unsure = uncertain_cells(margin)
        if self.refuse_uncertain and unsure:
            # A vote this close is a guess: refuse, and let another view decide (`fusion.fuse`).
            exc = GridUncertainError(f"{len(unsure)} cell(s) too close to call from this view (first {unsure[0]}, "
                                     f"margin {float(margin[unsure[0]]):+.2f}): re-read from another tilt",
                                     cells=unsure[:20], view_deg=self.view_deg)
            exc.evidence = evidence
            raise exc
        ms = 1e3 * (time.perf_counter() - t0)
        diag.update(offline_ms=ms, view_deg=self.view_deg, marker_areas=[r.area for r in regions],
                    start_pad_cells=areas["start"], goal_pad_cells=areas["goal"],
                    n_red_regions=len(red_regions(mask, min_area=min_area)),
                    mode="camera+layout" if self.camera is not None else
                    ("layout" if self.layout is not None else "colour-crop"))
        result = VisionResult(grid=walls, start=start, goal=goal, homography=hs["grid"], corners=corners,
                              maze_box=box, grid_size=n,
                              confidence=1.0 - diag["uncertain_cells"] / float(n * n), diagnostics=diag,
                              evidence=evidence)
        self.offline = result
        return result

    def adopt(self, evidence: GridEvidence) -> VisionResult:
        """Take a grid and pads decided over several views (`robomaze.vision.fusion.fuse`)
        as this pipeline's offline reading, in the geometry and light of the last frame
        given to `analyse_offline` (which may have refused for a pad or an unclear cell);
        the ball is then read online in that view."""
        if self._view is None:
            raise NotCalibratedError("adopt needs a frame of the board first (analyse_offline on this view)")
        if evidence.margin.shape != (self.grid_size, self.grid_size):
            raise ValueError(f"evidence of a {evidence.margin.shape} grid for a {self.grid_size}-cell pipeline")
        if evidence.start is None or evidence.goal is None:
            raise ValueError("adopt needs evidence with both pads (fuse checks this)")
        walls = evidence.walls
        diag = dict(self._view["diagnostics"], fused=True,
                    uncertain_cells=int((np.abs(evidence.margin) < 0.25).sum()))
        self.offline = VisionResult(grid=walls, start=evidence.start, goal=evidence.goal,
                                    homography=self._view["homography"], corners=self._view["corners"],
                                    maze_box=self._view["maze_box"], grid_size=self.grid_size,
                                    confidence=1.0 - diag["uncertain_cells"] / float(walls.size),
                                    diagnostics=diag, evidence=evidence)
        return self.offline

    # ----------------------------------------------------------------- online
    def _markers_and_ball(self, frame, regions, *, window=None, expected=None):
        """Corners and the ball's region of an online frame.

        The thesis's rule first: of five red blobs the ball is the one inside the
        other four. When the ball shows no blob of its own (half hidden behind a
        wall, blurred, compressed) or something red lies outside the board, the
        four markers are matched to the expected corners and the ball is looked
        for by redness inside them (`ball.find_ball`)."""
        off = self.offline
        expected = off.corners if expected is None else expected
        corners = ball_region = None
        try:
            corners, ball_region = split_markers_and_ball(regions, shape=frame.shape, marker_area=self._marker_area,
                                                          expected_corners=expected)
        except BallNotFoundError as exc:
            corners = np.asarray(exc.details["corners"])
        except MarkerGeometryError:
            corners = match_expected(regions, expected, marker_area=self._marker_area)
            if corners is None:
                raise
        floor = self._min_ball_area()
        if ball_region is not None and ball_region.area < floor:
            ball_region = None  # a speck: look again by redness, with the same floor
        if window is not None and ball_region is not None:
            x0, y0, x1, y1 = window
            bx, by = ball_region.centroid
            if not (x0 <= bx < x1 and y0 <= by < y1):
                ball_region = None  # a red blob, but not where the tracker expects the ball
        if ball_region is None:
            ball_region = find_ball(frame, corners, marker_redness=self._marker_redness, gains=self._gains,
                                    background=self._ball_background(frame.shape, corners),
                                    floor_redness=self._floor_redness,
                                    marker_radius_px=self._marker_radius_px, window=window, min_area=floor)
        if ball_region is None:
            raise BallNotFoundError("the 4 corner markers are visible but no ball is: no region inside them is as "
                                    f"red as half the markers and at least {floor} px (a share {self.min_ball_share} "
                                    "of the ball's disc)" + (" (in the tracker's window)" if window else ""),
                                    found=4, corners=corners, min_area_px=floor)
        return corners, ball_region

    def _ball_background(self, shape, corners) -> np.ndarray | None:
        """The empty board's redness (the offline frame's) where it lies in this frame: warped
        from the offline view to this one through the floor plane's homographies (the board
        may have moved). `find_ball` then asks a region to be redder than the board was there:
        under a warm light the orange path is nearly as red as a small hidden ball's sliver
        (session 4, scene 249: an 8-pixel patch of path read as the ball 13 cells from it;
        the sliver stood 71 above the empty board's redness, the patch 10)."""
        if not self.ball_background or self._offline_red is None or self._view is None or self.offline is None:
            return None
        now = self._homographies(corners, self.offline.maze_box)["floor"]
        warp = np.linalg.inv(now) @ self._view["floor"]
        h, w = shape[:2]
        return cv2.warpPerspective(self._offline_red, warp, (w, h), flags=cv2.INTER_LINEAR,
                                   borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def _min_ball_area(self) -> int:
        """The smallest ball region accepted, in pixels: `MIN_BALL_SHARE` of the ball's disc as
        this camera sees it from its distance (camera mode); 3 px otherwise."""
        if (self.min_ball_share is None or self.camera is None or self._camera_centre is None
                or not self.layout.ball_radius):
            return 3
        x0, y0, x1, y1 = self.layout.maze_rect
        dist = float(np.linalg.norm(self._camera_centre - [0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0]))  # metres
        r_px = 0.5 * (self.camera.fx + self.camera.fy) * self.layout.ball_radius / max(dist, 1e-6)
        return max(3, int(np.ceil(self.min_ball_share * np.pi * r_px * r_px)))

    def analyse_online(self, frame: np.ndarray, *, window: tuple[int, int, int, int] | None = None,
                       expected_corners: np.ndarray | None = None) -> VisionResult:
        """The ball (and the board's pose) in a frame of the board with the ball.

        ``window`` (x0, y0, x1, y1 pixels) limits the ball search to where a
        tracker predicts it; ``expected_corners`` are where the markers should
        be (default: the offline frame's; a tracker passes the last frame's, as
        the board moves). Raises a `VisionError` naming what failed."""
        if self.offline is None:
            raise NotCalibratedError("run analyse_offline on a frame of the empty board first")
        t0 = time.perf_counter()
        frame = check_frame(frame)
        off, n = self.offline, self.grid_size
        regions = red_regions_coarse(frame, self.thresholds, min_area=min_region_area(frame.shape))
        try:
            corners, ball_region = self._markers_and_ball(frame, regions, window=window, expected=expected_corners)
        except MarkersNotFoundError as exc:
            _raise_if_off_frame(frame, self.thresholds, exc)
            raise
        hs = self._homographies(corners, off.maze_box)
        known_r = foot = cam_h = wall_h = None
        if self.layout is not None and self.layout.ball_radius > 0:
            x0, y0, x1, y1 = self.layout.maze_rect
            g = n / (x1 - x0)
            known_r = self.layout.ball_radius * g
            if self.camera is not None:
                c = self._camera_centre
                foot = ((c[1] - y0) * n / (y1 - y0), (c[0] - x0) * g)
                cam_h = (-float(c[2]) - self.layout.ball_radius) * g
                wall_h = (self.layout.wall_height - self.layout.ball_radius) * g  # above the ball's plane
        ball: BallReading = read_ball(frame, ball_region, hs["ball"], n, radius_cells=known_r, camera_foot=foot,
                                      camera_height_cells=cam_h, walls=off.grid, wall_height_cells=wall_h,
                                      gains=self._gains)
        if off.grid[ball.cell]:
            raise GridInconsistentError(f"the ball's centre reads in wall cell {ball.cell}: the ball or the grid is "
                                        "misread", what="ball", cell=ball.cell, position=ball.position)
        ms = 1e3 * (time.perf_counter() - t0)
        drift = float(np.abs(corners - off.corners).max())
        diag = dict(off.diagnostics, online_ms=ms, marker_drift_px=drift, ball_radius_cells=ball.radius_cells,
                    hough_offset_cells=ball.hough_offset_cells, hough_position=ball.hough_position,
                    ball_on_wall=bool(off.grid[ball.cell]))
        conf = off.confidence * (1.0 if ball.hough_confirmed else 0.5)
        return replace(off, homography=hs["grid"], corners=corners, ball_cell=ball.cell,
                       ball_position=ball.position, ball_confirmed=ball.hough_confirmed, confidence=conf,
                       diagnostics=diag)

    def ball_cell(self, frame: np.ndarray) -> tuple[int, int]:
        return self.analyse_online(frame).ball_cell  # type: ignore[return-value]


def read_board(frame: np.ndarray, grid_size: int = DEFAULT_GRID) -> Maze:
    """One frame of the empty board -> the `Maze` the planners use."""
    return VisionPipeline(grid_size).analyse_offline(frame).maze


__all__ = ["DEFAULT_GRID", "GRID_SIZES", "VisionError", "VisionPipeline", "VisionResult", "read_board"]
