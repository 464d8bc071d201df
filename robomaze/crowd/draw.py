"""Top view of a crowd scene with OpenCV: walls, the door gap, the goal areas,
agents, headings, trails and a status line (time, agents out, contacts so far)."""

from __future__ import annotations

import cv2
import numpy as np

_GROUP_BGR = ((60, 90, 230), (230, 140, 40), (60, 180, 60))
_DOOR_BGR = (40, 170, 40)


def goal_areas(scenario) -> list[tuple[int, tuple[float, float, float, float]]]:
    """(group index, x0, y0, x1, y1) of where each group counts as arrived,
    clipped to the drawing extent: past its goal line along the goal's axis."""
    bx0, by0, bx1, by1 = scenario.bounds
    out = []
    for g, grp in enumerate(scenario.groups):
        gl = grp.goal
        lo, hi = [bx0, by0], [bx1, by1]
        if gl.sign > 0:
            lo[gl.axis] = gl.threshold
        else:
            hi[gl.axis] = gl.threshold
        if gl.axis == 0 and scenario.door is not None:  # the room: the strip outside the door
            (dx, dy0), (_, dy1) = scenario.door
            lo[1], hi[1] = min(dy0, dy1) - 0.5, max(dy0, dy1) + 0.5
        out.append((g, (lo[0], lo[1], hi[0], hi[1])))
    return out


def draw_scene(walls: np.ndarray, bounds, pos: np.ndarray, heading: np.ndarray, active: np.ndarray,
               group: np.ndarray, radius: float, *, trails: list[np.ndarray] | None = None,
               px_per_m: float = 40.0, margin_m: float = 0.5, door=None, goals=None,
               status: str | None = None) -> np.ndarray:
    """RGB uint8 image; ``trails`` is a list of (N, 2) past positions (oldest
    first); ``door`` ((x, y), (x, y)) is drawn as a green gap over the crowd;
    ``goals`` from `goal_areas` are shaded in their group's colour; ``status``
    is written on a band above the scene."""
    x0, y0, x1, y1 = bounds
    w = int(round((x1 - x0 + 2 * margin_m) * px_per_m))
    h = int(round((y1 - y0 + 2 * margin_m) * px_per_m))
    band = 28 if status is not None else 0
    img = np.full((h, w, 3), 245, dtype=np.uint8)

    def px(p):
        p = np.asarray(p, dtype=np.float64)
        return np.stack([(p[..., 0] - x0 + margin_m) * px_per_m,
                         h - (p[..., 1] - y0 + margin_m) * px_per_m], -1).round().astype(np.int32)

    for g, (gx0, gy0, gx1, gy1) in goals or ():
        col = np.array(_GROUP_BGR[g % len(_GROUP_BGR)], dtype=np.float64)
        a, b = px([gx0, gy1]), px([gx1, gy0])
        sub = img[max(a[1], 0):max(b[1], 0), max(a[0], 0):max(b[0], 0)]
        sub[:] = (0.75 * sub + 0.25 * col).astype(np.uint8)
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
    if door is not None:  # over the crowd, so the gap stays visible in a jam
        a, b = px(door[0]), px(door[1])
        cv2.line(img, tuple(a), tuple(b), _DOOR_BGR, 2, cv2.LINE_AA)
        for e in (a, b):
            cv2.circle(img, tuple(e), 4, _DOOR_BGR, -1, cv2.LINE_AA)
    if band:
        top = np.full((band, w, 3), 255, dtype=np.uint8)
        cv2.putText(top, status, (6, band - 9), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (20, 20, 20), 1, cv2.LINE_AA)
        img = np.vstack([top, img])
    return img[..., ::-1].copy()
