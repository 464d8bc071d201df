"""One evaluation scene: the two frames the pipeline reads and the truth to score them by.

Made by the scene makers beside the worlds they render
(`robomaze.maze.camera_scenes.MujocoScenes` for the MuJoCo board,
`robomaze.vision.synth.SyntheticScenes` for the OpenCV one) and scored by
`robomaze.bench.vision_score`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from robomaze.maze import Maze

from .geometry import BoardLayout, CameraModel


@dataclass
class RenderedScene:
    """Frames and ground truth of one evaluation scene."""

    maze: Maze
    offline: np.ndarray  # the board without the ball
    online: np.ndarray  # the same view with the ball
    ball_grid: tuple[float, float]  # true (row, col) of the ball's centre in maze-cell units
    hidden_marker: int | None
    layout: BoardLayout | None
    camera: CameraModel | None
    markers_in_view: bool = True  # every marker wholly inside both frames (and not hidden)
    conditions: dict = field(default_factory=dict)  # the drawn condition values (`Draw.as_dict`)
    # The same scene with the board tilted towards the camera (a `RenderedScene`, made on
    # call): what a robot does when the reading is refused for the view (``--reread tilt``).
    reread: Callable[[], "RenderedScene"] | None = None


__all__ = ["RenderedScene"]
