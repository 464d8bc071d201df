"""Tilt control: a macro action -> a board orientation -> a smooth arm trajectory.

The thesis's control space (seeds/001, chapter 4) is ``U = {0 random, 1 NE,
2 NW, 3 SW, 4 SE}``; each action is a coarse wrist motion followed by a long
pause, after which the board is levelled. Here a tilt "towards" ``(d_row,
d_col)`` lowers that side of the board (the convention of `robomaze.maze.physics`):
the board turns about the horizontal axis ``z x d`` through its centre, where
``d`` is the world direction of the board-frame vector ``(d_col, -d_row)``, by
``tilt_deg * |(d_row, d_col)|`` (each board axis tilts by ``tilt_deg``, as on the
physics board's two-axis mount).

The board's centre stays still: the orientation path is followed by
damped-least-squares IK on the operational frame ``board_center`` (the board's
centre, fixed to the hand), at waypoints evenly spaced in tilt angle; a cubic
spline through them gives ``q(angle)`` and a minimum-jerk profile gives
``angle(t)``, so the joint trajectory is C2, starts and ends at rest, and lies
inside the joint limits (shrunk by ``margin``) at every waypoint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline

from robomaze.maze.tilt import ACTION_NAMES, DIAGONAL_DIRECTIONS

from .kinematics import ArmKinematics

LEVEL = "level"
MACRO_ACTIONS = ACTION_NAMES[:5]  # random, NE, NW, SW, SE
BOARD_FRAME = "board_center"


def min_jerk(tau):
    """Minimum-jerk profile s(tau) on [0, 1]: s, s' and s'' vanish at both ends."""
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    return t ** 3 * (10.0 - 15.0 * t + 6.0 * t * t)


@dataclass
class JointTrajectory:
    """``q(t)`` for ``t`` in ``[0, duration]`` (held at the ends outside)."""

    duration: float
    angles: np.ndarray  # (N,) tilt angle at each IK waypoint, radians
    waypoints: np.ndarray  # (N, 7) joint angles at those waypoints
    direction: tuple[int, int]
    reverse: bool = False

    def __post_init__(self):
        self._spline = CubicSpline(self.angles, self.waypoints, axis=0, bc_type="clamped")
        self.tilt = float(self.angles[-1])

    def angle(self, t: float) -> float:
        s = float(min_jerk(t / self.duration))
        return self.tilt * ((1.0 - s) if self.reverse else s)

    def __call__(self, t: float) -> np.ndarray:
        return self._spline(self.angle(t))

    def sample(self, n: int = 101) -> tuple[np.ndarray, np.ndarray]:
        ts = np.linspace(0.0, self.duration, n)
        return ts, np.array([self(t) for t in ts])


class TiltController:
    """Board orientations and arm trajectories for the macro actions.

    ``kin`` must have the operational frame ``board_center``; ``q_level`` is the
    arm's configuration with the board level, ``north`` the world direction of
    the board's north (its +y axis) when level.
    """

    def __init__(self, kin: ArmKinematics, q_level, *, tilt_deg: float = 6.0, move_time: float = 0.5,
                 diagonal_ratio: float = 1.0, waypoints: int = 9, margin: float = 0.02):
        if not 0.0 < tilt_deg <= 10.0:
            raise ValueError(f"tilt_deg must lie in (0, 10] (real boards tilt 3-10 degrees), got {tilt_deg}")
        if move_time <= 0:
            raise ValueError(f"move_time must be > 0 s, got {move_time}")
        if not 0.0 < diagonal_ratio <= 1.0:
            raise ValueError(f"diagonal_ratio must lie in (0, 1], got {diagonal_ratio}")
        self.diagonal_ratio = float(diagonal_ratio)
        if waypoints < 3:
            raise ValueError(f"waypoints must be >= 3, got {waypoints}")
        self.kin = kin
        self.q_level = np.asarray(q_level, dtype=float).copy()
        self.level_pose = kin.fk(self.q_level, BOARD_FRAME)
        self.tilt_rad = math.radians(tilt_deg)
        self.move_time = float(move_time)
        self.n_waypoints = int(waypoints)
        self.margin = float(margin)
        self._cache: dict = {}

    # ------------------------------------------------------------ geometry
    def direction_of(self, action: int | str) -> tuple[int, int]:
        """``(d_row, d_col)`` of a macro action 1..4 (or its name). Action 0 (random)
        has no direction of its own: the caller draws one (the env's RNG)."""
        if isinstance(action, str):
            if action not in MACRO_ACTIONS[1:]:
                raise ValueError(f"unknown tilt {action!r}: expected one of {MACRO_ACTIONS[1:]}")
            action = MACRO_ACTIONS.index(action)
        a = int(action)
        if not 1 <= a <= 4:
            raise ValueError(f"tilt action must be 1..4 (NE, NW, SW, SE), got {action!r}; "
                             "0 (random) is resolved by the caller")
        return DIAGONAL_DIRECTIONS[a - 1]

    def tilt_axis(self, direction) -> tuple[np.ndarray, float]:
        """World rotation axis (unit) and full tilt angle for ``(d_row, d_col)``."""
        dr, dc = direction
        h = self.diagonal_ratio if dr != 0 and dc != 0 else 1.0
        down_board = np.array([h * float(dc), float(-dr), 0.0])
        norm = float(np.linalg.norm(down_board))
        if norm == 0:
            raise ValueError("direction (0, 0) tilts nothing")
        down = self.level_pose.rotation @ (down_board / norm)
        axis = np.cross([0.0, 0.0, 1.0], down)
        return axis / np.linalg.norm(axis), self.tilt_rad * norm

    def board_pose(self, direction, angle: float | None = None) -> pin.SE3:
        """Board-centre pose tilted towards ``direction`` (``None``: level), centre unchanged."""
        if direction is None:
            return self.level_pose
        axis, full = self.tilt_axis(direction)
        a = full if angle is None else float(angle)
        return pin.SE3(pin.exp3(axis * a) @ self.level_pose.rotation, self.level_pose.translation.copy())

    # ------------------------------------------------------------ trajectories
    def tilt_trajectory(self, direction) -> JointTrajectory:
        """Level -> tilted towards ``direction``; `level_trajectory` is its reverse."""
        key = tuple(int(v) for v in direction)
        if key not in self._cache:
            _, full = self.tilt_axis(key)
            angles = np.linspace(0.0, full, self.n_waypoints)
            qs = [self.q_level]
            q = self.q_level
            for a in angles[1:]:
                res = self.kin.ik(self.board_pose(key, a), q, BOARD_FRAME, margin=self.margin)
                if not res.success:
                    raise RuntimeError(f"IK failed for tilt {key} at {math.degrees(a):.2f} deg "
                                       f"(errors {res.position_error:.2e} m, {res.rotation_error:.2e} rad)")
                q = res.q
                qs.append(q)
            self._cache[key] = (angles, np.array(qs))
        angles, qs = self._cache[key]
        return JointTrajectory(self.move_time, angles, qs, key)

    def level_trajectory(self, direction) -> JointTrajectory:
        t = self.tilt_trajectory(direction)
        return JointTrajectory(t.duration, t.angles, t.waypoints, t.direction, reverse=True)
