"""Top view of a crowd scene with OpenCV: walls, agents, headings and trails."""

from __future__ import annotations

import cv2
import numpy as np

_GROUP_BGR = ((60, 90, 230), (230, 140, 40), (60, 180, 60))


def draw_scene(walls: np.ndarray, bounds, pos: np.ndarray, heading: np.ndarray, active: np.ndarray,
               group: np.ndarray, radius: float, *, trails: list[np.ndarray] | None = None,
               px_per_m: float = 40.0, margin_m: float = 0.5) -> np.ndarray:
    """RGB uint8 image; ``trails`` is a list of (N, 2) past positions (oldest first)."""
    x0, y0, x1, y1 = bounds
    w = int(round((x1 - x0 + 2 * margin_m) * px_per_m))
    h = int(round((y1 - y0 + 2 * margin_m) * px_per_m))
    img = np.full((h, w, 3), 245, dtype=np.uint8)

    def px(p):
        p = np.asarray(p, dtype=np.float64)
        return np.stack([(p[..., 0] - x0 + margin_m) * px_per_m,
                         h - (p[..., 1] - y0 + margin_m) * px_per_m], -1).round().astype(np.int32)

    if trails:
        tr = np.array(trails)  # (T, N, 2)
        for i in np.flatnonzero(active):
            pts = tr[:, i]
            pts = pts[np.isfinite(pts[:, 0])]
            if len(pts) > 1:
                cv2.polylines(img, [px(pts)], False, (190, 190, 190), 1, cv2.LINE_AA)
    for a, b in walls:
        cv2.line(img, tuple(px(a)), tuple(px(b)), (30, 30, 30), 3, cv2.LINE_AA)
    rp = max(1, int(round(radius * px_per_m)))
    for i in np.flatnonzero(active):
        c = tuple(px(pos[i]))
        col = _GROUP_BGR[int(group[i]) % len(_GROUP_BGR)]
        cv2.circle(img, c, rp, col, -1, cv2.LINE_AA)
        tip = pos[i] + radius * np.array([np.cos(heading[i]), np.sin(heading[i])])
        cv2.line(img, c, tuple(px(tip)), (20, 20, 20), 2, cv2.LINE_AA)
    return img[..., ::-1].copy()
