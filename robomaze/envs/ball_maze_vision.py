"""`BallMaze-v0`'s ``obs_mode="vision"``: the ball's board position read from camera frames alone.

CyberRunner's controller does not know where the ball is: a camera does. Here
the env renders a 640x480 frame of its ``camera`` at every step and
`robomaze.vision` reads it:

* at ``reset`` the empty board (the ball made invisible for one frame, as the
  thesis reads the board before the ball is placed) is read offline: the grid,
  the pads, the board's pose (`VisionPipeline.analyse_offline`); the goal's
  position in the observation is the goal pad the camera read, not the truth;
* every step the `BallTracker` (a Kalman filter over the pipeline's per-frame
  reading) gives the ball's position and velocity, and whether this frame
  showed the ball (``measured``); a frame without it keeps the prediction.

A refusal is said, never hidden: an offline reading the pipeline refuses makes
``reset`` raise that `VisionError`; a ball lost for more than the tracker's
``max_coast`` frames truncates the episode with ``info["vision_failure"]``.

Simplification, said on the env's page: frames are the renderer's own (no
sensor noise, blur or JPEG: those are `robomaze vision-eval --conditions real`).
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from robomaze.vision import VisionPipeline
from robomaze.vision.geometry import BoardLayout, CameraModel
from robomaze.vision.track import BallLostError, BallTracker

FRAME_SIZE = (640, 480)  # what the pipeline's figures are measured on


class VisionObserver:
    """Reads one env's frames; see the module docstring."""

    def __init__(self, camera: str, dt: float):
        self.camera, self.dt = camera, float(dt)
        self.pipe: VisionPipeline | None = None
        self.tracker: BallTracker | None = None
        self.goal_xy = np.zeros(2)

    @staticmethod
    def space(hx: float, hy: float, rim: float, tilt_limit: float) -> spaces.Dict:
        # The estimate may stray a few mm past the maze's edge: bounds at the board's outer edge.
        ex, ey = hx + rim, hy + rim
        xy = spaces.Box(np.array([-ex, -ey]), np.array([ex, ey]), dtype=np.float64)
        return spaces.Dict({
            "ball_xy": xy,
            "ball_vel": spaces.Box(-10.0, 10.0, (2,), dtype=np.float64),
            "measured": spaces.Discrete(2),
            "tilt": spaces.Box(-tilt_limit - 0.05, tilt_limit + 0.05, (2,), dtype=np.float64),
            "goal_xy": xy,
        })

    def calibrate(self, world) -> None:
        """The offline reading of the empty board (raises the pipeline's `VisionError`)."""
        m = world.model
        w, h = FRAME_SIZE
        layout = BoardLayout.from_board_geometry(world.geo)
        cam = CameraModel.from_fovy(float(m.cam_fovy[m.camera(self.camera).id]), w, h)
        self.pipe = VisionPipeline(32, layout=layout, camera=cam)
        ball = m.geom("ball").id
        alpha = float(m.geom_rgba[ball, 3])
        m.geom_rgba[ball, 3] = 0.0
        try:
            empty = world.render(self.camera, w, h)
        finally:
            m.geom_rgba[ball, 3] = alpha
        reading = self.pipe.analyse_offline(empty)
        self.tracker = BallTracker(self.pipe, fps=1.0 / self.dt)
        self.goal_xy = self._to_env(self._grid_to_layout((reading.goal[0] + 0.5, reading.goal[1] + 0.5)))

    def _grid_to_layout(self, pos) -> tuple[float, float]:
        x0, y0, x1, y1 = self.pipe.layout.maze_rect
        n = self.pipe.grid_size
        return x0 + pos[1] / n * (x1 - x0), y0 + pos[0] / n * (y1 - y0)

    @staticmethod
    def _to_env(xy_layout) -> np.ndarray:
        # The layout's frame has y south; the env's board frame has y north.
        return np.array([float(xy_layout[0]), -float(xy_layout[1])])

    def observe(self, world, tilt: np.ndarray) -> tuple[dict, dict]:
        """(observation, info additions) from a frame of the board now. ``info["vision_failure"]``
        is set (and the observation holds the last prediction) once the ball is lost."""
        frame = world.render(self.camera, *FRAME_SIZE)
        info: dict = {"vision_failure": None}
        try:
            r = self.tracker.update(frame)
        except BallLostError as exc:
            info.update(vision_failure=exc.reason, vision_error=str(exc))
            pos = tuple(float(v) for v in self.tracker.kf.statePost.reshape(-1)[:2])
            vel, measured = (0.0, 0.0), False
        else:
            pos, vel, measured = r.position, r.velocity, r.measured
            info["vision_error"] = r.error
        x0, y0, x1, y1 = self.pipe.layout.maze_rect
        n = self.pipe.grid_size
        vel_m = np.array([vel[1] * (x1 - x0) / n, -vel[0] * (y1 - y0) / n])  # grid units/s -> m/s, env frame
        info["vision_measured"] = bool(measured)
        obs = {"ball_xy": self._to_env(self._grid_to_layout(pos)), "ball_vel": vel_m, "measured": int(measured),
               "tilt": np.asarray(tilt, dtype=np.float64).copy(), "goal_xy": self.goal_xy.copy()}
        return obs, info


__all__ = ["FRAME_SIZE", "VisionObserver"]
