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
              camera_height_cells: float | None = None, walls: np.ndarray | None = None,
              wall_height_cells: float | None = None, gains=None) -> BallReading:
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

    With the grid read offline (``walls``), the correction is made only where a
    wall stands between the ball and the camera close enough to hide part of it
    (`hides_ball`, tested from the corrected centre): an unhidden ball's outline
    is shrunk on every side alike by the shading of its rim, so its far edge
    lies short and the correction would pull it towards the camera (eye camera,
    real conditions, 57 16-maze scenes read: ball cells wrong 10 -> 3). The test
    starts from the corrected centre, not the centroid: a ball behind a wall
    taller than itself (16-mazes) shows only its top, whose centroid lies up to
    r·tan beyond the centre, out of a reach measured from there (session 3:
    two of two 16-maze ball cells wrong by 0.26 and 0.53 cells).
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
    red = cv2.GaussianBlur(redness(patch, gains), (5, 5), 1.0)
    r_px = radius * k
    circles = hough_circles(red, min_radius=max(2, int(0.6 * r_px)), max_radius=max(3, int(np.ceil(1.5 * r_px))))
    if camera_foot is not None and camera_height_cells and radius_cells:
        away = np.array([v - camera_foot[0], u - camera_foot[1]])  # (row, col)
        dist = float(np.hypot(*away))
        tan = dist / camera_height_cells
        if tan > OBLIQUE_TAN and dist > 0:
            away /= dist
            # The ball's outline half-way between its peak redness and the floor's around it
            # (blur and JPEG soften the edge; the yellow path is somewhat red, more so under a
            # warm light). The ball covers < 10 % of the patch: its 80th percentile is floor.
            peak, floor = float(red.max()), float(np.percentile(red, 80))
            ys, xs = np.nonzero(red > max(20.0, floor + 0.5 * (peak - floor)))
            if len(ys) >= 5:
                rows = v + (ys + 0.5 - PATCH_PX / 2) / k
                cols = u + (xs + 0.5 - PATCH_PX / 2) / k
                far = float(np.percentile((rows - v) * away[0] + (cols - u) * away[1], 99))
                along = far - radius * np.sqrt(1.0 + tan * tan)
                # Only ever towards the camera (occlusion drags the other way), and only
                # where a wall of the read grid stands close enough in front of the centre
                # so placed to hide part of the ball (`hides_ball`).
                if along < 0 and (walls is None or hides_ball(walls, v + along * away[0], u + along * away[1],
                                                               -away, radius, tan, wall_height_cells)):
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


def hides_ball(walls: np.ndarray, row: float, col: float, towards: np.ndarray, radius: float, tan: float,
               wall_height: float | None) -> bool:
    """Whether a wall cell of ``walls`` stands in front of a ball centred at (row, col)
    (grid units), towards the camera (unit ``towards``, (row, col)), close enough to
    hide part of it: the sight line over a wall top of height h (grid units) reaches
    the floor h·tan behind the wall, so a wall whose near edge lies within
    r + h·tan of the centre hides some of the ball (without ``wall_height``: the
    ball's own reach, r·sec + r/2)."""
    if wall_height is None:
        reach = radius * np.sqrt(1.0 + tan * tan) + 0.5 * radius
    else:
        reach = radius + float(wall_height) * tan
    for t in np.linspace(0.0, reach, max(6, int(np.ceil(4 * reach)) + 1)):
        rr, cc = int(np.floor(row + t * towards[0])), int(np.floor(col + t * towards[1]))
        if 0 <= rr < walls.shape[0] and 0 <= cc < walls.shape[1] and walls[rr, cc]:
            return True
    return False


def redness(rgb: np.ndarray, gains=None) -> np.ndarray:
    """``R - max(G, B)`` per pixel after white balance (``gains``), clipped to 0..255, uint8.

    The ball and the markers share one paint: their redness, measured on this
    board's markers under this light, sets the ball's threshold (`find_ball`),
    rather than fixed HSV bounds (a small, blurred, compressed ball's
    saturation falls below any fixed floor first)."""
    img = rgb if gains is None else cv2.transform(rgb, np.diag(np.asarray(gains, dtype=np.float64)))
    r = img[..., 0].astype(np.int16)
    other = np.maximum(img[..., 1], img[..., 2]).astype(np.int16)
    return np.clip(r - other, 0, 255).astype(np.uint8)


def find_ball(frame: np.ndarray, corners: np.ndarray, *, marker_redness: float, gains=None, floor_redness: float = 0.0,
              marker_radius_px: np.ndarray | None = None, window: tuple[int, int, int, int] | None = None,
              min_area: int = 3, background: np.ndarray | None = None) -> Region | None:
    """The ball as the reddest connected region inside the marker quadrilateral (or ``window``,
    x0, y0, x1, y1, e.g. a tracker's prediction), markers excluded; None if there is none.

    A pixel is ball-red if its redness exceeds half the markers' (measured on
    the offline frame) and the path's, and a region counts only if its reddest pixel lies a
    quarter of the way from the path's redness (``floor_redness``: the 99.9th
    percentile on the offline frame's path) to the markers'; where the markers
    are no redder than the path, None: a ball half hidden behind a wall, blurred by the
    board's motion and JPEG-compressed keeps that much of its paint's redness
    in its core, where a fixed saturation floor loses it, and a few noisy
    pixels of path under a dim warm light do not (session 3: a ball hidden
    whole, read 18 cells away on such pixels). Among the candidate
    regions the one with the most redness (area times mean) wins.

    ``background`` (H x W uint8, aligned with ``frame``): the empty board's redness
    where it lies in this frame (`VisionPipeline._ball_background`). A region then
    counts only if its reddest pixel stands a quarter of the markers' redness above
    the board's own there (the paint added, not the path's colour), and the region
    with the most redness above the board wins."""
    h, w = frame.shape[:2]
    quad = np.asarray(corners, dtype=float).reshape(4, 2)
    if window is None:
        x0, y0 = np.floor(quad.min(axis=0)).astype(int)
        x1, y1 = np.ceil(quad.max(axis=0)).astype(int) + 1
    else:
        x0, y0, x1, y1 = (int(v) for v in window)
    x0, y0, x1, y1 = max(0, x0), max(0, y0), min(w, x1), min(h, y1)
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    if marker_redness <= floor_redness:
        # Under this light (dim and warm, balanced) the paint is no redder than the path:
        # redness cannot find a ball without a blob of its own (session 3: two balls read
        # 9 and 19 cells away on the path). Say so rather than guess.
        return None
    red = redness(np.ascontiguousarray(frame[y0:y1, x0:x1]), gains)
    excess = None
    if background is not None:
        if background.shape[:2] != frame.shape[:2]:
            raise ValueError(f"background shape {background.shape[:2]} does not match the frame's {frame.shape[:2]}")
        excess = np.clip(red.astype(np.int16) - background[y0:y1, x0:x1].astype(np.int16), 0, 255)
    mask = (red > max(0.5 * marker_redness, floor_redness)).astype(np.uint8)
    # A region's core must stand out of the path's redness: a quarter of the way from the
    # path's brightest (noise, a warm light) to the paint's.
    core = floor_redness + 0.25 * max(0.0, marker_redness - floor_redness)
    # Keep only the inside of the quadrilateral, and blank the markers' discs.
    inside = np.zeros_like(mask)
    cv2.fillConvexPoly(inside, np.round(quad - [x0, y0]).astype(np.int32), 1)
    mask &= inside
    if marker_radius_px is not None:
        for (cx, cy), r in zip(quad, np.broadcast_to(marker_radius_px, (4,))):
            cv2.circle(mask, (int(round(cx - x0)), int(round(cy - y0))), int(np.ceil(1.6 * r + 2)), 0, -1)
    out = cv2.connectedComponentsWithStats(mask, connectivity=8)
    n = int(out[0])
    if n <= 1:
        return None
    stats = np.asarray(out[2]).reshape(n, -1)
    labels = np.asarray(out[1])
    best, best_mass = -1, 0.0
    for i in range(1, n):
        area = int(stats[i, 4])
        if area < min_area:
            continue
        bx, by, bw, bh = (int(v) for v in stats[i, :4])
        sel = labels[by:by + bh, bx:bx + bw] == i
        vals = red[by:by + bh, bx:bx + bw][sel]
        if float(vals.max()) <= core:
            continue
        if excess is not None:
            vals = excess[by:by + bh, bx:bx + bw][sel]
            if float(vals.max()) <= 0.25 * marker_redness:
                continue
        mass = float(vals.sum())
        if mass > best_mass:
            best, best_mass = i, mass
    if best < 0:
        return None
    bx, by, bw, bh, area = (int(v) for v in stats[best, :5])
    sel = labels[by:by + bh, bx:bx + bw] == best
    wts = red[by:by + bh, bx:bx + bw].astype(np.float64) * sel
    ys, xs = np.mgrid[by:by + bh, bx:bx + bw]
    cx, cy = float((wts * xs).sum() / wts.sum()), float((wts * ys).sum() / wts.sum())
    return Region((x0 + cx, y0 + cy), area, (x0 + bx, y0 + by, bw, bh))
