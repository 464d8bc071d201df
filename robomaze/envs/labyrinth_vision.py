"""Labyrinth-v0's ``obs_mode="vision"``: the ball's position and velocity from top-camera frames alone.

Issue 11's pipeline reads the board once per episode from its first frame
(`VisionPipeline.analyse_offline`: markers, grid), then `BallTracker` (a
constant-velocity Kalman filter on the ball's blob, `robomaze.vision.track`)
follows the ball frame by frame. Calibration it uses: the board's geometry
(marker and maze positions, heights) and the camera's field of view, as the
camera agents do (`robomaze.agents.camera`). Positions come back in the board
frame (x east, y north, m), velocities in m/s.
"""

from __future__ import annotations

import numpy as np

from robomaze.vision.errors import VisionError
from robomaze.vision.geometry import BoardLayout, CameraModel
from robomaze.vision.pipeline import VisionPipeline
from robomaze.vision.track import BallTracker

CAMERA = "top"

__all__ = ["BallEyes", "VisionError"]


class BallEyes:
    """Reads one episode's frames: `start` on the first, `read` on each later one."""

    def __init__(self, world, width: int, height: int, fps: float):
        m = world.model
        fovy = float(m.cam_fovy[m.camera(CAMERA).id])
        self.world, self.width, self.height, self.fps = world, int(width), int(height), float(fps)
        self.layout = BoardLayout.from_board_geometry(world.geo)
        self.camera = CameraModel.from_fovy(fovy, self.width, self.height)
        self.n = max(world.maze.shape)
        self.tracker: BallTracker | None = None

    def frame(self) -> np.ndarray:
        return self.world.render(CAMERA, self.width, self.height)

    def start(self) -> tuple[np.ndarray, np.ndarray]:
        """Read the board from this frame and the ball on it (raises a `VisionError` naming why not)."""
        pipe = VisionPipeline(self.n, layout=self.layout, camera=self.camera)
        frame = self.frame()
        pipe.analyse_offline(frame)
        self.tracker = BallTracker(pipe, fps=self.fps)
        return self._estimate(self.tracker.update(frame))

    def read(self) -> tuple[np.ndarray, np.ndarray, bool]:
        """(position, velocity, measured) from a new frame; `BallLostError` after too many unseen frames."""
        r = self.tracker.update(self.frame())
        xy, vel = self._estimate(r)
        return xy, vel, r.measured

    def _estimate(self, r) -> tuple[np.ndarray, np.ndarray]:
        x0, y0, x1, y1 = self.layout.maze_rect  # the layout frame: y south
        sx, sy = (x1 - x0) / self.n, (y1 - y0) / self.n
        row, col = r.position
        vr, vc = r.velocity  # grid units per second
        return np.array([x0 + col * sx, -(y0 + row * sy)]), np.array([vc * sx, -vr * sy])
