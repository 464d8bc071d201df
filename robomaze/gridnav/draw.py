"""An RGB picture of a `GridWorld`: map, moving obstacles, guidance, robots, goals, views."""

from __future__ import annotations

import numpy as np

FREE, STATIC = (245, 245, 245), (40, 40, 40)
OBSTACLE, GUIDE, GOAL = (240, 140, 20), (120, 180, 255), (30, 170, 60)
ROBOT, OTHER, VIEW = (220, 30, 30), (150, 40, 200), (230, 200, 0)


def draw_world(world, px: int | None = None, focus: int = 0) -> np.ndarray:
    """HxWx3 uint8, ``px`` pixels per cell (default: about 500 px on the long side).
    Robot ``focus`` is red with its remaining guidance and view outline; other robots purple."""
    H, W = world.H, world.W
    if px is None:
        px = max(2, 500 // max(H, W))
    img = np.empty((H * W, 3), np.uint8)
    img[:] = FREE
    img[world.static_flat.astype(bool)] = STATIC
    active = world.active
    if active[focus] and world.R:
        img[world.guidance_left(focus)] = GUIDE
    for i in range(world.R):
        if active[i]:
            img[world.goal[i]] = GOAL if i == focus else tuple(int(0.5 * a + 0.5 * b) for a, b in zip(GOAL, FREE))
    img[world.occ_o > 0] = OBSTACLE
    for i in range(world.R):
        if active[i]:
            img[world.rpos[i]] = ROBOT if i == focus else OTHER
    img = img.reshape(H, W, 3).repeat(px, 0).repeat(px, 1)
    if world.R and active[focus]:
        r, c = world.cell(world.rpos[focus])
        h = world.fov // 2
        r0, r1 = max(0, (r - h) * px), min(H * px, (r + h + 1) * px) - 1
        c0, c1 = max(0, (c - h) * px), min(W * px, (c + h + 1) * px) - 1
        img[r0, c0:c1 + 1] = VIEW
        img[r1, c0:c1 + 1] = VIEW
        img[r0:r1 + 1, c0] = VIEW
        img[r0:r1 + 1, c1] = VIEW
    return img
