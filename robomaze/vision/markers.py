"""Red regions, the four corner markers and the ball among them.

The thesis labels connected red regions with a raster scan and keeps the four
largest (offline) or five largest (online: four markers and the ball). Here
OpenCV's ``connectedComponentsWithStats`` does the raster-scan labelling. Two
guards the thesis leaves implicit are explicit: a region must be blob-shaped
(an arm or a red strip is not a marker), and the corners must form a convex
quadrilateral, else the frame is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .errors import BoardOutOfViewError, MarkerGeometryError, MarkersNotFoundError

CORNER_NAMES = ("top-left", "top-right", "bottom-right", "bottom-left")
_OPEN_KERNEL = np.ones((3, 3), np.uint8)
_NEXT = np.array([1, 2, 3, 0])


@dataclass(frozen=True)
class Region:
    """One connected red region: centroid (x, y) in pixels, area, bounding box."""

    centroid: tuple[float, float]
    area: int
    bbox: tuple[int, int, int, int]  # x, y, w, h

    @property
    def fill(self) -> float:
        """Area over bounding-box area: pi/4 for a disc, 1 for a box, small for a thin diagonal strip."""
        return self.area / float(self.bbox[2] * self.bbox[3])

    @property
    def aspect(self) -> float:
        w, h = self.bbox[2], self.bbox[3]
        return max(w, h) / float(max(1, min(w, h)))

    def touches_edge(self, shape: tuple[int, ...], margin: int = 1) -> bool:
        """True if the region reaches the image border: a marker cut by the frame,
        whose centroid is no longer its centre."""
        x, y, w, h = self.bbox
        return x < margin or y < margin or x + w > shape[1] - margin or y + h > shape[0] - margin

    @property
    def blob_like(self) -> bool:
        return self.fill >= 0.45 and self.aspect <= 2.5


def red_regions(mask: np.ndarray, *, min_area: int, open_speckle: bool = True) -> list[Region]:
    """Connected regions of a binary mask (speckle removed by a 3x3 opening), largest first."""
    if mask.ndim != 2 or mask.dtype != np.uint8:
        raise ValueError(f"mask must be a 2-D uint8 array, got {mask.dtype} {mask.shape}")
    clean = cv2.morphologyEx(mask, cv2.MORPH_OPEN, _OPEN_KERNEL) if open_speckle else mask
    out = cv2.connectedComponentsWithStats(clean, connectivity=8)
    # OpenCV returns (n, labels, stats, centroids); stats is (n, 5), centroids (n, 2).
    # Reshape defensively: 5.x has changed return shapes of other functions before.
    n = int(out[0])
    stats = np.asarray(out[2]).reshape(n, -1)
    cents = np.asarray(out[3], dtype=float).reshape(n, 2)
    regions = []
    for i in range(1, n):  # 0 is the background
        x, y, w, h, area = (int(v) for v in stats[i, :5])
        if area >= min_area:
            regions.append(Region((float(cents[i, 0]), float(cents[i, 1])), area, (x, y, w, h)))
    regions.sort(key=lambda r: -r.area)
    return regions


def red_regions_coarse(frame: np.ndarray, th=None, *, min_area: int, keep: int = 8) -> list[Region]:
    """Red regions of an RGB frame, found at half resolution and measured at full resolution.

    Thresholding and labelling the whole 640x480 frame is most of the online
    analysis's cost; on a half-size copy it is a quarter. Each of the ``keep``
    largest coarse regions is then re-thresholded on its full-resolution
    bounding box (grown by 3 px), so areas and centroids keep full precision.
    """
    from .colour import DEFAULT_THRESHOLDS, red_mask

    th = DEFAULT_THRESHOLDS if th is None else th
    small = cv2.resize(frame, (frame.shape[1] // 2, frame.shape[0] // 2), interpolation=cv2.INTER_NEAREST)
    # Outer contours instead of connected-component labelling at half size: the
    # same 8-connected regions for this purpose (holes do not matter), 0.015 ms
    # instead of 0.35 ms. No opening at half size: it would erase a small ball
    # (radius < 2 px there); speckle falls to the opening at full size.
    contours, _ = cv2.findContours(red_mask(small, th), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    boxes = sorted((cv2.boundingRect(c) for c in contours), key=lambda b: -b[2] * b[3])
    boxes = [b for b in boxes if 4 * b[2] * b[3] >= min_area][:keep]
    regions = []
    hgt, wid = frame.shape[:2]
    for x, y, w, h in boxes:
        x0, y0 = max(0, 2 * x - 3), max(0, 2 * y - 3)
        x1, y1 = min(wid, 2 * (x + w) + 3), min(hgt, 2 * (y + h) + 3)
        crop = cv2.morphologyEx(red_mask(np.ascontiguousarray(frame[y0:y1, x0:x1]), th), cv2.MORPH_OPEN,
                                _OPEN_KERNEL)
        mom = cv2.moments(crop, binaryImage=True)
        if mom["m00"] < min_area:
            continue
        bx, by, bw, bh = cv2.boundingRect(crop)
        regions.append(Region((x0 + mom["m10"] / mom["m00"], y0 + mom["m01"] / mom["m00"]), int(mom["m00"]),
                              (x0 + bx, y0 + by, bw, bh)))
    regions.sort(key=lambda r: -r.area)
    return regions


def min_region_area(shape: tuple[int, ...]) -> int:
    """Smallest region worth considering: ~0.004 % of the frame (12 px at 640x480)."""
    return max(6, int(4e-5 * shape[0] * shape[1]))


def order_corners(points: np.ndarray) -> np.ndarray:
    """Label four points top-left, top-right, bottom-right, bottom-left (image y down).

    Sorted by angle around their mean (clockwise on screen), then rotated so the
    first is the one with the smallest x + y. Assumes the camera is upright within
    ±45° of roll (the thesis's labelling by geometry cannot tell a board turned
    by 90° from an upright one). Raises `MarkerGeometryError` if the four do not
    form a convex quadrilateral of usable area.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if pts.shape != (4, 2):
        raise MarkerGeometryError(f"need exactly 4 corner points, got {len(pts)}")
    centre = pts.mean(axis=0)
    ang = np.arctan2(pts[:, 1] - centre[1], pts[:, 0] - centre[0])
    pts = pts[np.argsort(ang)]  # increasing angle = clockwise on screen (y down)
    first = int(np.argmin(pts[:, 0] + pts[:, 1]))
    pts = pts[(np.arange(4) + first) % 4]
    nxt = pts[_NEXT]
    edges = nxt - pts
    turn = edges[_NEXT]
    cross = edges[:, 0] * turn[:, 1] - edges[:, 1] * turn[:, 0]
    area = 0.5 * abs(float(np.sum(pts[:, 0] * nxt[:, 1] - nxt[:, 0] * pts[:, 1])))
    span = float((pts.max(axis=0) - pts.min(axis=0)).max())
    if span <= 0 or area < 0.05 * span * span:
        raise MarkerGeometryError(f"the four markers are (nearly) collinear: quadrilateral area {area:.1f} px²",
                                  corners=pts.tolist())
    if not (np.all(cross > 0) or np.all(cross < 0)):
        raise MarkerGeometryError("the four markers do not form a convex quadrilateral "
                                  f"(turn signs {np.sign(cross).astype(int).tolist()})", corners=pts.tolist())
    return pts


def find_markers(mask: np.ndarray, *, min_area: int | None = None, max_area_ratio: float = 6.0
                 ) -> tuple[np.ndarray, list[Region]]:
    """The four corner markers of an offline frame: ordered corners (4, 2) and their regions.

    The four largest blob-shaped red regions; their areas must agree within
    ``max_area_ratio`` (perspective shrinks far markers, but not six-fold).
    """
    min_area = min_region_area(mask.shape) if min_area is None else min_area
    regions = [r for r in red_regions(mask, min_area=min_area) if r.blob_like]
    if len(regions) < 4:
        raise MarkersNotFoundError(f"found {len(regions)} of the 4 red corner markers "
                                   f"(blob-shaped red regions of >= {min_area} px)", found=len(regions))
    four = regions[:4]
    cut = [r for r in four if r.touches_edge(mask.shape)]
    if cut:
        x, y = cut[0].centroid
        raise BoardOutOfViewError(f"{len(cut)} marker(s) cut by the image edge (near x={x:.0f}, y={y:.0f}): "
                                  "the board is not fully in view", found=4 - len(cut))
    areas = np.array([r.area for r in four], dtype=float)
    if areas.max() > max_area_ratio * areas.min():
        raise MarkersNotFoundError(f"the four largest red regions differ in size {int(areas.max())} vs "
                                   f"{int(areas.min())} px (> x{max_area_ratio}): not four markers",
                                   found=int((areas * max_area_ratio >= areas.max()).sum()))
    corners = order_corners(np.array([r.centroid for r in four]))
    by_corner = [min(four, key=lambda r, c=c: (r.centroid[0] - c[0]) ** 2 + (r.centroid[1] - c[1]) ** 2)
                 for c in corners]
    return corners, by_corner


def _areas_by_corner(regions: list[Region], corners: np.ndarray) -> np.ndarray:
    """Areas of the regions whose centroids are the ordered ``corners``, in corner order."""
    cents = np.array([r.centroid for r in regions])
    idx = [int(np.argmin(((cents - c) ** 2).sum(axis=1))) for c in corners]
    return np.array([regions[i].area for i in idx], dtype=float)


def match_expected(regions: list[Region], expected: np.ndarray, *, marker_area=None, tolerance: float = 0.1,
                   area_tolerance: float = 1.6) -> np.ndarray | None:
    """The four markers as the blob-shaped regions nearest to ``expected`` corners (the
    offline ones, or a tracker's last), each within ``tolerance`` of the board's
    size and of its own offline area; ordered corners (4, 2), or None if any is
    missing (a red thing elsewhere in the frame does not matter)."""
    expected = np.asarray(expected, dtype=float).reshape(4, 2)
    blobs = [r for r in regions if r.blob_like]
    if len(blobs) < 4:
        return None
    cents = np.array([b.centroid for b in blobs])
    side = float(np.ptp(expected, axis=0).max())
    areas = None if marker_area is None else np.broadcast_to(np.asarray(marker_area, dtype=float), (4,))
    out, used = [], set()
    for k, c in enumerate(expected):
        d = np.hypot(*(cents - c).T)
        order = np.argsort(d)
        pick = None
        for i in order:
            if d[i] > tolerance * side:
                break
            if i in used:
                continue
            if areas is not None and abs(np.log(blobs[i].area / areas[k])) >= np.log(area_tolerance):
                continue
            pick = int(i)
            break
        if pick is None:
            return None
        used.add(pick)
        out.append(cents[pick])
    return np.array(out)


def split_markers_and_ball(regions: list[Region], *, shape: tuple[int, ...] | None = None,
                           marker_area=None,
                           expected_corners: np.ndarray | None = None, max_area_ratio: float = 6.0,
                           area_tolerance: float = 1.6) -> tuple[np.ndarray, Region]:
    """Online: among the five largest blob-shaped red regions, the ball is the one
    inside the quadrilateral of the other four. Returns (ordered corners, ball).

    ``marker_area`` (the offline frame's marker areas, one per corner in
    top-left, top-right, bottom-right, bottom-left order, or one number; each
    marker must lie within ``area_tolerance`` of its own) and
    ``expected_corners`` (the offline corners) tell "a marker is hidden" from
    "the ball is not on the board" when only four regions show. The ball's area
    is ~0.5 of a marker's on both boards; an oblique camera makes near markers
    ~3x the far ones, hence the per-corner comparison.
    """
    from .errors import BallNotFoundError

    blobs = [r for r in regions if r.blob_like][:5]
    if marker_area is not None:
        marker_area = np.broadcast_to(np.asarray(marker_area, dtype=float), (4,))
    if len(blobs) < 4:
        raise MarkersNotFoundError(f"found {len(blobs)} red regions: need the 4 corner markers and the ball",
                                   found=len(blobs))
    if len(blobs) == 4:
        areas = np.array([b.area for b in blobs], dtype=float)
        consistent = areas.max() <= max_area_ratio * areas.min()
        try:
            corners = order_corners(np.array([b.centroid for b in blobs]))
        except MarkerGeometryError:
            consistent = False
        else:
            if marker_area is not None:
                ordered = _areas_by_corner(blobs, corners)
                consistent = consistent and bool(np.all(np.abs(np.log(ordered / marker_area)) < np.log(area_tolerance)))
            if expected_corners is not None:
                side = float(np.ptp(expected_corners, axis=0).max())
                consistent = consistent and float(np.abs(corners - expected_corners).max()) < 0.1 * side
        if consistent:
            raise BallNotFoundError("the 4 corner markers are visible but no ball is", found=4, corners=corners)
        raise MarkersNotFoundError("found 4 red regions that are not 4 markers: a marker is hidden "
                                   "(need the 4 corner markers and the ball)", found=3)
    # The ball is the one region that is not a vertex of the five centroids' convex hull.
    pts = np.array([b.centroid for b in blobs], dtype=np.float32)
    hull = np.asarray(cv2.convexHull(pts, returnPoints=False)).reshape(-1)
    inside = [i for i in range(5) if i not in set(int(v) for v in hull)]
    if len(inside) != 1:
        raise MarkerGeometryError(f"cannot tell the ball from the markers: {len(inside)} of the 5 red regions "
                                  "lie inside the quadrilateral of the other four")
    i = inside[0]
    corners = order_corners(np.delete(pts, i, axis=0).astype(float))
    if shape is not None and any(b.touches_edge(shape) for j, b in enumerate(blobs) if j != i):
        raise BoardOutOfViewError("a marker is cut by the image edge: the board is not fully in view", found=3)
    if marker_area is not None:
        areas = _areas_by_corner([b for j, b in enumerate(blobs) if j != i], corners)
        if np.any(np.abs(np.log(areas / marker_area)) >= np.log(area_tolerance)):
            raise MarkersNotFoundError("the red regions around the ball do not match the offline markers' size "
                                       f"({areas.astype(int).tolist()} px vs {marker_area.astype(int).tolist()}): a marker is "
                                       "hidden or the board left the view", found=3)
    return corners, blobs[i]
