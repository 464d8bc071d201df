"""Following the ball frame by frame while the board moves (the pipeline's ``track`` mode).

`BallTracker` wraps a calibrated `VisionPipeline` (offline reading done) and
reads each new frame of a moving board at the camera's rate:

* the board's pose comes from this frame's markers, looked for where the last
  frame had them (the board tilts between frames);
* the ball is looked for in a window around where a constant-velocity Kalman
  filter (``cv2.KalmanFilter``, state row, col and their rates in grid units)
  predicts it, then, if it is not there, anywhere on the board;
* a frame where the ball cannot be seen (hidden behind a wall from an oblique
  camera, or a frame the pipeline refuses) keeps the filter's prediction, for
  at most ``max_coast`` frames, and says so (``measured=False``); after that
  `BallLostError` is raised: the tracker never reports a position it has no
  evidence for.

Positions are reported in grid units (row, col) and in metres on the board
(the `BoardLayout` frame: x east, y south) when the pipeline has a layout.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .errors import BallNotFoundError, GridInconsistentError, NotCalibratedError, VisionError
from .pipeline import VisionPipeline


class BallLostError(BallNotFoundError):
    """The ball has not been seen for more than ``max_coast`` frames."""

    reason = "ball_lost"


@dataclass(frozen=True)
class TrackReading:
    position: tuple[float, float]  # (row, col), grid units: the measurement, or the prediction when not measured
    measured: bool  # False: this frame showed no ball; ``position`` is the filter's prediction
    cell: tuple[int, int]
    board_xy: tuple[float, float] | None  # metres in the layout's frame (x east, y south), if a layout is known
    velocity: tuple[float, float]  # grid units per second (the filter's)
    error: str | None = None  # why this frame was not measured
    window: tuple[int, int, int, int] | None = None


class BallTracker:
    """Follow the ball at ``fps`` frames per second (see the module docstring)."""

    def __init__(self, pipeline: VisionPipeline, *, fps: float = 30.0, max_coast: int = 15,
                 accel_cells: float = 60.0, window_cells: float = 2.5):
        if pipeline.offline is None:
            raise NotCalibratedError("the tracker needs a pipeline that has read the board (analyse_offline)")
        if fps <= 0:
            raise ValueError(f"fps must be > 0, got {fps}")
        if max_coast < 0:
            raise ValueError(f"max_coast must be >= 0, got {max_coast}")
        self.pipe, self.dt, self.max_coast = pipeline, 1.0 / float(fps), int(max_coast)
        self.window_cells = float(window_cells)
        kf = cv2.KalmanFilter(4, 2)
        dt = self.dt
        kf.transitionMatrix = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], np.float32)
        kf.measurementMatrix = np.array([[1, 0, 0, 0], [0, 1, 0, 0]], np.float32)
        # Process noise: white acceleration of ``accel_cells`` grid units / s^2 (a tilting
        # board accelerates the ball at up to g sin(tilt) 5/7, ~1.2 m/s^2 at 10 degrees).
        q = float(accel_cells) ** 2
        g = np.array([[dt ** 2 / 2, 0], [0, dt ** 2 / 2], [dt, 0], [0, dt]], np.float32)
        kf.processNoiseCov = (g @ g.T * q).astype(np.float32)
        kf.measurementNoiseCov = np.eye(2, dtype=np.float32) * 0.05 ** 2
        self.kf = kf
        self.started = False
        self.coasted = 0
        self.corners = pipeline.offline.corners
        self.homography = pipeline.offline.homography

    def _to_board(self, pos) -> tuple[float, float] | None:
        lay = self.pipe.layout
        if lay is None:
            return None
        x0, y0, x1, y1 = lay.maze_rect
        n = self.pipe.grid_size
        return x0 + pos[1] / n * (x1 - x0), y0 + pos[0] / n * (y1 - y0)

    def _window(self, pred) -> tuple[int, int, int, int]:
        """Pixels around the predicted ball: ``window_cells`` grid cells plus the filter's uncertainty."""
        sd = float(np.sqrt(max(self.kf.errorCovPre[0, 0], self.kf.errorCovPre[1, 1])))
        r = self.window_cells + 3.0 * sd
        pts = np.array([[[pred[1] + dx, pred[0] + dy]] for dx in (-r, r) for dy in (-r, r)], np.float64)
        img = cv2.perspectiveTransform(pts, np.linalg.inv(self.homography)).reshape(-1, 2)
        x0, y0 = np.floor(img.min(axis=0)).astype(int)
        x1, y1 = np.ceil(img.max(axis=0)).astype(int) + 1
        return int(x0), int(y0), int(x1), int(y1)

    def update(self, frame: np.ndarray) -> TrackReading:
        """Read one frame; the ball's position (measured, or predicted and said so)."""
        n = self.pipe.grid_size
        window = None
        if self.started:
            pred = self.kf.predict().reshape(-1)[:2]
            window = self._window(pred)
        res, error = None, None
        try:
            try:
                res = self.pipe.analyse_online(frame, window=window, expected_corners=self.corners)
            except BallNotFoundError:
                if window is None:
                    raise
                res = self.pipe.analyse_online(frame, expected_corners=self.corners)  # anywhere on the board
        except (BallNotFoundError, GridInconsistentError) as exc:
            error = f"{exc.reason}: {exc}"
        except VisionError as exc:  # markers: the board's pose is unknown in this frame
            error = f"{exc.reason}: {exc}"
        if res is not None:
            self.corners, self.homography = res.corners, res.homography
            z = np.array(res.ball_position, np.float32).reshape(2, 1)
            if not self.started:
                self.kf.statePost = np.array([z[0, 0], z[1, 0], 0, 0], np.float32).reshape(4, 1)
                self.kf.errorCovPost = np.diag([0.05 ** 2, 0.05 ** 2, 10.0 ** 2, 10.0 ** 2]).astype(np.float32)
                self.started = True
            else:
                self.kf.correct(z)
            self.coasted = 0
            pos = (float(z[0, 0]), float(z[1, 0]))
        else:
            if not self.started:
                raise BallLostError(f"no ball in the first frame ({error})", found=0)
            self.coasted += 1
            if self.coasted > self.max_coast:
                raise BallLostError(f"the ball has not been seen for {self.coasted} frames ({error})", found=0)
            # No measurement: the prediction stands (statePost = statePre).
            self.kf.statePost = self.kf.statePre.copy()
            self.kf.errorCovPost = self.kf.errorCovPre.copy()
            pos = tuple(float(v) for v in self.kf.statePost.reshape(-1)[:2])
        vel = tuple(float(v) / 1.0 for v in self.kf.statePost.reshape(-1)[2:])
        cell = (min(n - 1, max(0, int(np.floor(pos[0])))), min(n - 1, max(0, int(np.floor(pos[1])))))
        return TrackReading(position=pos, measured=res is not None, cell=cell, board_xy=self._to_board(pos),
                            velocity=vel, error=error, window=window)


__all__ = ["BallLostError", "BallTracker", "TrackReading"]
