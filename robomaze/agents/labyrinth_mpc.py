"""``mpc`` on `robomaze/Labyrinth-v0`: a cross-entropy-method MPC over the nominal rolling-ball model.

What it knows, and what it does not:

* The board's layout as a camera shows it: wall cells, hole cells and the
  drawn waypoint path (``env.unwrapped.maze``, ``.holes``,
  ``.tracker.points``), read once per episode.
* The *nominal* model of `robomaze.agents.labyrinth_model` (a point ball, a
  fitted servo, walls as boxes), never the episode's MuJoCo world. The servo
  target is the agent's own integral of the tilt rates it sent (the env's
  integration and end stops, replayed); the servo's angular velocity, not
  observed, is the model's prediction from the last observed tilt.
* Its state each step is the observation: ``ball_xy``, ``ball_vel``, ``tilt``.

Each control step samples ``samples`` tilt-rate sequences over ``horizon``
control steps around the last plan (shifted by one step), rolls them out in
the model (``substeps`` steps per control step) and refits a Gaussian to the
``elites`` cheapest, ``iterations`` times; the first action of the best
sequence is sent. Cost of a rollout (`rollout_costs`): minus its arc-length
progress along the path at the horizon (cells), ``w_dev`` times the squared
distance from the path (cells^2) per step, ``w_hole`` per step inside a hole's
capture disc widened by ``hole_margin`` cells plus ``margin_growth`` cells per
step along the horizon (the model's error grows); a rollout that enters the goal
cell stops there and earns the whole path plus a cell per step left.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from robomaze.agents.labyrinth_model import NominalBoard, rollout_costs

# Hyperparameters (chosen by hand on training mazes, reset seeds 0..9; never on evaluation mazes).
# On training seeds 0..9: 9/10 completed (median 2.9 s; path-pd 5.1 s); a wider or faster-growing hole
# margin stalled the ball, a narrower one fell more often.
MPC_PARAMS = {"horizon": 12, "samples": 128, "elites": 8, "iterations": 3, "substeps": 4, "sigma": 0.6,
              "w_dev": 4.0, "w_hole": 200.0, "hole_margin": 0.2, "margin_growth": 0.03, "window": 24}


def mpc_policy(env, *, seed: int = 0, **overrides) -> Callable:
    """The CEM MPC's policy for the episode ``env`` was just reset to (module docstring)."""
    unknown = set(overrides) - set(MPC_PARAMS)
    if unknown:
        raise ValueError(f"unknown mpc parameter(s) {sorted(unknown)}: expected some of {sorted(MPC_PARAMS)}")
    p = {**MPC_PARAMS, **overrides}
    H, N, E, iters, sub = (int(p[k]) for k in ("horizon", "samples", "elites", "iterations", "substeps"))
    if not (H >= 1 and N >= 2 and 1 <= E <= N and iters >= 1 and sub >= 1):
        raise ValueError(f"mpc needs horizon >= 1, samples >= 2, 1 <= elites <= samples, iterations >= 1, "
                         f"substeps >= 1; got {p}")
    u = env.unwrapped
    geo, maze = u.world.geo, u.maze
    cell, lim = geo.cell, u.world.tilt_limit
    rate_step = u.max_tilt_rate * u.dt  # rad per control step at |action| = 1
    model = NominalBoard.of_env(env, substeps=sub)
    pts = np.ascontiguousarray(u.tracker.points, dtype=float)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    holes = np.array([geo.cell_center(c) for c in u.holes], dtype=float).reshape(-1, 2)
    hole_r = u.world.hole_radius + p["hole_margin"] * cell
    rows, cols = maze.shape
    n_seg = len(pts) - 1
    rng = np.random.default_rng(seed)
    state = {"target": np.zeros(2), "mean": np.zeros((H, 2)), "segment": 0, "tilt": None, "omega": np.zeros(2)}

    def nearest_segment(xy, lo, hi) -> int:
        a, b = pts[lo:hi], pts[lo + 1:hi + 1]
        d = b - a
        t = np.clip(((xy - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-12), 0.0, 1.0)
        return lo + int(np.argmin(np.hypot(*(a + t[:, None] * d - xy).T)))

    def act(obs, info=None):
        p0 = np.asarray(obs["ball_xy"], dtype=float)
        v0 = np.asarray(obs["ball_vel"], dtype=float)
        th = np.asarray(obs["tilt"], dtype=float)
        if state["tilt"] is not None:
            state["omega"] = model.servo_predict(state["tilt"], state["omega"], state["target"])
        state["tilt"] = th.copy()
        seg = state["segment"]
        state["segment"] = seg = nearest_segment(p0, max(0, seg - 1), min(n_seg, seg + 4))
        lo, hi = max(0, seg - 1), min(n_seg, seg + int(p["window"]))
        mean = state["mean"]
        sigma = np.full((H, 2), float(p["sigma"]))
        best, best_cost = mean.copy(), math.inf
        for _ in range(iters):
            seqs = np.clip(mean + sigma * rng.standard_normal((N, H, 2)), -1.0, 1.0)
            seqs[0] = np.clip(mean, -1.0, 1.0)  # keep the warm start among the candidates
            xy = model.simulate(seqs, p0, v0, th, state["omega"], state["target"])
            cost = rollout_costs(xy, pts, cum, lo, hi, holes, hole_r, p["margin_growth"] * cell, maze.goal[0], maze.goal[1], rows, cols,
                                 cell, float(p["w_dev"]), float(p["w_hole"]))
            order = np.argsort(cost)
            if cost[order[0]] < best_cost:
                best, best_cost = seqs[order[0]].copy(), float(cost[order[0]])
            el = seqs[order[:E]]
            mean, sigma = el.mean(axis=0), el.std(axis=0) + 0.05
        a = best[0].astype(np.float32)
        tg = state["target"]  # the env's integration: component 0 raises tilt_y, component 1 lowers tilt_x
        tg[1] = min(lim, max(-lim, tg[1] + float(a[0]) * rate_step))
        tg[0] = min(lim, max(-lim, tg[0] - float(a[1]) * rate_step))
        state["mean"] = np.concatenate([best[1:], best[-1:]])  # warm start: the plan shifted by a step
        return a

    act.model = model
    return act


def run_mpc(env_id: str, *, seed: int, budget: int | None = None, episodes: int = 5, **params) -> dict:
    """mpc (no learning; budget 0): `evaluate` with `MPC_PARAMS` (overridable)."""
    from robomaze.agents.labyrinth import evaluate

    m = evaluate(lambda env: mpc_policy(env, seed=seed, **params), env_id, seed=seed, episodes=episodes)
    return {"metrics": m, "budget": 0, "budget_unit": "env steps"}
