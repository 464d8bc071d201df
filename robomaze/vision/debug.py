"""Debug figures of the pipeline as PNG files, one panel each (OpenCV drawing only).

The thesis's figures 11-16 from our own frames: detected corners, rectified
board, HSV image, path threshold with the grid, the extracted grid, start/goal
labels. (Figures 17-19, value function and policies, are drawn by
`robomaze.maze.figures` from the extracted grid.)
"""

from __future__ import annotations

import os

import cv2
import numpy as np

from .colour import PATH, START, GOAL, RED
from .markers import CORNER_NAMES

_FONT = cv2.FONT_HERSHEY_SIMPLEX


def _save(path: str, rgb: np.ndarray) -> str:
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    if not cv2.imwrite(path, cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {path}")
    return path


def corners_panel(frame: np.ndarray, corners: np.ndarray, ball_xy=None) -> np.ndarray:
    img = frame.copy()
    pts = np.round(corners).astype(np.int32)
    cv2.polylines(img, [pts.reshape(-1, 1, 2)], True, (255, 255, 255), 1, cv2.LINE_AA)
    for (x, y), name in zip(pts, CORNER_NAMES):
        cv2.drawMarker(img, (int(x), int(y)), (0, 255, 255), cv2.MARKER_CROSS, 14, 2)
        cv2.putText(img, name, (int(x) + 6, int(y) - 6), _FONT, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
    if ball_xy is not None:
        cv2.circle(img, (int(round(ball_xy[0])), int(round(ball_xy[1]))), 9, (0, 255, 255), 1, cv2.LINE_AA)
    return img


def hsv_panel(hsv: np.ndarray) -> np.ndarray:
    """The HSV array shown as if it were RGB (H scaled to 0..255), as the thesis shows it."""
    out = hsv.copy()
    out[..., 0] = (hsv[..., 0].astype(np.uint16) * 255 // 179).astype(np.uint8)
    return out


def threshold_panel(labels: np.ndarray, n: int) -> np.ndarray:
    """Path threshold (white: path and pads, black: walls and unclassified) with the n x n grid."""
    open_ = np.isin(labels, (PATH, START, GOAL, RED))
    img = np.where(open_[..., None], 255, 0).astype(np.uint8).repeat(3, axis=2)
    k = labels.shape[0] // n
    for i in range(n + 1):
        p = min(i * k, labels.shape[0] - 1)
        img[p, :] = (200, 60, 60)
        img[:, p] = (200, 60, 60)
    return img


def grid_panel(grid: np.ndarray, start, goal, ball_cell=None, px: int = 12) -> np.ndarray:
    img = np.where(grid[..., None], np.array([40, 140, 60], np.uint8), np.array([230, 200, 40], np.uint8))
    img[start] = (40, 90, 220)
    img[goal] = (30, 30, 30)
    if ball_cell is not None:
        img[ball_cell] = (210, 30, 30)
    return np.repeat(np.repeat(img, px, axis=0), px, axis=1)


def start_goal_panel(rect: np.ndarray, n: int, start, goal, ball=None) -> np.ndarray:
    img = rect.copy()
    k = img.shape[0] // n
    for (r, c), label, colour in ((start, "S", (255, 255, 255)), (goal, "G", (255, 0, 255))):
        cv2.rectangle(img, (c * k, r * k), ((c + 1) * k - 1, (r + 1) * k - 1), colour, 2)
        cv2.putText(img, label, (c * k + 1, r * k - 3 if r > 0 else (r + 2) * k), _FONT, 0.5, colour, 1,
                    cv2.LINE_AA)
    if ball is not None:
        row, col = ball
        cv2.circle(img, (int(round(col * k)), int(round(row * k))), max(3, k // 2), (0, 255, 255), 2, cv2.LINE_AA)
    return img


def write_debug_figures(pipe, result, out_dir: str, *, online=None) -> list[str]:
    """Write figures 11-16 of ``result`` (a pipeline built with ``keep_images=True``)."""
    im = pipe.images
    if not im:
        raise ValueError("the pipeline kept no images: build it with keep_images=True and run analyse_offline")
    n = result.grid_size
    ball_px = None
    if online is not None and online.ball_position is not None:
        inv = np.linalg.inv(online.homography)
        p = inv @ np.array([online.ball_position[1], online.ball_position[0], 1.0])
        ball_px = (p[0] / p[2], p[1] / p[2])
    j = lambda name: os.path.join(out_dir, name)  # noqa: E731
    return [
        _save(j("11_corners.png"), corners_panel(im["frame"], result.corners, ball_px)),
        _save(j("12_rectified.png"), im["rectified"]),
        _save(j("13_hsv.png"), hsv_panel(im["hsv"])),
        _save(j("14_threshold_grid.png"), threshold_panel(im["labels"], n)),
        _save(j("15_grid.png"), grid_panel(result.grid, result.start, result.goal,
                                           online.ball_cell if online is not None else None)),
        _save(j("16_start_goal.png"), start_goal_panel(im["floor"], n, result.start, result.goal,
                                                       online.ball_position if online is not None else None)),
    ]
