"""Imaging conditions of an evaluation scene: what a real camera adds to a rendered board.

`Conditions` holds the *ranges* (documented below and on envs/maze/vision.md);
`Conditions.draw(rng)` draws one scene's values (`Draw`) from the scene's RNG.
The renderer (`robomaze.maze.camera_scenes`) uses the pose, light, tilt, blur
and hand values; `degrade` applies the sensor: Gaussian noise, then JPEG
compression through ``cv2.imencode`` (what a camera stream delivers).

``REAL`` (the default of ``robomaze vision-eval``):

* camera pose: yaw, pitch, roll each within ±8° of the nominal camera, its
  position within ±2 cm on each axis;
* light: intensity 0.5–1.5× the scene's nominal lights, the sun within 35° of
  vertical from any side, colour temperature 3000–8000 K, shadows on;
* sensor: Gaussian noise σ 2–8 grey levels, JPEG quality 50–95;
* motion: the board tilted within ±10° about each axis, turning at up to
  40°/s during a 1/30 s exposure (motion blur: sub-frames averaged);
* the robot's hand gripping the board's near edge, its fingers over the rim.

``CLEAN`` is the previous evaluation (±5° jitter, mild light changes, noise
σ 1–6, a level board, no blur, no JPEG, no hand): its figures are kept.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

NAMES = ("clean", "real")


@dataclass(frozen=True)
class Draw:
    """One scene's condition values (what `Conditions.draw` returns)."""

    yaw_deg: float = 0.0
    pitch_deg: float = 0.0
    roll_deg: float = 0.0
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    light_gain: float = 1.0
    sun_dir: tuple[float, float, float] = (0.0, 0.0, -1.0)
    colour_temp_k: float = 6500.0
    shadows: bool = False
    noise_sigma: float = 0.0
    jpeg_quality: int | None = None  # None: no compression
    tilt_deg: tuple[float, float] = (0.0, 0.0)  # board tilt about x, y
    tilt_rate_deg_s: tuple[float, float] = (0.0, 0.0)
    exposure_s: float = 1.0 / 30.0
    hand: float | None = None  # hand's lateral position along the near edge, -1..1; None: no hand
    hand_reach: float = 0.0  # 0..1: how far the fingers reach over the rim

    def as_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class Conditions:
    """Ranges of the imaging conditions; `draw` draws one scene's values."""

    name: str
    jitter_deg: float = 8.0
    jitter_m: float = 0.02
    light_gain: tuple[float, float] = (0.5, 1.5)
    sun_cone_deg: float = 35.0
    colour_temp_k: tuple[float, float] = (3000.0, 8000.0)
    shadows: bool = True
    noise_sigma: tuple[float, float] = (2.0, 8.0)
    jpeg_quality: tuple[int, int] | None = (50, 95)
    board_tilt_deg: float = 10.0
    tilt_rate_deg_s: float = 40.0
    exposure_s: float = 1.0 / 30.0
    hand: bool = True

    def __post_init__(self):
        for label in ("jitter_deg", "jitter_m", "sun_cone_deg", "board_tilt_deg", "tilt_rate_deg_s", "exposure_s"):
            if getattr(self, label) < 0:
                raise ValueError(f"condition {label} must be >= 0, got {getattr(self, label)}")
        lo, hi = self.light_gain
        if not 0 < lo <= hi:
            raise ValueError(f"light_gain must be a range 0 < lo <= hi, got {self.light_gain}")
        lo, hi = self.noise_sigma
        if not 0 <= lo <= hi:
            raise ValueError(f"noise_sigma must be a range 0 <= lo <= hi, got {self.noise_sigma}")
        if self.jpeg_quality is not None and not 1 <= self.jpeg_quality[0] <= self.jpeg_quality[1] <= 100:
            raise ValueError(f"jpeg_quality must be a range within 1..100, got {self.jpeg_quality}")
        if self.board_tilt_deg > 10.0:
            raise ValueError(f"board_tilt_deg must be <= 10 (the mount's joint range), got {self.board_tilt_deg}")

    def draw(self, rng: np.random.Generator) -> Draw:
        u = lambda a: float(rng.uniform(-a, a))  # noqa: E731
        j, m = self.jitter_deg, self.jitter_m
        cone = np.deg2rad(self.sun_cone_deg) * np.sqrt(rng.uniform())  # uniform over the cone's disc
        az = rng.uniform(0, 2 * np.pi)
        sun = (float(np.sin(cone) * np.cos(az)), float(np.sin(cone) * np.sin(az)), -float(np.cos(cone)))
        rate = self.tilt_rate_deg_s * np.sqrt(rng.uniform())
        rate_dir = rng.uniform(0, 2 * np.pi)
        return Draw(
            yaw_deg=u(j), pitch_deg=u(j), roll_deg=u(j), offset_m=(u(m), u(m), u(m)),
            light_gain=float(rng.uniform(*self.light_gain)), sun_dir=sun,
            colour_temp_k=float(rng.uniform(*self.colour_temp_k)), shadows=self.shadows,
            noise_sigma=float(rng.uniform(*self.noise_sigma)),
            jpeg_quality=None if self.jpeg_quality is None else int(rng.integers(self.jpeg_quality[0],
                                                                                 self.jpeg_quality[1] + 1)),
            tilt_deg=(u(self.board_tilt_deg), u(self.board_tilt_deg)),
            tilt_rate_deg_s=(float(rate * np.cos(rate_dir)), float(rate * np.sin(rate_dir))),
            exposure_s=self.exposure_s,
            hand=u(1.0) if self.hand else None, hand_reach=float(rng.uniform()) if self.hand else 0.0)


REAL = Conditions("real")
# `clean` is drawn by the renderer's previous code path (see camera_scenes); these
# ranges only document it and drive `degrade` (noise only).
CLEAN = Conditions("clean", jitter_deg=5.0, jitter_m=0.0, light_gain=(1.0, 1.0), sun_cone_deg=20.0,
                   colour_temp_k=(6500.0, 6500.0), shadows=False, noise_sigma=(1.0, 6.0), jpeg_quality=None,
                   board_tilt_deg=0.0, tilt_rate_deg_s=0.0, hand=False)


def conditions(name: str) -> Conditions:
    if name == "real":
        return REAL
    if name == "clean":
        return CLEAN
    raise ValueError(f"unknown conditions {name!r}: expected one of {', '.join(NAMES)}")


def only(strength: dict) -> Conditions:
    """REAL's structure with every condition neutral except those named in ``strength``
    (fixed values, for the accuracy-against-strength figure): keys ``noise_sigma``,
    ``tilt_rate_deg_s`` (blur), ``jitter_deg`` (pose; position scales along:
    2 cm per 8°), ``light_gain``."""
    base = replace(REAL, jitter_deg=0.0, jitter_m=0.0, light_gain=(1.0, 1.0), sun_cone_deg=0.0,
                   colour_temp_k=(6500.0, 6500.0), shadows=False, noise_sigma=(0.0, 0.0), jpeg_quality=None,
                   board_tilt_deg=0.0, tilt_rate_deg_s=0.0, hand=False, name="sweep")
    kw = {}
    for key, v in strength.items():
        if key == "noise_sigma":
            kw["noise_sigma"] = (float(v), float(v))
        elif key == "tilt_rate_deg_s":
            kw["tilt_rate_deg_s"] = float(v)
        elif key == "jitter_deg":
            kw.update(jitter_deg=float(v), jitter_m=0.02 * float(v) / 8.0)
        elif key == "light_gain":
            kw["light_gain"] = (float(v), float(v))
        else:
            raise ValueError(f"unknown condition {key!r}: expected noise_sigma, tilt_rate_deg_s, jitter_deg or "
                             "light_gain")
    return replace(base, **kw)


def colour_temperature_rgb(kelvin: float) -> np.ndarray:
    """Relative RGB of a black body at ``kelvin`` (Tanner Helland's fit of the CIE
    data), scaled so the largest channel is 1. 6500 K is close to white."""
    t = float(kelvin) / 100.0
    if t <= 66:
        r = 255.0
        g = 99.4708025861 * np.log(t) - 161.1195681661
        b = 0.0 if t <= 19 else 138.5177312231 * np.log(t - 10) - 305.0447927307
    else:
        r = 329.698727446 * (t - 60) ** -0.1332047592
        g = 288.1221695283 * (t - 60) ** -0.0755148492
        b = 255.0
    rgb = np.clip(np.array([r, g, b]), 1.0, 255.0)
    return rgb / rgb.max()


def degrade(frame: np.ndarray, draw: Draw, rng: np.random.Generator) -> np.ndarray:
    """The sensor: Gaussian noise of σ ``draw.noise_sigma`` grey levels, then JPEG at
    ``draw.jpeg_quality`` (encoded and decoded by OpenCV). RGB uint8 in and out."""
    out = frame
    if draw.noise_sigma > 0:
        out = np.clip(out + rng.normal(0.0, draw.noise_sigma, out.shape), 0, 255).astype(np.uint8)
    if draw.jpeg_quality is not None:
        ok, buf = cv2.imencode(".jpg", cv2.cvtColor(out, cv2.COLOR_RGB2BGR),
                               [int(cv2.IMWRITE_JPEG_QUALITY), int(draw.jpeg_quality)])
        if not ok:
            raise RuntimeError("cv2.imencode failed to JPEG-encode a frame")
        out = cv2.cvtColor(cv2.imdecode(buf, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    return out


__all__ = ["CLEAN", "NAMES", "REAL", "Conditions", "Draw", "colour_temperature_rgb", "conditions", "degrade", "only"]
