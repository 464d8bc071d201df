"""Frames of an exploration episode: the true map beside the robot's belief, with the
frontiers, the path driven and the robot."""

from __future__ import annotations

import cv2
import numpy as np


def draw_frame(world, *, scale: int = 4, candidates=None, target=None, text: str = "") -> np.ndarray:
    """HxWx3 uint8: left the truth (walls black, the area the robot has seen tinted), right
    the belief (grey = probability of occupancy), frontier cells green, candidate targets
    orange, the chosen target magenta, the path blue, the robot red."""
    walls = world.walls
    truth = np.where(walls[..., None], 20, 245).astype(np.uint8).repeat(3, axis=2)
    seen = ~world.unknown & world.true_free
    truth[seen] = (200, 225, 250)
    belief = (255 * (1.0 - world.probability())).astype(np.uint8)[..., None].repeat(3, axis=2)
    belief[world.frontier_mask()] = (40, 200, 40)
    panels = []
    for img in (truth, belief):
        img = cv2.resize(img, (img.shape[1] * scale, img.shape[0] * scale), interpolation=cv2.INTER_NEAREST)
        pts = np.array([(c * scale + scale // 2, r * scale + scale // 2) for r, c in world.trail], np.int32)
        if len(pts) > 1:
            cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, (40, 80, 230), 1, cv2.LINE_AA)
        if candidates is not None:
            for r, c in np.asarray(candidates).reshape(-1, 2):
                cv2.circle(img, (int(c) * scale + scale // 2, int(r) * scale + scale // 2), scale, (240, 150, 20), -1)
        if target is not None:
            r, c = target
            cv2.circle(img, (int(c) * scale + scale // 2, int(r) * scale + scale // 2), 2 * scale, (220, 0, 220), 2)
        r, c = world.pos
        cv2.circle(img, (c * scale + scale // 2, r * scale + scale // 2), max(3, int(1.5 * scale)), (230, 30, 30), -1)
        panels.append(img)
    gap = np.full((panels[0].shape[0], 6, 3), 90, np.uint8)
    frame = np.concatenate([panels[0], gap, panels[1]], axis=1)
    bar = np.full((22, frame.shape[1], 3), 255, np.uint8)
    label = text or f"coverage {world.coverage():.1%}   path {world.path_m:.1f} m   scans {world.scans}"
    cv2.putText(bar, label, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return np.ascontiguousarray(np.concatenate([bar, frame], axis=0))
