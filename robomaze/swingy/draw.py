"""Frames of a Swingy Monkey game drawn with OpenCV shapes (no image assets)."""

from __future__ import annotations

import cv2
import numpy as np

from robomaze.swingy.game import SwingyConfig

SKY = (120, 200, 150)  # RGB jungle green
TRUNK = (96, 64, 40)
LEAVES = (40, 110, 40)
MONKEY = (150, 90, 40)
FACE = (230, 190, 150)
TEXT = (230, 40, 40)


def draw_frame(config: SwingyConfig, loc: float, vel: float, trees, score: int, gravity: int | None = None,
               scale: float = 1.0) -> np.ndarray:
    """One RGB uint8 frame. ``trees`` holds (x, y) pairs: trunk left edge, screen row of the gap's top."""
    c = config
    img = np.empty((c.screen_height, c.screen_width, 3), np.uint8)
    img[:] = SKY
    for x, y in trees:
        x0, x1 = int(x), int(x + c.tree_width)
        cv2.rectangle(img, (x0, 0), (x1, int(y)), TRUNK, -1)
        cv2.rectangle(img, (x0, int(y + c.tree_gap)), (x1, c.screen_height), TRUNK, -1)
        cv2.rectangle(img, (x0 - 6, int(y) - 12), (x1 + 6, int(y)), LEAVES, -1)
        cv2.rectangle(img, (x0 - 6, int(y + c.tree_gap)), (x1 + 6, int(y + c.tree_gap) + 12), LEAVES, -1)
    left, top = int(c.monkey_left), int(loc - c.monkey_height / 2)
    w, h = c.monkey_width, c.monkey_height
    if vel < 0:  # swinging down on a vine, as the original draws it
        cv2.line(img, (int(c.screen_width / 2 + 20), int(loc - 25)), (c.screen_width, 0), (92, 64, 51), 4)
    cv2.ellipse(img, (left + w // 2, top + h // 2), (w // 2, h // 2), 0, 0, 360, MONKEY, -1)
    cv2.ellipse(img, (left + w // 2 + 6, top + h // 2 + 4), (w // 4, h // 4), 0, 0, 360, FACE, -1)
    cv2.circle(img, (left + w // 2 + 2, top + h // 2 - 2), 3, (0, 0, 0), -1)
    cv2.circle(img, (left + w // 2 + 14, top + h // 2 - 2), 3, (0, 0, 0), -1)
    text = f"Score: {score}" + (f"  g={gravity}" if gravity is not None else "")
    cv2.putText(img, text, (8, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.9, TEXT, 2, cv2.LINE_AA)
    if scale != 1.0:
        img = cv2.resize(img, (int(c.screen_width * scale), int(c.screen_height * scale)),
                         interpolation=cv2.INTER_AREA)
    return img
