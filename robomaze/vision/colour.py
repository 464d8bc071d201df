"""Colour thresholds in HSV (OpenCV's H in [0, 180), S and V in [0, 255]).

The board's palette (`robomaze.maze.draw`): yellow path, green walls, red ball
and corner markers, blue start pad, dark goal pad. Hue separates the four
saturated colours whatever the brightness; the goal pad is the only dark thing on
the maze, and the board's border and the table are unsaturated. Thresholds are
relative where lighting moves them (the dark threshold follows the frame's
brightness), absolute where it does not (hue).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .errors import EmptyImageError, ImageFormatError, SaturatedImageError

# Pixel classes of a rectified board. SIDE: a wall's vertical face (green, but
# much darker than the lit wall tops); seen only in perspective, it lies over the
# neighbouring cell in a top-down rectification, so it does not vote.
OTHER, PATH, WALL, RED, START, GOAL, SIDE = 0, 1, 2, 3, 4, 5, 6
CLASS_NAMES = ("other", "path", "wall", "red", "start", "goal", "side")


@dataclass(frozen=True)
class ColourThresholds:
    """Hue bands (inclusive, OpenCV units) and saturation / brightness floors.

    Palette hues: red 0, yellow 25, green 66, blue 112 (see `robomaze.maze.draw`).
    Band edges sit half-way between neighbours so a hue shift of a lighting
    colour cast (±10 units measured on renders) stays inside its band.
    """

    red_low_max: int = 9  # red wraps around 0: [0, 9] and [red_high_min, 179]
    red_high_min: int = 166
    yellow: tuple[int, int] = (13, 42)
    green: tuple[int, int] = (43, 94)
    blue: tuple[int, int] = (95, 140)
    min_saturation: int = 90  # below: border, table, highlights (unsaturated)
    red_min_saturation: int = 120  # markers / ball; excludes pale reds
    red_min_value: int = 45
    dark_fraction: float = 0.30  # goal pad: V below this fraction of the bright level
    dark_max_saturation: int = 130  # the goal pad is dark *grey*; dark saturated green is a wall face
    side_fraction: float = 0.7  # wall face: green with V below this fraction of the lit wall tops

    def __post_init__(self):
        if not (0 <= self.red_low_max < self.yellow[0] <= self.yellow[1] < self.green[0] <= self.green[1]
                < self.blue[0] <= self.blue[1] < self.red_high_min <= 179):
            raise ValueError(f"hue bands must be ordered red < yellow < green < blue < red(wrap): {self}")
        if not 0.0 < self.dark_fraction < 1.0:
            raise ValueError(f"dark_fraction must lie in (0, 1), got {self.dark_fraction}")

    def hue_lut(self) -> np.ndarray:
        lut = np.full(256, OTHER, dtype=np.uint8)
        lut[: self.red_low_max + 1] = RED
        lut[self.red_high_min:180] = RED
        lut[self.yellow[0]: self.yellow[1] + 1] = PATH
        lut[self.green[0]: self.green[1] + 1] = WALL
        lut[self.blue[0]: self.blue[1] + 1] = START
        return lut


DEFAULT_THRESHOLDS = ColourThresholds()


def check_frame(frame, *, min_size: int = 32) -> np.ndarray:
    """Validate a camera frame: an (H, W, 3) uint8 RGB array, not blank, not blown out."""
    if not isinstance(frame, np.ndarray):
        raise ImageFormatError(f"expected a numpy array, got {type(frame).__name__}")
    if frame.dtype != np.uint8:
        raise ImageFormatError(f"expected dtype uint8 (RGB 0..255), got {frame.dtype}")
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise ImageFormatError(f"expected shape (H, W, 3) RGB, got {frame.shape}")
    if frame.shape[0] < min_size or frame.shape[1] < min_size:
        raise ImageFormatError(f"image {frame.shape[1]}x{frame.shape[0]} is smaller than {min_size}x{min_size}")
    # A strided sample (1 pixel in 64) is enough to see blank or saturated frames, in ~0.1 ms.
    sample = np.ascontiguousarray(frame[::8, ::8])
    mean, std = cv2.meanStdDev(sample)  # per channel
    if float(std.max()) < 3.0:
        raise EmptyImageError(f"the image has no contrast (largest channel std {float(std.max()):.2f}, mean "
                              f"{float(mean.mean()):.1f}): blank, black or one flat colour")
    white = cv2.countNonZero(cv2.inRange(sample, (250, 250, 250), (255, 255, 255))) / float(sample.shape[0] *
                                                                                            sample.shape[1])
    if white > 0.5:
        raise SaturatedImageError(f"{100 * white:.0f}% of the pixels are clipped to white: over-exposed image")
    return np.ascontiguousarray(frame)


def to_hsv(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)


def red_mask(rgb: np.ndarray, th: ColourThresholds = DEFAULT_THRESHOLDS) -> np.ndarray:
    """255 where a pixel is marker/ball red, else 0 (uint8, same H x W); input RGB.

    Red straddles OpenCV's hue origin (two ranges). Converting with R and B
    swapped maps hue h to 120 - h (mod 180), which puts all of red in one band
    around 120: one ``inRange`` instead of two, the same pixels (~0.3 ms saved
    per 640x480 frame, which matters to the online budget).
    """
    swapped = cv2.cvtColor(rgb, cv2.COLOR_BGR2HSV)
    lo = 120 - th.red_low_max
    hi = 120 + (180 - th.red_high_min)
    return cv2.inRange(swapped, (lo, th.red_min_saturation, th.red_min_value), (hi, 255, 255))


def classify(hsv: np.ndarray, th: ColourThresholds = DEFAULT_THRESHOLDS, *, bright_level: float | None = None
             ) -> np.ndarray:
    """A class per pixel (OTHER, PATH, WALL, RED, START, GOAL, SIDE) of a rectified board.

    ``bright_level`` is the V of a well-lit path pixel; by default the 90th
    percentile of V, so the dark (goal) threshold follows exposure. Measured on
    the MuJoCo board's top camera: path V 255, wall tops 180, wall faces 73,
    goal pocket 39 (S 0), start pad 255.
    """
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    labels = th.hue_lut()[h]
    red_ok = (s >= th.red_min_saturation) & (v >= th.red_min_value)
    labels[(labels == RED) & ~red_ok] = OTHER
    labels[s < th.min_saturation] = OTHER
    if bright_level is None:
        bright_level = float(np.percentile(v, 90))
    green = labels == WALL
    if green.any():
        wall_level = float(np.percentile(v[green], 75))
        labels[green & (v < th.side_fraction * wall_level)] = SIDE
    dark = v < th.dark_fraction * bright_level
    labels[dark & (s < th.dark_max_saturation)] = GOAL
    labels[dark & (s >= th.dark_max_saturation) & ~green] = OTHER
    return labels


# The board's palette (`robomaze.maze.draw`): the reference colours white balance maps to.
PALETTE_PATH = (230.0, 200.0, 40.0)
PALETTE_WALL = (40.0, 140.0, 60.0)


def white_balance_gains(rgb: np.ndarray, labels: np.ndarray, *, min_pixels: int = 200) -> np.ndarray:
    """Per-channel gains (R, G, B) that undo the light's colour, measured on the board itself.

    The board's path and wall tops have known colours (the palette). Under a
    tinted light (colour temperature) a pixel of palette colour ``r`` reads
    about ``s * g * r`` per channel (MuJoCo's lighting and a camera's response
    are multiplicative per channel; ``s`` the brightness, ``g`` the light's
    colour). In logs that is linear: the median path and wall-top colours give
    six equations for ``g`` (up to scale) and the two brightnesses, solved by
    least squares; channels clipped near 255 or lost in the noise near 0 are
    left out. Returns gains scaled to keep the mean brightness (green = 1 when
    neutral); ones when too little of either colour is seen.
    """
    rows, rhs = [], []
    for j, (cls, ref) in enumerate(((PATH, PALETTE_PATH), (WALL, PALETTE_WALL))):
        sel = labels == cls
        if int(sel.sum()) < min_pixels:
            return np.ones(3)
        med = np.median(rgb[sel].reshape(-1, 3).astype(np.float64), axis=0)
        for c in range(3):
            if 6.0 <= med[c] <= 248.0:
                row = np.zeros(4)
                row[j] = 1.0  # brightness of this colour
                if c:
                    row[1 + c] = 1.0  # log gain of G (c=1) and B (c=2); R's is the reference
                rows.append(row)
                rhs.append(np.log(med[c]) - np.log(ref[c]))
    a = np.array(rows)
    if len(rows) < 4 or np.linalg.matrix_rank(a) < 4:
        return np.ones(3)
    sol = np.linalg.lstsq(a, np.array(rhs), rcond=None)[0]
    light = np.exp(np.array([0.0, sol[2], sol[3]]))  # the light's colour, R = 1
    gains = 1.0 / light
    return gains / np.exp(np.mean(np.log(gains)))


def apply_gains(rgb: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """``rgb * gains`` per channel, clipped to uint8 (``cv2.transform``: one pass, no float copy)."""
    if np.allclose(gains, 1.0):
        return rgb
    return cv2.transform(rgb, np.diag(np.asarray(gains, dtype=np.float64)))


# Where a wall-coloured cell's brightness sits between this frame's face and top brightness
# (0 = the faces' median, 1 = the tops'), `refit_faces` cannot say which it is. Measured on
# 62 eye views (issue 14, session 4: seed 0's scenes read wrong, some of their re-read views
# and 6 read right): cells whose floor no pixel shows and read correctly as faces (hidden
# corridors) lay at 0.31 or below (99th percentile of 1355 such cells); the wall tops misread
# as faces (in a shadow, or the light's fall-off near the board's edge; 58 cells in 11 views)
# at 0.38-0.54. The earlier rule split at 0.5.
FACE_BAND = (0.3, 0.55)


def refit_faces(labels: np.ndarray, value: np.ndarray, cells: int, *, separation: float = 0.9,
                band: tuple[float, float] | None = FACE_BAND) -> tuple[np.ndarray, dict]:
    """Fit this frame's wall-face brightness and relabel dim wall-coloured pixels as faces.

    `rectify.mark_wall_faces` finds faces by geometry at the end of each run of
    wall colour towards the camera; a corridor too narrow to show its floor
    from this camera leaves a face that geometry cannot tell from a top (the
    run is as long either way). The geometric faces measure how bright a face
    is under this frame's light: if they are clearly dimmer than the tops
    (median below ``separation`` of the tops'), every wall-coloured pixel
    below the midpoint of the two medians is a face. When lighting makes faces
    as bright as tops, nothing changes (and the corridor stays unread).

    ``band`` (lo, hi), on the scale 0 = the faces' median brightness, 1 = the
    tops': a cell whose wall pixels' median lies below ``lo`` is a face, at
    ``hi`` or above a top, and in between *ambiguous*: kept as a top, and
    returned in ``info["ambiguous"]`` ((n, n) bool) so that the pipeline counts
    its vote as too close to call (`FACE_BAND`). ``band=None`` is the earlier
    rule: a face where most of a cell's wall pixels lie below the midpoint.
    """
    wall, side = labels == WALL, labels == SIDE
    info = {"face_refit": False}
    if int(wall.sum()) < 100 or int(side.sum()) < 100:
        return labels, info
    top_v, face_v = float(np.median(value[wall])), float(np.median(value[side]))
    info.update(top_value=top_v, face_value=face_v)
    if face_v >= separation * top_v:
        return labels, info
    # Decided per grid cell, not per pixel: a hidden corridor's cell is face from side
    # to side, while a top dimmed in part (a shadow, a shading gradient) keeps its
    # majority of top-bright pixels and stays a top.
    thr = 0.5 * (top_v + face_v)
    n = int(cells)
    k = labels.shape[0] // n
    w = wall[: n * k, : n * k].reshape(n, k, n, k)
    if band is None:
        dim = (wall & (value < thr))[: n * k, : n * k].reshape(n, k, n, k)
        face_cells = dim.sum(axis=(1, 3)) > 0.5 * np.maximum(1, w.sum(axis=(1, 3)))
    else:
        lo, hi = band
        if not 0.0 <= lo <= hi <= 1.0:
            raise ValueError(f"band must be 0 <= lo <= hi <= 1, got {band!r}")
        # Each cell's median over its wall pixels, on the face (0) .. top (1) scale.
        v = np.where(w, value[: n * k, : n * k].reshape(n, k, n, k).astype(np.float32), np.nan)
        v = v.transpose(0, 2, 1, 3).reshape(n, n, k * k)
        has = w.any(axis=(1, 3))
        med = np.full((n, n), np.inf, dtype=np.float32)
        if has.any():
            med[has] = np.nanmedian(v[has], axis=-1)
        z = (med - face_v) / max(1.0, top_v - face_v)
        face_cells = has & (z < lo)
        info["ambiguous"] = has & (z >= lo) & (z < hi)
    relabel = np.zeros_like(wall)
    relabel[: n * k, : n * k] = (np.repeat(np.repeat(face_cells, k, axis=0), k, axis=1)) & wall[: n * k, : n * k]
    out = labels.copy()
    out[relabel] = SIDE
    info.update(face_refit=True, face_cells=int(face_cells.sum()))
    return out, info
