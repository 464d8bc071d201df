"""The ball: its red region mapped through the homography, confirmed by a Hough circle.

The Hough transform runs on a small rectified patch around the ball (a few cells
wide), not on the whole board: that keeps online analysis within a few ms.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .markers import Region
from .rectify import scale_translate

PATCH_PX = 48  # side of the rectified patch the Hough transform sees


@dataclass(frozen=True)
class BallReading:
    position: tuple[float, float]  # (row, col) in grid units
    cell: tuple[int, int]
    radius_cells: float  # the red region's equivalent radius, in grid units
    hough_confirmed: bool
    hough_offset_cells: float | None  # distance Hough centre <-> region centroid, grid units
    hough_position: tuple[float, float] | None = None  # the Hough circle's centre (row, col), grid units


def map_points(h: np.ndarray, xy) -> np.ndarray:
    pts = np.asarray(xy, dtype=np.float64).reshape(-1, 1, 2)
    return cv2.perspectiveTransform(pts, h).reshape(-1, 2)


def local_scale(h: np.ndarray, xy: tuple[float, float]) -> float:
    """Grid units per image pixel near ``xy`` (square root of the Jacobian determinant)."""
    x, y = xy
    p = map_points(h, [(x, y), (x + 1, y), (x, y + 1)])
    jac = np.array([p[1] - p[0], p[2] - p[0]])
    return float(np.sqrt(abs(np.linalg.det(jac))))


def hough_circles(gray: np.ndarray, *, min_radius: int, max_radius: int) -> np.ndarray:
    """``cv2.HoughCircles`` as an (N, 3) float array of (x, y, r); (0, 3) when none.

    OpenCV returns None or a (1, N, 3) array (and has changed such shapes across
    major versions): reshape defensively.
    """
    found = cv2.HoughCircles(gray, cv2.HOUGH_GRADIENT, dp=1, minDist=max(4, 2 * min_radius),
                             param1=80, param2=8, minRadius=int(min_radius), maxRadius=int(max_radius))
    if found is None:
        return np.zeros((0, 3))
    return np.asarray(found, dtype=float).reshape(-1, 3)


OBLIQUE_TAN = 0.35  # beyond ~19 degrees off vertical, walls in front hide the ball's near side


def read_ball(frame: np.ndarray, region: Region, h_grid: np.ndarray, n: int, *,
              radius_cells: float | None = None, camera_foot: tuple[float, float] | None = None,
              camera_height_cells: float | None = None) -> BallReading:
    """Map the ball's region into the grid and confirm it with a Hough circle.

    ``radius_cells`` is the ball's known radius in grid units (from a
    `BoardLayout`); without it the radius is estimated from the region's area,
    which a wall in front of the ball makes too small.

    With the camera's foot point (row, col) and height above the ball's centre
    (grid units, from the camera pose) and the known radius, an oblique view is
    corrected for occlusion: a wall between camera and ball hides the ball's
    near side and drags the centroid away from the camera (by 0.2 cells of the
    32 grid on the eye camera), but the far edge stays visible. In the ball's
    plane the sphere's outline reaches r * sqrt(1 + tan^2) beyond its centre
    away from the camera, so the centre is placed that far short of the far
    edge (measured: mean error 0.22 -> 0.05 cells on the eye camera).
    """
    (u, v), = map_points(h_grid, [region.centroid])
    scale = local_scale(h_grid, region.centroid)
    seen_radius = float(np.sqrt(region.area / np.pi)) * scale  # grid units
    radius = seen_radius if radius_cells is None else float(radius_cells)
    row, col = float(v), float(u)
    cell = (min(n - 1, max(0, int(np.floor(row)))), min(n - 1, max(0, int(np.floor(col)))))
    # Patch: PATCH_PX pixels spanning 3 ball diameters, centred on the ball.
    span = max(6.0 * radius, 1e-3)
    k = PATCH_PX / span
    h_patch = scale_translate(k, k, PATCH_PX / 2 - k * u, PATCH_PX / 2 - k * v) @ h_grid
    patch = cv2.warpPerspective(frame, h_patch, (PATCH_PX, PATCH_PX), flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_REPLICATE)
    rgb = patch.astype(np.int16)
    redness = np.clip(rgb[..., 0] - np.maximum(rgb[..., 1], rgb[..., 2]), 0, 255).astype(np.uint8)
    redness = cv2.GaussianBlur(redness, (5, 5), 1.0)
    r_px = radius * k
    circles = hough_circles(redness, min_radius=max(2, int(0.6 * r_px)), max_radius=max(3, int(np.ceil(1.5 * r_px))))
    if camera_foot is not None and camera_height_cells and radius_cells:
        away = np.array([v - camera_foot[0], u - camera_foot[1]])  # (row, col)
        dist = float(np.hypot(*away))
        tan = dist / camera_height_cells
        if tan > OBLIQUE_TAN:
            away /= dist
            ys, xs = np.nonzero(redness > 40)
            if len(ys) >= 5:
                rows = v + (ys + 0.5 - PATCH_PX / 2) / k
                cols = u + (xs + 0.5 - PATCH_PX / 2) / k
                far = float(np.percentile((rows - v) * away[0] + (cols - u) * away[1], 99))
                along = far - radius * np.sqrt(1.0 + tan * tan)
                if along < 0:  # only ever towards the camera: occlusion drags the other way
                    row, col = v + along * away[0], u + along * away[1]
                    cell = (min(n - 1, max(0, int(np.floor(row)))), min(n - 1, max(0, int(np.floor(col)))))
    confirmed, offset, hough_pos = False, None, None
    if len(circles):
        d = np.hypot(circles[:, 0] - PATCH_PX / 2, circles[:, 1] - PATCH_PX / 2)
        best = int(np.argmin(d))
        offset = float(d[best] / k)
        confirmed = bool(offset <= 0.5 * radius)
        hough_pos = (v + (circles[best, 1] - PATCH_PX / 2) / k, u + (circles[best, 0] - PATCH_PX / 2) / k)
    return BallReading(position=(row, col), cell=cell, radius_cells=seen_radius, hough_confirmed=confirmed,
                       hough_offset_cells=offset, hough_position=hough_pos)
