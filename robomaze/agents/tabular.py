"""Tabular learners of the maze thesis: value iteration, Q-learning, SARSA, smoothing.

All of them work on a `robomaze.maze.TabularModel` (exact, or estimated from
physics samples) and return a `TabularPolicy`: one action per maze cell, usable
by every env of the ball-maze family, whatever world produced the ball's cell.

Defaults follow the thesis (chapter 4): alpha = gamma = 0.99, epsilon-greedy
exploration. The thesis leaves the exploration constant unreadable in its
transcription; robomaze uses epsilon = 0.2 decayed to 0.01 (a documented choice).

Step size. alpha = 0.99 is each state-action pair's *first* step size; the n-th
update of a pair uses ``alpha / n**alpha_decay`` with ``alpha_decay = 0.7`` (a
polynomial schedule in the Robbins-Monro range (0.5, 1], Even-Dar & Mansour
2003). Why: action 0 is a random axis tilt, so the maze is a stochastic MDP, and
the hard mazes' optimum bets on that tilt. A constant step size of 0.99 makes
Q(s, 0) the last draw's outcome: one unlucky draw wipes what a lucky one
taught, the +1 of the goal never settles more than a few tilts back, and the
greedy policy ends in cycles. Measured (exact solve probability of the learned
policy within the step limit, 50 000 tilts, hard 16 x 16 mazes of the previous
generator, 3 mazes): SARSA / Q-learning 0.00 / 0.70 at constant 0.99, 0.99 /
0.99 with the schedule (the 20-maze eval had measured 0.25 / 0.70). On the
current generator, 6 mazes, 20 000 tilts: 0.83 / 0.92 constant, 1.00 / 0.99
scheduled. On a deterministic model the schedule only slows the first
back-ups. The thesis also says its learners were "modified ... to reduce the
number of iterations it takes to converge" without saying how; this is
robomaze's documented reading. ``alpha_decay=0`` is the constant step size
(the thesis's 0.99 read literally).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robomaze.maze import Maze, TabularModel


@dataclass
class TabularPolicy:
    """An action per cell (``actions[row, col]``, -1 on walls) plus its Q table.

    ``q[s, a]`` is indexed by the model's state index; ``value`` by cell.
    """

    actions: np.ndarray
    q: np.ndarray
    model: TabularModel = field(repr=False)
    info: dict = field(default_factory=dict)

    def __call__(self, cell) -> int:
        r, c = (int(v) for v in cell)
        a = int(self.actions[r, c])
        if a < 0:
            raise ValueError(f"cell {(r, c)} is a wall: the policy has no action there")
        return a

    @property
    def value(self) -> np.ndarray:
        """State values as an (H, W) array, NaN on walls."""
        v = np.full(self.actions.shape, np.nan)
        cells = self.model.cells
        v[cells[:, 0], cells[:, 1]] = self.q.max(axis=1)
        return v

    def act(self, obs) -> int:
        """Act on an env observation (a dict with a ``ball`` (row, col) entry)."""
        return self(obs["ball"])


def _policy_from_q(model: TabularModel, q: np.ndarray, info: dict, tie_tol: float = 1e-9) -> TabularPolicy:
    # Among (near-)ties prefer the lowest action id that is not the random tilt (0).
    qa = q.copy()
    qa[:, 0] -= 1e-6 * max(1.0, float(np.abs(q).max()))
    greedy = np.argmax(qa >= qa.max(axis=1, keepdims=True) - tie_tol, axis=1)
    # Where every action looks the same (a cell from which the model sees no way
    # to the goal), a fixed tilt would repeat forever if the real board put the
    # ball there; the random tilt at least shakes it loose.
    flat = (q.max(axis=1) - q.min(axis=1)) <= tie_tol
    greedy[flat] = 0
    actions = np.full(model.index.shape, -1, dtype=np.int64)
    actions[model.cells[:, 0], model.cells[:, 1]] = greedy
    return TabularPolicy(actions=actions, q=q, model=model, info=info)


def value_iteration(model: TabularModel, *, gamma: float = 0.99, tol: float = 1e-10,
                    max_iters: int = 100_000, v0: np.ndarray | None = None) -> TabularPolicy:
    """Synchronous value iteration, vectorised over states, actions and successors.

    ``v0`` warm-starts the values (a replanner's previous solution); the fixed
    point, hence the policy, does not depend on it.
    """
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"gamma must lie in (0, 1], got {gamma}")
    succ, prob, reward = model.succ, model.prob, model.reward
    cont = gamma * prob * ~model.terminal[succ]  # discounted continuation weight per successor
    expected_r = (prob * reward).sum(axis=2)
    v = np.zeros(model.n_states) if v0 is None else np.asarray(v0, dtype=float).copy()
    for it in range(1, max_iters + 1):
        q = expected_r + (cont * v[succ]).sum(axis=2)
        v_new = q.max(axis=1)
        v_new[model.terminal] = 0.0
        delta = float(np.abs(v_new - v).max())
        v = v_new
        if delta <= tol:
            break
    else:
        raise RuntimeError(f"value iteration did not converge in {max_iters} iterations (delta {delta:.3g})")
    q = expected_r + (cont * v[succ]).sum(axis=2)
    q[model.terminal] = 0.0
    return _policy_from_q(model, q, {"iterations": it, "delta": delta, "algorithm": "value-iteration"})


def _td_learn(model: TabularModel, start: int, *, on_policy: bool, episodes: int, alpha: float,
              gamma: float, epsilon: float, epsilon_min: float, max_steps: int,
              rng: np.random.Generator, q0: np.ndarray | None = None,
              step_budget: int | None = None, alpha_decay: float = 0.0) -> TabularPolicy:
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    for name, val in (("alpha", alpha), ("gamma", gamma)):
        if not 0.0 < val <= 1.0:
            raise ValueError(f"{name} must lie in (0, 1], got {val}")
    if not 0.0 <= alpha_decay <= 1.0:
        raise ValueError(f"alpha_decay must lie in [0, 1], got {alpha_decay}")
    n_s, n_a = model.n_states, model.n_actions
    q = np.zeros((n_s, n_a)) if q0 is None else q0.astype(float).copy()
    # Step size of the n-th update of a pair: alpha / n**alpha_decay (0: constant alpha).
    visits = np.zeros((n_s, n_a))
    succ, prob, reward, terminal = model.succ, model.prob, model.reward, model.terminal
    # Cumulative successor probabilities: one uniform draw picks the successor.
    cdf = np.cumsum(prob, axis=2)
    # Epsilon decays geometrically to epsilon_min: over the episodes, or, with a
    # tilt budget, over the first 70 % of the budget (then the greedy policy is
    # what gets refined).
    horizon = max(1, episodes - 1) if step_budget is None else max(1, int(0.7 * step_budget))
    decay = (epsilon_min / epsilon) ** (1.0 / horizon) if epsilon > 0 else 1.0
    eps = epsilon
    returns = np.empty(episodes)
    lengths = np.empty(episodes, dtype=np.int64)
    # Random numbers come in blocks: per-step Python work is the bottleneck here.
    block = 4096
    u = rng.random((block, 3))
    ui = 0

    def draw() -> np.ndarray:
        nonlocal u, ui
        if ui >= block:
            u = rng.random((block, 3))
            ui = 0
        ui += 1
        return u[ui - 1]

    def choose(s: int, x: float, y: float) -> int:
        if x < eps:
            return min(int(y * n_a), n_a - 1)
        row = q[s]
        best = np.flatnonzero(row == row.max())
        return int(best[min(int(y * best.size), best.size - 1)])

    total = 0
    done_eps = episodes
    for ep in range(episodes):
        if step_budget is not None and total >= step_budget:
            done_eps = ep
            break
        s = start
        x, y, _ = draw()
        a = choose(s, x, y)
        g, disc, t = 0.0, 1.0, 0
        for t in range(1, max_steps + 1):
            x, y, z = draw()
            k = min(int(np.searchsorted(cdf[s, a], z * cdf[s, a, -1], side="right")), succ.shape[2] - 1)
            s2 = int(succ[s, a, k])
            r = float(reward[s, a, k])
            g += disc * r
            disc *= gamma
            visits[s, a] += 1.0
            lr = alpha if alpha_decay == 0.0 else alpha / visits[s, a] ** alpha_decay
            if terminal[s2]:
                q[s, a] += lr * (r - q[s, a])
                break
            a2 = choose(s2, x, y)
            target = q[s2, a2] if on_policy else q[s2].max()
            q[s, a] += lr * (r + gamma * target - q[s, a])
            s, a = s2, a2
        returns[ep] = g
        lengths[ep] = t
        total += t
        eps = max(epsilon_min, eps * decay ** (t if step_budget is not None else 1))
    name = "sarsa" if on_policy else "q-learning"
    return _policy_from_q(model, q, {"algorithm": name, "episodes": done_eps, "steps": total,
                                     "returns": returns[:done_eps], "lengths": lengths[:done_eps]})


def q_learning(model: TabularModel, start: int, *, episodes: int = 2000, alpha: float = 0.99,
               gamma: float = 0.99, epsilon: float = 0.2, epsilon_min: float = 0.01, max_steps: int = 200,
               seed: int | None = 0, rng: np.random.Generator | None = None,
               step_budget: int | None = None, alpha_decay: float = 0.7) -> TabularPolicy:
    """Off-policy TD control (thesis eq. 4.1) from ``start`` on a tabular model.

    Learning stops after ``episodes`` episodes or once ``step_budget`` simulated
    tilts have been spent, whichever comes first; epsilon decays over ``episodes``
    (or 70 % of the budget). The n-th update of a pair steps ``alpha / n**alpha_decay``
    (module docstring; 0 = constant ``alpha``).
    """
    return _td_learn(model, start, on_policy=False, episodes=episodes, alpha=alpha, gamma=gamma,
                     epsilon=epsilon, epsilon_min=epsilon_min, max_steps=max_steps,
                     rng=rng if rng is not None else np.random.default_rng(seed), step_budget=step_budget,
                     alpha_decay=alpha_decay)


def sarsa(model: TabularModel, start: int, *, episodes: int = 2000, alpha: float = 0.99, gamma: float = 0.99,
          epsilon: float = 0.2, epsilon_min: float = 0.01, max_steps: int = 200, seed: int | None = 0,
          rng: np.random.Generator | None = None, step_budget: int | None = None,
          alpha_decay: float = 0.7) -> TabularPolicy:
    """On-policy TD control, SARSA (thesis eq. 4.2), epsilon-greedy; stopping as `q_learning`."""
    return _td_learn(model, start, on_policy=True, episodes=episodes, alpha=alpha, gamma=gamma,
                     epsilon=epsilon, epsilon_min=epsilon_min, max_steps=max_steps,
                     rng=rng if rng is not None else np.random.default_rng(seed), step_budget=step_budget,
                     alpha_decay=alpha_decay)


def smooth_policy(policy: TabularPolicy, *, radius: int = 1, tolerance: float = 1e-3) -> TabularPolicy:
    """The thesis's policy smoothing: filter noisy per-cell actions into control domains.

    Each free cell takes the most common action in its (2r+1)^2 free neighbourhood
    (a mode filter) *if* that action is near-optimal there, i.e. its Q value is
    within ``tolerance`` of the best; otherwise the cell keeps its own action. The
    result is a policy with larger uniform regions that is never worse by more
    than ``tolerance`` per state (so on exact models it stays optimal for
    ``tolerance`` below the smallest Q gap).
    """
    if radius < 1:
        raise ValueError(f"radius must be >= 1, got {radius}")
    acts = policy.actions
    h, w = acts.shape
    model = policy.model
    n_a = policy.q.shape[1]
    counts = np.zeros((n_a, h, w))
    pad = np.pad(acts, radius, constant_values=-1)
    for dr in range(-radius, radius + 1):
        for dc in range(-radius, radius + 1):
            win = pad[radius + dr: radius + dr + h, radius + dc: radius + dc + w]
            for a in range(n_a):
                counts[a] += win == a
    counts[0] -= 0.5  # the random tilt never wins a vote on a tie
    mode = counts.argmax(axis=0)
    cells = model.cells
    s = model.index[cells[:, 0], cells[:, 1]]
    q = policy.q
    cand = mode[cells[:, 0], cells[:, 1]]
    ok = q[s, cand] >= q[s].max(axis=1) - tolerance
    ok &= q[s].max(axis=1) - q[s].min(axis=1) > 1e-9  # cells with no preference keep the random tilt
    new = acts.copy()
    new[cells[ok, 0], cells[ok, 1]] = cand[ok]
    info = dict(policy.info, smoothed=True, changed=int((new != acts).sum()))
    return TabularPolicy(actions=new, q=q, model=model, info=info)


def rollout(policy: TabularPolicy, maze: Maze, *, max_moves: int = 200, rng: np.random.Generator | None = None
            ) -> tuple[list, bool]:
    """Follow a policy on the policy's own model from the maze start: (cells visited, reached goal)."""
    model = policy.model
    rng = rng if rng is not None else np.random.default_rng(0)
    s = model.state(maze.start)
    path = [tuple(int(v) for v in model.cells[s])]
    for _ in range(max_moves):
        s, _, done = model.sample(s, policy(model.cells[s]), rng)
        path.append(tuple(int(v) for v in model.cells[s]))
        if done:
            return path, True
    return path, False
