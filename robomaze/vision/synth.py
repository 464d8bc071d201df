"""Synthetic camera frames of the board (NumPy + OpenCV): a test bed that needs no renderer.

The board is drawn top-down in the shared palette (`robomaze.maze.draw`), four
red corner markers are added, and the texture is projected by a pinhole camera
(yaw, pitch, roll, distance) with `cv2.warpPerspective`; lighting gain, a
brightness gradient, a colour cast, sensor noise and blur follow. The MuJoCo
board's cameras (`robomaze.maze.physics`) are the real test; these frames let
every stage be unit-tested in milliseconds and give exact ground truth.

Board units: the board is a square of side 1 centred on the origin, x right,
y down (towards the bottom row of the maze).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from robomaze.maze import Maze
from robomaze.maze.draw import BALL_RGB, MARKER_RGB, draw_maze


@dataclass(frozen=True)
class BoardSpec:
    """Where things sit on the synthetic board (board units, side 1)."""

    maze_margin: float = 0.1  # the maze spans [margin, 1 - margin] on both axes
    marker_offset: float = 0.05  # marker centre from each board corner, on both axes
    marker_radius: float = 0.03
    ball_radius_cells: float = 0.4  # ball radius in maze cells (draw_maze's disc)
    border_rgb: tuple[int, int, int] = (200, 196, 188)
    texture_px: int = 960

    def maze_to_board(self, row: float, col: float, shape: tuple[int, int]) -> tuple[float, float]:
        """(row, col) in maze-cell units (cell centres at +0.5) -> board (x, y) in [0, 1]."""
        span = 1.0 - 2 * self.maze_margin
        return self.maze_margin + span * col / shape[1], self.maze_margin + span * row / shape[0]


@dataclass(frozen=True)
class CameraPose:
    yaw_deg: float = 0.0  # view tilted left/right (about the board's y axis)
    pitch_deg: float = 0.0  # view tilted up/down (about the board's x axis)
    roll_deg: float = 0.0  # rotation about the optical axis
    distance: float = 2.0  # board sides from the camera
    offset: tuple[float, float] = (0.0, 0.0)  # look-at point on the board, board units from the centre
    focal_px: float = 800.0
    size: tuple[int, int] = (640, 480)  # width, height


@dataclass(frozen=True)
class Lighting:
    gain: float = 1.0
    gradient: tuple[float, float] = (0.0, 0.0)  # relative brightness change across the frame (x, y)
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0)
    noise_sigma: float = 0.0
    blur_px: float = 0.0
    background_rgb: tuple[int, int, int] = (70, 64, 58)


def _rot(axis: str, deg: float) -> np.ndarray:
    a = np.deg2rad(deg)
    c, s = np.cos(a), np.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def board_homography(pose: CameraPose) -> np.ndarray:
    """Board (x, y) in [0, 1]^2 -> image pixels, for a pinhole camera looking at the board."""
    w, h = pose.size
    k = np.array([[pose.focal_px, 0, w / 2.0], [0, pose.focal_px, h / 2.0], [0, 0, 1]])
    r = _rot("z", pose.roll_deg) @ _rot("x", pose.pitch_deg) @ _rot("y", pose.yaw_deg)
    t = np.array([0.0, 0.0, pose.distance])
    # Board point (x, y) -> centred board-plane point (x - 0.5 - ox, y - 0.5 - oy, 0).
    centre = np.array([[1, 0, -0.5 - pose.offset[0]], [0, 1, -0.5 - pose.offset[1]], [0, 0, 1]])
    return k @ np.column_stack([r[:, 0], r[:, 1], t]) @ centre


def marker_centres(spec: BoardSpec) -> np.ndarray:
    o = spec.marker_offset
    return np.array([[o, o], [1 - o, o], [1 - o, 1 - o], [o, 1 - o]])


def board_texture(maze: Maze, spec: BoardSpec = BoardSpec(), *, ball: tuple[float, float] | None = None,
                  hidden_marker: int | None = None) -> np.ndarray:
    """The board seen from straight above, ``texture_px`` square, RGB uint8.

    ``ball`` is the ball's centre (row, col) in maze-cell units; ``hidden_marker``
    (0..3: top-left, top-right, bottom-right, bottom-left) leaves that marker off.
    """
    px = spec.texture_px
    tex = np.empty((px, px, 3), np.uint8)
    tex[:] = spec.border_rgb
    m0 = int(round(spec.maze_margin * px))
    span = px - 2 * m0
    cell = max(1, span // max(maze.shape))
    top = draw_maze(maze, cell_px=cell)
    top = cv2.resize(top, (span, span), interpolation=cv2.INTER_NEAREST)
    tex[m0:m0 + span, m0:m0 + span] = top
    for i, (x, y) in enumerate(marker_centres(spec)):
        if i != hidden_marker:
            cv2.circle(tex, (int(round(x * px * 16)), int(round(y * px * 16))), int(round(spec.marker_radius * px * 16)),
                       MARKER_RGB, -1, lineType=cv2.LINE_AA, shift=4)
    if ball is not None:
        bx, by = spec.maze_to_board(ball[0], ball[1], maze.shape)
        r_px = spec.ball_radius_cells * span / max(maze.shape)
        cx, cy = bx * px, by * px
        cv2.circle(tex, (int(round(cx * 16)), int(round(cy * 16))), int(round(r_px * 16)), BALL_RGB, -1,
                   lineType=cv2.LINE_AA, shift=4)
        # A soft highlight, as a lit sphere has: keeps the ball red but not flat.
        hl = (int(round((cx - 0.35 * r_px) * 16)), int(round((cy - 0.35 * r_px) * 16)))
        cv2.circle(tex, hl, int(round(0.3 * r_px * 16)), (235, 90, 90), -1, lineType=cv2.LINE_AA, shift=4)
    return tex


def render(maze: Maze, pose: CameraPose = CameraPose(), light: Lighting = Lighting(), *,
           spec: BoardSpec = BoardSpec(), ball: tuple[float, float] | None = None, hidden_marker: int | None = None,
           rng: np.random.Generator | None = None) -> np.ndarray:
    """A camera frame (RGB uint8, ``pose.size``) of the board."""
    tex = board_texture(maze, spec, ball=ball, hidden_marker=hidden_marker)
    px = spec.texture_px
    h = board_homography(pose) @ np.array([[1.0 / px, 0, 0], [0, 1.0 / px, 0], [0, 0, 1]])
    w, hgt = pose.size
    frame = cv2.warpPerspective(tex, h, (w, hgt), flags=cv2.INTER_AREA | cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=light.background_rgb)
    img = frame.astype(np.float32)
    if light.blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), light.blur_px)
    yy, xx = np.mgrid[0:hgt, 0:w].astype(np.float32)
    shade = light.gain * (1.0 + light.gradient[0] * (xx / w - 0.5) + light.gradient[1] * (yy / hgt - 0.5))
    img = img * shade[..., None] * np.asarray(light.tint, np.float32)
    if light.noise_sigma > 0:
        rng = np.random.default_rng(0) if rng is None else rng
        img = img + rng.normal(0.0, light.noise_sigma, img.shape).astype(np.float32)
    return np.clip(img + 0.5, 0, 255).astype(np.uint8)


def rest_positions(maze: Maze, spec: BoardSpec = BoardSpec(), *, gap: float = 0.02) -> np.ndarray:
    """Where the ball comes to rest after a diagonal tilt: in a corner of a free cell whose
    two neighbours in that direction are walls (the thesis: "the ball rests in a
    corner"). Rows of (row, col) ball centres in maze-cell units."""
    h, w = maze.shape
    walls = np.pad(maze.walls, 1, constant_values=True)
    d = 0.5 - spec.ball_radius_cells - gap
    out = []
    for r, c in np.argwhere(~maze.walls):
        if (r, c) == maze.goal:
            continue
        for dr, dc in ((-1, 1), (-1, -1), (1, -1), (1, 1)):
            if walls[r + 1 + dr, c + 1] and walls[r + 1, c + 1 + dc]:
                out.append((r + 0.5 + dr * d, c + 0.5 + dc * d))
    return np.array(out, dtype=float).reshape(-1, 2)


@dataclass(frozen=True)
class Scene:
    """One randomised evaluation scene and its ground truth."""

    maze: Maze
    pose: CameraPose
    light: Lighting
    ball: tuple[float, float]  # maze-cell units
    hidden_marker: int | None = None
    noise_seed: int = 0
    spec: BoardSpec = field(default_factory=BoardSpec)

    def frames(self) -> tuple[np.ndarray, np.ndarray]:
        """(offline frame without ball, online frame with ball)."""
        rng = np.random.default_rng(self.noise_seed)
        off = render(self.maze, self.pose, self.light, spec=self.spec, hidden_marker=self.hidden_marker, rng=rng)
        on = render(self.maze, self.pose, self.light, spec=self.spec, ball=self.ball,
                    hidden_marker=self.hidden_marker, rng=rng)
        return off, on


def random_scene(maze: Maze, rng: np.random.Generator, *, jitter_deg: float = 5.0, hide_marker_rate: float = 0.0,
                 spec: BoardSpec = BoardSpec()) -> Scene:
    """Camera pose within ``jitter_deg`` (yaw, pitch, roll; distance within ±jitter %),
    lighting gain 0.75..1.2 with a ±15 % gradient, ±6 % colour cast, noise σ 1..6,
    blur 0..0.8 px, the ball at a random rest position."""
    if jitter_deg < 0:
        raise ValueError(f"camera jitter must be >= 0 degrees, got {jitter_deg}")
    if not 0.0 <= hide_marker_rate <= 1.0:
        raise ValueError(f"hide_marker_rate must lie in [0, 1], got {hide_marker_rate}")
    j = float(jitter_deg)
    u = lambda a: float(rng.uniform(-a, a))  # noqa: E731
    pose = CameraPose(yaw_deg=u(j), pitch_deg=u(j), roll_deg=u(j), distance=2.2 * (1 + u(j) / 100.0),
                      offset=(u(0.03), u(0.03)))
    light = Lighting(gain=float(rng.uniform(0.75, 1.2)), gradient=(u(0.15), u(0.15)),
                     tint=tuple(float(1 + u(0.06)) for _ in range(3)), noise_sigma=float(rng.uniform(1, 6)),
                     blur_px=float(rng.uniform(0, 0.8)))
    rests = rest_positions(maze, spec)
    ball = tuple(float(v) for v in rests[rng.integers(len(rests))])
    hidden = int(rng.integers(4)) if rng.random() < hide_marker_rate else None
    return Scene(maze, pose, light, ball, hidden, int(rng.integers(2**31 - 1)), spec)


class SyntheticScenes:
    """Evaluation scenes of this module's board (flat, grey border, no renderer): the
    `robomaze.vision.scene.RenderedScene` of a `random_scene`. ``conditions="real"``
    adds the sensor of `robomaze.vision.conditions` (noise σ 2–8, JPEG 50–95) on top
    of the scene's own lighting; the pose, tilt, blur and hand need the MuJoCo scenes."""

    def __init__(self, conditions: str = "clean"):
        from .conditions import NAMES

        if conditions not in NAMES:
            raise ValueError(f"unknown conditions {conditions!r}: expected one of {', '.join(NAMES)}")
        self.conditions = conditions

    def render(self, maze: Maze, rng: np.random.Generator, *, jitter_deg: float | None = None,
               hide_marker: bool):
        from .conditions import REAL, Draw, degrade
        from .scene import RenderedScene

        sc = random_scene(maze, rng, jitter_deg=5.0 if jitter_deg is None else jitter_deg,
                          hide_marker_rate=1.0 if hide_marker else 0.0)
        off, on = sc.frames()
        cond = {"jitter_deg": 5.0 if jitter_deg is None else jitter_deg, "noise_sigma": sc.light.noise_sigma}
        if self.conditions == "real":
            d = Draw(noise_sigma=float(rng.uniform(*REAL.noise_sigma)),
                     jpeg_quality=int(rng.integers(REAL.jpeg_quality[0], REAL.jpeg_quality[1] + 1)))
            off, on = degrade(off, d, rng), degrade(on, d, rng)
            cond.update(sensor_noise_sigma=d.noise_sigma, jpeg_quality=d.jpeg_quality)
        # The synthetic camera keeps every marker in view (2.2 board sides away, ±jitter).
        return RenderedScene(maze, off, on, sc.ball, sc.hidden_marker, None, None,
                             markers_in_view=sc.hidden_marker is None, conditions=cond)
