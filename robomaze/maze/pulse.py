"""The pulse: the wrist tilts the board briefly, then brakes the ball and levels, so it stops mid-corridor.

A sustained tilt (`robomaze.maze.physics.BallMazeWorld.macro_tilt`) lets the
ball roll until it rests against a wall, so in a one-cell corridor it passes
every side opening. A pulse tilts the board towards the move's direction along
half a sine of ``hold`` seconds (the push), then brakes: the wrist tilts the
board against the ball's velocity (``BRAKE_GAIN`` rad of tilt per m/s, at most
the push's tilt), as a person stops a rolling ball, until the ball is still
(below ``BRAKE_REST_SPEED`` for 0.1 s), and levels. The brake is needed because
the board has no viscous drag: a steel ball on a level BRIO-like board
decelerates at 8 mm/s^2 (`robomaze.maze.board`) and coasts to the next wall.
The brake reads the ball's velocity, which the state observation holds and a
tracked camera estimates (`robomaze.vision.track`); the push's servo error
(the caller's ``offset``) does not enter the brake, whose feedback corrects it.

The hold is a fixed time per board, fitted to the board by `fit_hold` so that
a ball starting at rest travels one cell (`robomaze.maze.tilt.PULSE_CELLS`,
the tilt MDP's rule); it depends on the board (its maze and cell size, which
the robot reads), never on where the ball is in an episode. `pulse_agreement`
measures how often physics ends a pulse in the cell the rule predicts.

Pure world code: no Gymnasium (DESIGN.md's import rule).
"""

from __future__ import annotations

import numpy as np

from .physics import BallMazeWorld, MacroResult
from .tilt import PULSE_CELLS, roll


PULSE_ANGLE_FRACTION = 0.5  # a pulse tilts half as far as a sustained tilt: a longer, servo-friendly pulse
# Brake: tilt (rad) against the ball's velocity per m/s of it. With the mount's
# servo (dominant lag about 40 ms) the loop's time constant is 7 / (5 g BRAKE_GAIN)
# = 0.12 s, three times the servo's lag: no overshoot.
BRAKE_GAIN = 1.2
BRAKE_REST_SPEED = 0.002  # m/s; from here the rolling resistance stops the ball within 0.3 mm


def pulse_tilt(world: BallMazeWorld, direction, *, hold: float, offset=(0.0, 0.0), on_frame=None,
               frame_dt: float = 1 / 15, check_dt: float = 0.01) -> MacroResult:
    """Push towards ``(d_row, d_col)`` by half the world's tilt along half a sine of ``hold``
    seconds, brake the ball to rest (at most ``max_wait``), level (module docstring)."""
    if not 0.0 < hold <= 2.0:
        raise ValueError(f"pulse period must lie in (0, 2] s, got {hold}")
    ts = world.model.opt.timestep
    chunk = max(1, int(round(check_dt / ts)))
    fchunk = max(1, int(round(frame_dt / (chunk * ts)))) if on_frame else 0
    t0 = world.time
    path = [world.ball_cell]
    captured = world.capture_check()
    amplitude = PULSE_ANGLE_FRACTION * world.tilt_rad
    tilt = np.clip(np.array(world.tilt_for(direction, amplitude)) + np.asarray(offset, dtype=float),
                   -world.tilt_limit, world.tilt_limit)
    ticks = 0
    need = max(1, int(round(0.1 / (chunk * ts))))
    rest_ticks = 0
    settled = False
    act = world._act
    ctrl = world.data.ctrl
    while not captured:
        t = world.time - t0
        if t < hold:
            ctrl[act] = tilt * np.sin(np.pi * t / hold)
        else:
            # Board frame: tilt_y lowers the east side (+x), tilt_x the south side (-y);
            # braking tilts downhill against the velocity.
            vx, vy = world.ball_vel
            ctrl[act[0]] = float(np.clip(BRAKE_GAIN * vy, -amplitude, amplitude))
            ctrl[act[1]] = float(np.clip(-BRAKE_GAIN * vx, -amplitude, amplitude))
        world.step(chunk)
        ticks += 1
        if fchunk and ticks % fchunk == 0:
            on_frame(world)
        cell = world.ball_cell
        if cell != path[-1]:
            path.append(cell)
        if world.capture_check():
            captured = True
            break
        t = world.time - t0
        if t > hold:
            if float(np.hypot(*world.ball_vel)) < BRAKE_REST_SPEED:
                rest_ticks += 1
                if rest_ticks >= need:
                    settled = True
                    break
            else:
                rest_ticks = 0
            if t > hold + world.max_wait:
                break
    # Level (the brake's last tilt is below BRAKE_GAIN * BRAKE_REST_SPEED = 0.14 degrees).
    ctrl[act] = 0.0
    if captured:
        settled = True
    return MacroResult(rest_cell=world.maze.goal if captured else world.ball_cell, path=path, captured=captured,
                       settled=settled, duration=world.time - t0)


def travel(world: BallMazeWorld, direction, hold: float, start_xy) -> float:
    """How far (m) one pulse from rest at ``start_xy`` moves the ball along ``direction``."""
    world.reset(ball_xy=start_xy)
    before = world.ball_xy.copy()
    pulse_tilt(world, direction, hold=hold)
    d = world.ball_xy - before
    dr, dc = direction
    # board frame: +x east (col), +y north (-row)
    return float(d[0] * dc - d[1] * dr)


_HOLDS: dict = {}


def pulse_hold(world: BallMazeWorld) -> float:
    """The pulse duration for this board: `fit_hold` on its maze, cached per layout and geometry."""
    key = (world.maze.layout_hash, round(world.geo.cell, 9), round(world.tilt_rad, 9), world.model.opt.timestep)
    if key not in _HOLDS:
        _HOLDS[key] = fit_hold(world)
    return _HOLDS[key]


FIT_FACTORS = (1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0)
FIT_SAMPLES = 24


def fit_hold(world: BallMazeWorld, *, seed: int = 0) -> float:
    """Fit the pulse's duration to the board: the rule says one cell, and the ball's
    travel depends on more than the open-board calibration sees (a ball in a one-cell
    corridor rubs along a side wall; a ball far from the mount's axis drifts with the
    servo's give). Among multiples of `calibrate_hold`'s open-board duration, pick the
    one whose pulses, from rest at the centres of ``FIT_SAMPLES`` (cell, direction)
    pairs of this maze that have a free cell ahead, most often end in the cell the
    rule predicts (ties: the shorter). Nominal board, noise-free: no episode's draw."""
    maze = world.maze
    base = calibrate_hold(world)
    rng = np.random.default_rng(seed)
    pairs = []
    for r, c in np.argwhere(~maze.walls):
        for d in ((-1, 0), (0, 1), (1, 0), (0, -1)):
            nr, nc = r + d[0], c + d[1]
            if (r, c) != maze.goal and 0 <= nr < maze.shape[0] and 0 <= nc < maze.shape[1] \
                    and not maze.walls[nr, nc]:
                pairs.append(((int(r), int(c)), d))
    if not pairs:
        return base
    pick = [pairs[i] for i in rng.choice(len(pairs), size=min(FIT_SAMPLES, len(pairs)), replace=False)]
    best, best_agree = base, -1
    for f in FIT_FACTORS:
        agree = 0
        for cell, d in pick:
            expected, _, _ = roll(maze, cell, d, PULSE_CELLS)
            world.reset(ball_xy=world.geo.cell_center(cell))
            agree += pulse_tilt(world, d, hold=base * f).rest_cell == expected
        if agree > best_agree:
            best, best_agree = base * f, agree
    world.reset()
    return best


def calibrate_hold(world: BallMazeWorld, *, cells: float = PULSE_CELLS, lo: float = 0.005, hi: float = 0.6,
                   iters: int = 12) -> float:
    """The hold (s) after which a pulse moves a ball from rest at the centre of the board's
    middle by ``cells`` cells (bisection on `travel`, along each axis direction, mean)."""
    from .layout import Maze

    geo = world.geo
    want = cells * geo.cell
    centre = np.zeros(2)
    saved = world.maze
    # Calibrate on the same board with its walls taken away (a free run), then put it back.
    h, w = saved.shape
    open_walls = np.zeros((h, w), dtype=bool)
    open_walls[0, :] = open_walls[-1, :] = open_walls[:, 0] = open_walls[:, -1] = True
    world = BallMazeWorld(Maze(open_walls, (1, 1), (h - 2, w - 2)), timestep=world.model.opt.timestep,
                          tilt_deg=float(np.degrees(world.tilt_rad)), max_wait=world.max_wait,
                          diagonal_ratio=world.diagonal_ratio, board_size=geo.cell * max(h, w) + 2 * geo.rim, rim=geo.rim,
                          ball_frac=geo.ball_radius / geo.cell)
    dirs = ((-1, 0), (0, 1), (1, 0), (0, -1))

    def mean_travel(h):
        return float(np.mean([travel(world, d, h, centre) for d in dirs]))

    if mean_travel(hi) < want:
        raise RuntimeError(f"a {hi} s pulse moves the ball less than {cells} cells on this board")
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if mean_travel(mid) < want:
            lo = mid
        else:
            hi = mid
    world.close()
    return 0.5 * (lo + hi)


def pulse_agreement(world: BallMazeWorld, hold: float, *, cells=None, seed: int = 0,
                    jitter: float = 0.0) -> dict:
    """Fraction of pulses (every free non-goal cell, or ``cells``, times the four axis
    directions, ball at rest in the cell) whose physical rest cell is the rule's."""
    from .tilt import PULSES

    maze = world.maze
    rng = np.random.default_rng(seed)
    if cells is None:
        cells = [tuple(int(v) for v in p) for p in np.argwhere(~maze.walls) if tuple(p) != maze.goal]
    n = agree = 0
    bad = []
    room = max(0.0, 0.5 * world.geo.cell - world.geo.ball_radius - 1e-4)
    for cell in cells:
        for mv in PULSES:
            expected, _, _ = roll(maze, cell, mv)
            xy = world.geo.cell_center(cell) + rng.uniform(-1, 1, 2) * min(jitter * world.geo.cell, room)
            world.reset(ball_xy=xy)
            res = pulse_tilt(world, mv.direction, hold=hold)
            n += 1
            if res.rest_cell == expected:
                agree += 1
            else:
                bad.append((cell, mv.direction, expected, res.rest_cell))
    world.reset()
    return {"n": n, "agree": agree, "fraction": agree / n if n else None, "disagreements": bad}
