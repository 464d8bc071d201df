"""Per-episode variation of the iCub's board world: a wrist, a ball and an eye that are not exact.

`EpisodeVariation.draw(rng, spec)` draws one episode's deviations from the
nominal world; `IcubBoardWorld.apply_variation` puts them into the episode's
world and the env adds the camera's sensor noise to its frames. Planners never
see these draws: they plan on a twin of the nominal board
(`robomaze.robot.planning`).

Ranges (robomaze's choices; every key of `DEFAULT_SPEC`; 0 switches one off):

* ``servo_bias_deg`` (0.1): per joint, a constant error of the servo's zero for
  the whole episode (encoder calibration), normal with this standard deviation;
  the board is held a little off the commanded pose, level included.
* ``servo_noise_deg`` (0.15): per joint and macro action, a tracking error of the
  tilted pose, normal with this standard deviation, faded in and out with the
  tilt (the level pose keeps only the bias).
* ``latency_s`` (0.03): the servo commands arrive late by a delay drawn uniformly
  from [0, latency_s], in whole control periods (10 ms).
* ``rolling`` (0.0012) and ``rolling_spread`` (0.25): the ball's rolling
  resistance coefficient, uniform in rolling x [1 - spread, 1 + spread]
  (BRIO-like: 0.00118, Lassahn & Hensel; REFERENCES.md); a Coulomb force
  ``rolling * m g`` against the ball's motion on each board axis, no viscous drag.
* ``restitution`` (0.11) and ``restitution_spread`` (0.3): the wall restitution,
  uniform in restitution x [1 - spread, 1 + spread] (BRIO-like 0.11).
* ``camera_pos_mm`` (2.0) and ``camera_rot_deg`` (0.5): the eye camera's
  position (per axis, uniform +-) and orientation (a rotation about a random
  axis, uniform in +-) differ from the nominal pose the pipeline is calibrated
  for (the head is not where the model says).
* ``sensor_noise`` (2.0): Gaussian pixel noise, standard deviation in 8-bit
  levels, drawn per frame.

``rolling`` and ``restitution`` are also the nominal values when their spread
is 0; with the spread on, the episode's values scatter around them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DEFAULT_SPEC = {
    "servo_bias_deg": 0.1,
    "servo_noise_deg": 0.15,
    "latency_s": 0.03,
    "rolling": 0.0012,
    "rolling_spread": 0.25,
    "restitution": 0.11,
    "restitution_spread": 0.3,
    "camera_pos_mm": 2.0,
    "camera_rot_deg": 0.5,
    "sensor_noise": 2.0,
}
NOMINAL_SPEC = dict(DEFAULT_SPEC, servo_bias_deg=0.0, servo_noise_deg=0.0, latency_s=0.0, rolling_spread=0.0,
                    restitution_spread=0.0, camera_pos_mm=0.0, camera_rot_deg=0.0, sensor_noise=0.0)


def variation_spec(variation) -> dict:
    """``True``: `DEFAULT_SPEC`; ``False``: `NOMINAL_SPEC` (nothing drawn); a dict: the
    defaults with these keys replaced."""
    if variation is True:
        return dict(DEFAULT_SPEC)
    if variation is False or variation is None:
        return dict(NOMINAL_SPEC)
    if not isinstance(variation, dict):
        raise ValueError(f"variation must be True, False or a dict of {sorted(DEFAULT_SPEC)}, got {variation!r}")
    unknown = set(variation) - set(DEFAULT_SPEC)
    if unknown:
        raise ValueError(f"unknown variation key(s) {sorted(unknown)}: expected some of {sorted(DEFAULT_SPEC)}")
    spec = dict(DEFAULT_SPEC, **{k: float(v) for k, v in variation.items()})
    for k, v in spec.items():
        if not math.isfinite(v) or v < 0:
            raise ValueError(f"variation {k} must be a finite number >= 0, got {v}")
    for k in ("rolling_spread", "restitution_spread"):
        if spec[k] >= 1:
            raise ValueError(f"variation {k} must lie in [0, 1), got {spec[k]}")
    if not 0 < spec["restitution"] < 1:
        raise ValueError(f"variation restitution must lie in (0, 1), got {spec['restitution']}")
    if spec["restitution"] * (1 + spec["restitution_spread"]) >= 1:
        raise ValueError("variation restitution x (1 + restitution_spread) must stay below 1")
    return spec


@dataclass(frozen=True)
class EpisodeVariation:
    """One episode's draw (see the module docstring)."""

    servo_bias: np.ndarray  # (7,) rad
    servo_noise: float  # rad, standard deviation per joint and macro action
    latency_steps: int  # control periods
    rolling: float
    restitution: float
    camera_offset: np.ndarray  # (3,) m, in the camera frame
    camera_rotvec: np.ndarray  # (3,) rad, in the camera frame
    sensor_noise: float

    @classmethod
    def draw(cls, rng: np.random.Generator, spec: dict, *, control_dt: float = 0.01) -> "EpisodeVariation":
        s = spec
        bias = rng.normal(0.0, math.radians(s["servo_bias_deg"]), 7) if s["servo_bias_deg"] > 0 else np.zeros(7)
        max_lat = int(math.floor(s["latency_s"] / control_dt + 1e-9))
        lat = int(rng.integers(0, max_lat + 1)) if max_lat > 0 else 0
        roll = s["rolling"] * (1 + rng.uniform(-1, 1) * s["rolling_spread"]) if s["rolling_spread"] > 0 \
            else s["rolling"]
        rest = s["restitution"] * (1 + rng.uniform(-1, 1) * s["restitution_spread"]) \
            if s["restitution_spread"] > 0 else s["restitution"]
        off = rng.uniform(-1, 1, 3) * s["camera_pos_mm"] * 1e-3 if s["camera_pos_mm"] > 0 else np.zeros(3)
        if s["camera_rot_deg"] > 0:
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            rot = axis * math.radians(s["camera_rot_deg"]) * rng.uniform(-1, 1)
        else:
            rot = np.zeros(3)
        return cls(servo_bias=bias, servo_noise=math.radians(s["servo_noise_deg"]), latency_steps=lat,
                   rolling=float(roll), restitution=float(rest), camera_offset=off, camera_rotvec=rot,
                   sensor_noise=float(s["sensor_noise"]))

    @classmethod
    def nominal(cls, spec: dict | None = None) -> "EpisodeVariation":
        s = dict(NOMINAL_SPEC if spec is None else spec)
        return cls(servo_bias=np.zeros(7), servo_noise=0.0, latency_steps=0, rolling=float(s["rolling"]),
                   restitution=float(s["restitution"]), camera_offset=np.zeros(3), camera_rotvec=np.zeros(3),
                   sensor_noise=0.0)

    def as_info(self) -> dict:
        """Plain numbers for ``info`` (ground truth, for evaluation only)."""
        return {"servo_bias_deg": [round(math.degrees(v), 4) for v in self.servo_bias],
                "latency_s": 0.01 * self.latency_steps, "rolling": self.rolling, "restitution": self.restitution,
                "camera_offset_mm": [round(1e3 * v, 3) for v in self.camera_offset],
                "camera_rot_deg": round(math.degrees(float(np.linalg.norm(self.camera_rotvec))), 4),
                "sensor_noise": self.sensor_noise}


def add_sensor_noise(frame: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """``frame`` (uint8) plus Gaussian noise of ``sigma`` levels, rounded and kept in 0..255."""
    if sigma <= 0:
        return frame
    noisy = frame.astype(np.float32) + rng.normal(0.0, sigma, frame.shape).astype(np.float32)
    return np.rint(np.clip(noisy, 0, 255)).astype(np.uint8)


__all__ = ["DEFAULT_SPEC", "EpisodeVariation", "NOMINAL_SPEC", "add_sensor_noise", "variation_spec"]
