"""Learners that carry knowledge from maze to maze: the thesis's train-on-20, solve-unseen protocol.

The thesis trained the iCub on 20 mazes "labelled with the best path" and tested
it on mazes it had never seen (seeds/001, ch. 5.2). Every learner here is fit
on the train set of a `robomaze.maze.split.Split` and then acts, without any
further learning and without the maze's model, on the split's unseen test mazes:

* ``imitation`` -- supervised, the thesis's route: scikit-learn
  ``HistGradientBoostingClassifier`` on *local* features of a cell (the 7x7 wall
  window around the ball, the goal's cell in that window, the goal's direction
  and distance), fit to the value-iteration labels of every free cell of every
  train maze. Local, so it runs on any maze size; it cannot plan beyond its
  window, which the results show.
* ``linear-q`` -- linear function approximation, as the suite's Swingy learner:
  one scikit-learn ``SGDRegressor`` (``partial_fit``) per tilt on the 5x5 wall
  window, the goal's direction and the goal's cell in the window; trained by
  Q-learning (minibatches of replayed transitions, epsilon-greedy) on episodes
  of the train mazes played through the env.
* ``vin`` -- a value-iteration network (`robomaze.agents.generalise_vin`, torch).
* ``ppo`` -- stable-baselines3 PPO with a small CNN on ``obs_mode="grid"``
  (`robomaze.agents.generalise_ppo`).

The labels (`vi_labels`) are the optimal actions of the exact tilt MDP with
action 0 (the random axis tilt) in it: for every cell that reaches the goal
almost surely, every action whose expected number of tilts to the goal
(`robomaze.maze.tilt.expected_moves`, one tilt plus the expected optimum after
it) ties the optimum. Action 0 cannot be left out: on the generator's hard
mazes (the envs' default, `robomaze.maze.generate`) no start reaches its goal by
diagonal tilts alone (25 of 25 test mazes checked), so a learner over the four
diagonals solves none of them.

Acting: a learner scores the five actions (the random tilt and the four
diagonals: TiltMaze-v0's action space) at every cell of a maze from what the
agent observes (walls, goal, start; `grid_of`), once per episode, as logits;
the policy then acts at the ball's cell without memory (`TablePolicy`), within
the env's per-maze step limit (3x the optimal expected tilts,
`robomaze.maze.tilt.step_limit`), in two modes measured on the same mazes:
``sample`` (an action drawn from softmax(logits): the learner's own action
distribution; the headline ``test_solve_rate``) and ``greedy`` (the best action;
``test_greedy_solve_rate``: a policy that sends the ball round a loop fails).
Read ``test_optimal_rate`` (solved in at most the optimal expected number of
tilts, rounded up) and ``test_moves_over_optimal`` beside the solve rate.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from robomaze.agents.maze import run_episode, summarize
from robomaze.maze import ACTION_NAMES, Maze
from robomaze.maze.grid_obs import GRID_CHANNELS, grid_array, reduce_blocks
from robomaze.maze.split import Split, walls_hash
from robomaze.maze.tilt import almost_sure_states, expected_moves_model, tilt_model

# The actions the learners score: TiltMaze-v0's whole (diagonal) action set, action 0 first.
ACT_NAMES = ("random", "NE", "NW", "SW", "SE")
N_ACT = len(ACT_NAMES)
LEARNERS = ("imitation", "linear-q", "vin", "ppo")
DEFAULT_TRAIN_MAZES = 20  # the thesis's protocol
DEFAULT_TEST_MAZES = 1000


def _one_thread():
    """OpenMP / BLAS on one thread: scikit-learn's default of every core thrashes on a shared machine
    (HistGradientBoosting ran 100x slower under load)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1)


def policy_actions() -> np.ndarray:
    """Env action id of each scored action (looked up by name, so a renumbered action space follows)."""
    return np.array([ACTION_NAMES.index(n) for n in ACT_NAMES])


# ----------------------------------------------------------------- labels
def q_values(maze: Maze) -> tuple[np.ndarray, np.ndarray]:
    """``(q (5, H, W), mask (H, W))``: expected tilts to the goal after each action of
    `ACT_NAMES` and acting optimally from then on (inf where the action may leave the
    cells that reach the goal almost surely); ``mask`` marks the cells that have a
    label (free, not the goal, the goal reached almost surely)."""
    model = tilt_model(maze)  # the diagonal action set: actions 0..4, in ACTION_NAMES order
    value = expected_moves_model(model)
    ok, allowed = almost_sure_states(model)
    vs = np.where(np.isfinite(value), value, 0.0)
    q = np.where(allowed, 1.0 + (model.prob * vs[model.succ]).sum(axis=2), np.inf)  # (S, 5)
    order = [ACTION_NAMES.index(n) for n in ACT_NAMES]
    out = np.full((N_ACT,) + maze.shape, np.inf)
    rr, cc = model.cells[:, 0], model.cells[:, 1]
    out[:, rr, cc] = q[:, order].T
    mask = np.zeros(maze.shape, dtype=bool)
    mask[rr, cc] = ok & ~model.terminal
    return out, mask


def vi_labels(maze: Maze) -> tuple[np.ndarray, np.ndarray]:
    """``(labels (5, H, W) bool, mask (H, W) bool)``: the optimal actions at every labelled cell
    (every action within 1e-6 relative of the fewest expected tilts; ties all kept)."""
    q, mask = q_values(maze)
    return optimal_actions(q, mask), mask


def optimal_actions(q: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The labels of `vi_labels` from `q_values`' output."""
    best = q.min(axis=0)
    return (q <= best + 1e-6 * np.maximum(1.0, best)) & mask[None]


# ----------------------------------------------------------------- features
def window_features(walls: np.ndarray, goal, radius: int) -> np.ndarray:
    """Local features of every cell, shape (H, W, F): walls and goal in a (2r+1)^2 window,
    the goal's direction (signs) and offset / size. Outside the grid counts as wall."""
    walls = np.asarray(walls, dtype=bool)
    h, w = walls.shape
    k = 2 * radius + 1
    pw = np.pad(walls, radius, constant_values=True)
    wwin = np.lib.stride_tricks.sliding_window_view(pw, (k, k)).reshape(h, w, k * k)
    g = np.zeros((h + 2 * radius, w + 2 * radius), dtype=bool)
    g[goal[0] + radius, goal[1] + radius] = True
    gwin = np.lib.stride_tricks.sliding_window_view(g, (k, k)).reshape(h, w, k * k)
    rr, cc = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    dr, dc = (goal[0] - rr) / h, (goal[1] - cc) / w
    extra = np.stack([np.sign(dr), np.sign(dc), dr, dc, np.abs(dr) + np.abs(dc)], axis=-1)
    return np.concatenate([wwin, gwin, extra], axis=-1).astype(np.float32)


# ----------------------------------------------------------------- acting
def grid_of(env, obs) -> np.ndarray:
    """The ``(4, H, W)`` grid the agent sees at reset, from any world of the family.

    TiltMaze-v0: its ``obs_mode="grid"`` array, or built from its dict observation.
    IcubMaze-v0 ("vision" mode): the vision pipeline's wall grid and readings
    (`robomaze.maze.grid_obs.grid_from_reading` is the same thing at another block size).
    BallMaze-v0 (state observation, which carries no walls): the board's layout,
    the grid the thesis extracted offline, as BallMaze's planners get it.
    The start channel is the ball's cell at reset.
    """
    if isinstance(obs, np.ndarray):
        if obs.ndim != 3 or obs.shape[0] != len(GRID_CHANNELS) or obs.max(initial=0) > 1:
            raise ValueError(f"this world's observation cannot provide a maze grid: expected a "
                             f"({len(GRID_CHANNELS)}, H, W) 0/1 grid, got an array of shape {obs.shape} "
                             f"(a camera frame? use the world's 'vision' or 'state' observation mode)")
        return obs
    if not isinstance(obs, dict) or "ball" not in obs or "goal" not in obs:
        raise ValueError("this world's observation cannot provide a maze grid: it needs the ball and "
                         "goal cells (use a 'state' or 'vision' observation mode)")
    if "walls" in obs:
        # The eye reads at its own grid (32 for any maze); ball and goal are given on the
        # planning grid, which is the reading reduced by the block size vision inferred.
        walls = reduce_blocks(obs["walls"], int(obs.get("block", 1)))
    else:
        maze = getattr(env.unwrapped, "maze", None)
        if maze is None:
            raise ValueError("this world's observation carries no walls and it exposes no maze layout")
        walls = maze.walls
    ball = tuple(int(v) for v in obs["ball"])
    return grid_array(walls, ball, tuple(int(v) for v in obs["goal"]), ball)


def grids_of_mazes(mazes: list[Maze]) -> np.ndarray:
    """``(B, 4, H, W)``: what TiltMaze's grid observation shows at reset of each maze."""
    return np.stack([grid_array(m.walls, m.start, m.goal, m.start) for m in mazes])


MODES = ("sample", "greedy")


class TablePolicy:
    """Acts on a learner's logits at the ball's cell, without memory.

    ``"sample"``: a tilt drawn from softmax(logits) (the learner's own action
    distribution); ``"greedy"``: the best-scored tilt, so a policy that sends the
    ball round a loop fails the maze.
    """

    def __init__(self, scores: np.ndarray, mode: str = "sample", rng: np.random.Generator | None = None):
        if mode not in MODES:
            raise ValueError(f"unknown policy mode {mode!r}: expected one of {MODES}")
        z = np.asarray(scores, dtype=float)
        self.best = np.argmax(z, axis=0)  # (H, W), first of ties
        p = np.exp(z - z.max(axis=0, keepdims=True))
        self.cdf = np.cumsum(p / p.sum(axis=0, keepdims=True), axis=0)
        self.mode, self.rng = mode, rng if rng is not None else np.random.default_rng(0)
        self.actions = policy_actions()

    def __call__(self, obs, info=None) -> int:
        if isinstance(obs, np.ndarray):
            r, c = np.unravel_index(int(np.argmax(obs[1])), obs.shape[1:])
        else:
            r, c = (int(v) for v in obs["ball"])
        if self.mode == "greedy":
            return int(self.actions[self.best[r, c]])
        k = min(int(np.searchsorted(self.cdf[:, r, c], self.rng.random(), side="right")), N_ACT - 1)
        return int(self.actions[k])


class _EpisodePolicy:
    """Builds its `TablePolicy` at the first call, from the reset observation: the agent
    scores the maze it sees. ``expected`` (a precomputed grid and its scores, batched for
    speed) is used only when the observed grid equals it."""

    def __init__(self, learner, env, expected=None, mode: str = "sample", rng=None):
        self.learner, self.env, self.expected, self.table = learner, env, expected, None
        self.mode, self.rng = mode, rng

    def __call__(self, obs, info):
        if self.table is None:
            grid = grid_of(self.env, obs)
            if self.expected is not None and np.array_equal(self.expected[0], grid):
                scores = self.expected[1]
            else:
                scores = self.learner.scores(grid[None])[0]
            self.table = TablePolicy(scores, self.mode, self.rng)
        return self.table(obs, info)


def evaluate_mazes(env_id: str, learner, mazes: list[Maze], *, seed: int = 0, env_kwargs: dict | None = None,
                   batch: int = 256, modes: tuple[str, ...] = ("sample",)) -> tuple[dict, list[dict]] | dict:
    """Run ``learner`` (``.scores(grids) -> logits (B, 4, H, W)``, or ``"random"``) on each maze
    through the env; returns (`robomaze.agents.maze.summarize` keys, per-maze rows), or with
    several ``modes`` ({mode: (summary, rows)}), every mode on the same scores."""
    if not mazes:
        raise ValueError("no mazes to evaluate on")
    bad = [m for m in modes if m not in MODES]
    if bad or not modes:
        raise ValueError(f"unknown policy mode(s) {bad}: expected some of {MODES}")
    env = gym.make(env_id, **dict(env_kwargs or {}, layout=mazes[0]))
    out = {}
    precompute = env_id == "robomaze/TiltMaze-v0" and learner != "random"
    cache: dict[int, tuple] = {}
    for mode in modes if learner != "random" else modes[:1]:
        t0 = time.perf_counter()
        rows = []
        for i, m in enumerate(mazes):
            rng = np.random.default_rng([int(seed), i])
            if precompute and i % batch == 0 and i not in cache:
                g = grids_of_mazes(mazes[i:i + batch])
                cache[i] = (g, learner.scores(g))
            if learner == "random":  # the floor: uniform over the four tilts
                acts = policy_actions()
                policy = (lambda rng_: (lambda obs, info: int(rng_.choice(acts))))(rng)
            else:
                exp = None
                if precompute:
                    g, sc = cache[i - i % batch]
                    exp = (g[i % batch], sc[i % batch])
                policy = _EpisodePolicy(learner, env, exp, mode, rng)
            row = run_episode(env, policy, seed=int(seed) * 1_000_003 + i, options={"layout": m})
            row["index"] = i
            rows.append(row)
        out[mode] = (summarize(rows, wall_time_s=time.perf_counter() - t0), rows)
    env.close()
    return out[modes[0]] if len(modes) == 1 or learner == "random" else out


# ----------------------------------------------------------------- the protocol
def _optimal_rate(rows: list[dict]) -> float | None:
    """Fraction of solvable mazes solved within the optimal policy's expected number of tilts
    (rounded up: the optimum is an expectation over action 0's draws)."""
    ok = [r for r in rows if r["solvable"]]
    return sum(bool(r["solved"]) and r["moves"] <= np.ceil(r["optimal_moves"] - 1e-9)
               for r in ok) / len(ok) if ok else None


def protocol_runner(name: str, fit, *, budget_unit: str, default_budget: int):
    """A catalog runner: split -> ``fit(train_mazes, budget=, seed=, **hp)`` -> evaluate.

    Hyperparameters of the protocol: ``train_mazes`` (20, the thesis's N),
    ``test_mazes`` (1000), ``size`` (16: test mazes), ``train_size`` (the test size:
    train mazes), ``gen_kwargs`` (the generator's difficulty; `robomaze.maze.split`),
    ``train_eval_mazes`` (200: train mazes replayed for ``train_solve_rate``),
    ``env_kwargs``; the rest go to the learner.
    """

    def run(env_id: str, *, seed: int, budget: int | None = None, train_mazes: int = DEFAULT_TRAIN_MAZES,
            test_mazes: int = DEFAULT_TEST_MAZES, size: int = 16, train_size: int | None = None,
            gen_kwargs: dict | None = None, train_eval_mazes: int = 200, env_kwargs: dict | None = None,
            **hp) -> dict:
        if int(train_mazes) < 1:
            raise ValueError(f"train_mazes must be >= 1 (the learner needs mazes to learn from), got {train_mazes}")
        if int(train_eval_mazes) < 1:
            raise ValueError(f"train_eval_mazes must be >= 1, got {train_eval_mazes}")
        b = default_budget if budget is None else int(budget)
        if b < 1:
            raise ValueError(f"budget must be >= 1 {budget_unit}, got {b}")
        gk = dict(gen_kwargs or {})
        train_split = Split(seed=seed, n_train=int(train_mazes), n_test=int(test_mazes),
                            size=int(train_size or size), gen_kwargs=gk)
        test_split = train_split if train_size in (None, size) else Split(
            seed=seed, n_train=int(train_mazes), n_test=int(test_mazes), size=int(size), gen_kwargs=gk)
        train = train_split.train()
        test = test_split.test(exclude={walls_hash(m) for m in train})
        t0 = time.perf_counter()
        learner = fit(train, budget=b, seed=int(seed), **hp)
        train_wall_s = time.perf_counter() - t0
        # Train-set replay runs in the train mazes' size (TiltMaze takes any layout).
        tr_env_id = "robomaze/TiltMaze-v0" if env_id != "robomaze/TiltMaze-v0" else env_id
        tr_kwargs = env_kwargs if tr_env_id == env_id else None
        tr, _ = evaluate_mazes(tr_env_id, learner, train[: int(train_eval_mazes)], seed=seed, env_kwargs=tr_kwargs)
        both = evaluate_mazes(env_id, learner, test, seed=seed, env_kwargs=env_kwargs, modes=MODES)
        (te, te_rows), (gr, gr_rows) = both["sample"], both["greedy"]
        metrics = {
            "train_mazes": int(train_mazes),
            "test_mazes": len(test),
            "train_solve_rate": tr["solve_rate"],
            "test_solve_rate": te["solve_rate"],
            "generalisation_gap": (tr["solve_rate"] - te["solve_rate"]
                                   if tr["solve_rate"] is not None and te["solve_rate"] is not None else None),
            "test_moves_over_optimal": te["moves_over_optimal"],
            "test_optimal_rate": _optimal_rate(te_rows),
            "test_greedy_solve_rate": gr["solve_rate"],
            "test_greedy_optimal_rate": _optimal_rate(gr_rows),
            "train_wall_s": round(train_wall_s, 3),
            "train_eval_mazes": tr["n"],
            "train_size": int(train_size or size),
            "test_size": int(size),
            # The leaderboard's keys, on the unseen test mazes.
            "solve_rate": te["solve_rate"],
            "mean_return": te["mean_return"],
            "moves_over_optimal": te["moves_over_optimal"],
            "eval_wall_s": round(te["wall_time_s"] + gr["wall_time_s"] + tr["wall_time_s"], 3),
        } | {k: te[k] for k in ("sim_time_s", "vision_failures", "mdp_agreement") if k in te}
        split = train_split.record()
        if test_split is not train_split:
            split["test"] = test_split.record()
        return {"metrics": metrics, "budget": b, "budget_unit": budget_unit, "split": split}

    run.__name__ = f"run_{name.replace('-', '_')}"
    run.__doc__ = f"Train {name} on the split's train mazes, then act on its unseen test mazes."
    return run


# ----------------------------------------------------------------- imitation
class ImitationLearner:
    """HistGradientBoosting on local features -> a score per tilt (predicted probability)."""

    radius = 3

    def __init__(self, clf):
        self.clf = clf

    def scores(self, grids: np.ndarray) -> np.ndarray:
        b, _, h, w = grids.shape
        feats = np.stack([window_features(g[0].astype(bool), _goal_of(g), self.radius) for g in grids])
        with _one_thread():
            proba = self.clf.predict_proba(feats.reshape(-1, feats.shape[-1]))
        out = np.zeros((b * h * w, N_ACT))
        out[:, self.clf.classes_] = proba
        return np.log(out + 1e-9).reshape(b, h, w, N_ACT).transpose(0, 3, 1, 2)  # log-probabilities


def _cell_of(grid: np.ndarray, channel: int) -> tuple[int, int]:
    r, c = np.unravel_index(int(np.argmax(grid[channel])), grid.shape[1:])
    return int(r), int(c)


def _goal_of(grid: np.ndarray) -> tuple[int, int]:
    return _cell_of(grid, 2)


def labelled_cells(mazes: list[Maze], radius: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(X, y, weight): one row per (labelled cell, optimal tilt), weight 1 / number of optimal tilts."""
    xs, ys, ws = [], [], []
    for m in mazes:
        labels, mask = vi_labels(m)
        f = window_features(m.walls, m.goal, radius)
        n_opt = labels.sum(axis=0)
        for d in range(N_ACT):
            sel = labels[d] & mask
            xs.append(f[sel])
            ys.append(np.full(int(sel.sum()), d))
            ws.append(1.0 / n_opt[sel])
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(ws)


def fit_imitation(train: list[Maze], *, budget: int, seed: int, learning_rate: float = 0.1,
                  max_leaf_nodes: int = 63) -> ImitationLearner:
    """``budget`` = boosting iterations."""
    from sklearn.ensemble import HistGradientBoostingClassifier

    x, y, w = labelled_cells(train, ImitationLearner.radius)
    clf = HistGradientBoostingClassifier(max_iter=int(budget), learning_rate=learning_rate,
                                         max_leaf_nodes=max_leaf_nodes, early_stopping=False,
                                         random_state=seed)
    with _one_thread():
        clf.fit(x, y, sample_weight=w)
    return ImitationLearner(clf)


run_imitation = protocol_runner("imitation", fit_imitation, budget_unit="boosting iterations", default_budget=200)


# ----------------------------------------------------------------- linear Q
class LinearQLearner:
    """Q(s, a) = w_a . phi(s) + c_a, one ``SGDRegressor`` per tilt (scikit-learn ``partial_fit``);
    logits Q / ``temperature`` (a Boltzmann policy when sampled)."""

    radius = 2

    def __init__(self, regs, temperature: float = 0.02):
        self.regs, self.temperature = regs, float(temperature)

    def q_table(self, feats: np.ndarray) -> np.ndarray:
        flat = feats.reshape(-1, feats.shape[-1])
        return np.stack([r.predict(flat) for r in self.regs], axis=-1).reshape(feats.shape[:-1] + (N_ACT,))

    def scores(self, grids: np.ndarray) -> np.ndarray:
        feats = np.stack([window_features(g[0].astype(bool), _goal_of(g), self.radius) for g in grids])
        return self.q_table(feats).transpose(0, 3, 1, 2) / self.temperature


def fit_linear_q(train: list[Maze], *, budget: int, seed: int, gamma: float = 0.95, eta0: float = 0.01,
                 alpha: float = 1e-4, eps_start: float = 1.0, eps_end: float = 0.1, batch: int = 64,
                 replay: int = 20_000, temperature: float = 0.02,
                 env_id: str = "robomaze/TiltMaze-v0") -> LinearQLearner:
    """Q-learning over episodes of the train mazes played through the env; ``budget`` = env steps.

    Epsilon decays linearly from ``eps_start`` to ``eps_end`` over the budget; every
    ``batch`` steps one minibatch drawn from the last ``replay`` transitions goes through
    ``partial_fit`` with the target r + gamma max_a' Q(s', a') (r alone at capture).
    """
    from sklearn.linear_model import SGDRegressor

    rng = np.random.default_rng(seed)
    regs = [SGDRegressor(learning_rate="constant", eta0=eta0, alpha=alpha, random_state=seed + d)
            for d in range(N_ACT)]
    if temperature <= 0:
        raise ValueError(f"temperature must be > 0, got {temperature}")
    learner = LinearQLearner(regs, temperature)
    feats = {}
    env = gym.make(env_id, layout=train[0])
    actions = policy_actions()
    n_f = window_features(train[0].walls, train[0].goal, LinearQLearner.radius).shape[-1]
    for r in regs:  # start from Q = 0
        r.partial_fit(np.zeros((1, n_f)), [0.0])
    buf_s = np.zeros((replay, n_f))
    buf_s2 = np.zeros((replay, n_f))
    buf_a = np.zeros(replay, np.int64)
    buf_r = np.zeros(replay)
    buf_done = np.zeros(replay, bool)
    n = 0
    steps = 0
    while steps < budget:
        i = int(rng.integers(len(train)))
        m = train[i]
        if i not in feats:
            feats[i] = window_features(m.walls, m.goal, LinearQLearner.radius)
        f = feats[i]
        obs, info = env.reset(seed=int(rng.integers(2**31 - 1)), options={"layout": m})
        done = False
        while not done and steps < budget:
            cell = tuple(int(v) for v in obs["ball"])
            eps = eps_start + (eps_end - eps_start) * steps / budget
            if rng.random() < eps:
                d = int(rng.integers(N_ACT))
            else:
                d = int(np.argmax(learner.q_table(f[cell][None])[0]))
            obs, rew, term, trunc, info = env.step(int(actions[d]))
            cell2 = tuple(int(v) for v in obs["ball"])
            j = n % replay
            buf_s[j], buf_s2[j], buf_a[j], buf_r[j], buf_done[j] = f[cell], f[cell2], d, rew, term
            n += 1
            steps += 1
            done = term or trunc
            if n >= batch and steps % batch == 0:
                idx = rng.integers(min(n, replay), size=batch)
                q2 = learner.q_table(buf_s2[idx]).max(axis=1)
                target = buf_r[idx] + np.where(buf_done[idx], 0.0, gamma * q2)
                for d2 in range(N_ACT):
                    sel = buf_a[idx] == d2
                    if sel.any():
                        regs[d2].partial_fit(buf_s[idx][sel], target[sel])
    env.close()
    return learner


run_linear_q = protocol_runner("linear-q", fit_linear_q, budget_unit="env steps (tilts)", default_budget=100_000)


# ----------------------------------------------------------------- references on the same split
class OracleValueIteration:
    """The per-maze planner on the same mazes: scores = minus 10x the expected tilts left after
    each action (`q_values`), from the exact tilt model of the maze it sees. An oracle (it is
    handed the model), the reference, never a learner."""

    oracle = True

    def scores(self, grids: np.ndarray) -> np.ndarray:
        out = []
        for g in grids:
            q, _ = q_values(Maze(g[0].astype(bool), _cell_of(g, 3), _goal_of(g)))
            out.append(-10.0 * q)  # sampled, still all but greedy
        return np.nan_to_num(np.stack(out), neginf=-1e9)


def uses_train_mazes(agent: str) -> bool:
    """Whether ``agent`` on a maze env learns across mazes (takes ``train_mazes``)."""
    return agent in LEARNERS


