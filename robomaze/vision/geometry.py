"""What the pipeline may be told about the board and the camera (plain numbers, no MuJoCo).

Without either, the pipeline finds the maze's border by colour between the
markers and treats the board as flat (the synthetic board, or any photo). With a
`BoardLayout` the crop comes from the board's measured geometry; with a
`CameraModel` too, the markers give the camera's pose (``cv2.solvePnP``) and the
pipeline rectifies each height separately: the wall tops (where the grid is
read), the floor (pads) and the ball's centre. On the MuJoCo board the markers
sit on the rim, 13.7 mm above the floor; ignoring that shifts the ball by up to
0.15 cells at the maze's edge under the top camera.

Board frame here: metres, x to the right of the board as the camera sees it
(east), y down the board (south), z *into* the board (so a height h above the
floor is z = -h); a right-handed frame, as PnP expects.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .errors import MarkerGeometryError


@dataclass(frozen=True)
class BoardLayout:
    """Marker centres (top-left, top-right, bottom-right, bottom-left), the maze area
    ``(x0, y0, x1, y1)`` and heights above the floor, in metres."""

    markers: tuple[tuple[float, float], ...]
    maze_rect: tuple[float, float, float, float]
    marker_height: float = 0.0
    wall_height: float = 0.0
    ball_radius: float = 0.0

    def __post_init__(self):
        m = np.asarray(self.markers, dtype=float)
        if m.shape != (4, 2):
            raise ValueError(f"markers must be 4 (x, y) pairs, got shape {m.shape}")
        x0, y0, x1, y1 = self.maze_rect
        if not (x1 > x0 and y1 > y0):
            raise ValueError(f"maze_rect must be (x0, y0, x1, y1) with x1 > x0, y1 > y0, got {self.maze_rect}")
        for name in ("marker_height", "wall_height", "ball_radius"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")

    @classmethod
    def from_board_geometry(cls, geo) -> "BoardLayout":
        """From `robomaze.maze.board.BoardGeometry` (read by attribute; its frame has y north, z up)."""
        mk = np.asarray(geo.marker_positions(), dtype=float)  # NW, NE, SE, SW = TL, TR, BR, BL
        gc = np.asarray(geo.grid_corners(), dtype=float)
        heights = mk[:, 2]
        if np.ptp(heights) > 1e-9:
            raise ValueError("the markers are not at one height: a plane homography cannot use them")
        xs, ys = gc[:, 0], -gc[:, 1]
        return cls(markers=tuple((float(x), float(-y)) for x, y in mk[:, :2]),
                   maze_rect=(float(xs.min()), float(ys.min()), float(xs.max()), float(ys.max())),
                   marker_height=float(heights[0]), wall_height=float(geo.wall_height),
                   ball_radius=float(geo.ball_radius))

    def maze_box(self, side: int) -> tuple[float, float, float, float]:
        """The maze area in the ``side``-pixel marker-square view (flat-board approximation)."""
        dst = np.array([[0, 0], [side, 0], [side, side], [0, side]], dtype=np.float32)
        h = cv2.getPerspectiveTransform(np.asarray(self.markers, np.float32), dst)
        x0, y0, x1, y1 = self.maze_rect
        pts = cv2.perspectiveTransform(np.array([[[x0, y0]], [[x1, y1]]], dtype=np.float64), h).reshape(2, 2)
        return float(pts[0, 0]), float(pts[0, 1]), float(pts[1, 0]), float(pts[1, 1])


@dataclass(frozen=True)
class CameraModel:
    """Pinhole intrinsics in pixels (no distortion: MuJoCo's cameras have none)."""

    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fovy(cls, fovy_deg: float, width: int, height: int) -> "CameraModel":
        """MuJoCo's convention: ``fovy`` is the vertical field of view, square pixels."""
        if not 0 < fovy_deg < 180:
            raise ValueError(f"fovy must lie in (0, 180) degrees, got {fovy_deg}")
        f = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
        return cls(f, f, width / 2.0, height / 2.0)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1]], dtype=float)


def camera_pose(corners: np.ndarray, layout: BoardLayout, camera: CameraModel) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (3x3) and translation (3,) board -> camera from the four marker centres."""
    obj = np.column_stack([np.asarray(layout.markers, dtype=float), np.full(4, -layout.marker_height)])
    ok, rvec, tvec = cv2.solvePnP(obj, np.asarray(corners, dtype=float).reshape(4, 1, 2), camera.matrix, None,
                                  flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise MarkerGeometryError("the four markers admit no camera pose (solvePnP failed)")
    rot, _ = cv2.Rodrigues(rvec)
    t = np.asarray(tvec, dtype=float).reshape(3)
    if t[2] <= 0:
        raise MarkerGeometryError("the camera pose puts the board behind the camera")
    return rot, t


def plane_homography(rot: np.ndarray, t: np.ndarray, camera: CameraModel, height: float) -> np.ndarray:
    """Image pixels -> board (x, y) metres on the plane ``height`` above the floor."""
    board_to_img = camera.matrix @ np.column_stack([rot[:, 0], rot[:, 1], t - height * rot[:, 2]])
    return np.linalg.inv(board_to_img)


def metric_to_grid(layout: BoardLayout, n: int) -> np.ndarray:
    """Board metres -> grid units (col, row) of the n x n maze."""
    x0, y0, x1, y1 = layout.maze_rect
    return np.array([[n / (x1 - x0), 0, -x0 * n / (x1 - x0)], [0, n / (y1 - y0), -y0 * n / (y1 - y0)], [0, 0, 1]])
