"""The Swingy Monkey write-up's learners (seeds/004) and the family's evaluation.

Both learners see what the write-up's did: the four quantities (Vm, Bm, Dt, Bt)
plus the gravity inferred from the first tick, on which they do not jump
(``gravity_obs="inferred"``). They learn online through the Gymnasium API, one
game after another; ``budget`` counts games (the write-up trained 200).

* `TabularQ`: Q[g][Bm][Bt][Dt][Vm][a] on 5 bins per variable, learning rate
  a_t = b / (b + t), exploration with probability p_t = exp(-t / b) by the
  write-up's softmax (jump probability softmax(Q)[jump] / 4), greedy otherwise;
  b = 1000, gamma = 0.6 (the write-up's values); t counts ticks.
* `LinearQ`: scikit-learn ``SGDRegressor``s with ``partial_fit`` (constant SGD
  rate, the write-up's regularisation alpha = 1e-3), one per action and per
  inferred gravity, on the write-up's features Vm, Bm, Dt, Bt, (Bm - Bt)^2 and
  Vm (Bm - Bt), standardised by a ``StandardScaler`` fitted on the first ticks
  (explored as the write-up does, jumping "only often enough to offset gravity"),
  trained on minibatches replayed from recent transitions with gamma = 0.9; the
  class docstring lists each departure from the write-up and why.
* Lookahead planning (the game's ceiling and a model-based learner) is in
  `robomaze.agents.swingy_plan`.

`evaluate` plays a fixed set of greedy games per gravity on the batched env
(`SwingyMonkeyVectorEnv`) and is what every Swingy runner reports.
"""

from __future__ import annotations

import math
import time
from typing import Callable

import gymnasium as gym
import numpy as np

EVAL_GAMES = 100
EVAL_SEED = 1_000_003  # evaluation games are the same for every agent and training seed
DEFAULT_GAMES = 200  # the write-up's training budget

# Bin edges (interior; 5 bins each). Uniform bins over the game's ranges (Bm in
# [0, 343]) cannot hold a good policy: majority-voting the scripted rule of
# REFERENCES.md into uniform bins scores ~6 at g = 4, into these ~80. They
# resolve the monkey's bottom where the gaps are (gap bottoms lie in [10, 140]).
BIN_EDGES = {
    "vm": (-10.0, -4.0, 0.0, 8.0),
    "bm": (60.0, 100.0, 140.0, 180.0),
    "dt": (-160.0, -50.0, 60.0, 170.0),
    "bt": (30.0, 60.0, 90.0, 120.0),
}


def _gravity_index(g: np.ndarray) -> np.ndarray:
    """0 for gravity 1 (or not yet seen), 1 for gravity 4."""
    return (np.asarray(g) > 2.5).astype(np.intp)


# -- evaluation ------------------------------------------------------------------------------
def evaluate(policy: Callable[[np.ndarray], np.ndarray], env_id: str = "robomaze/SwingyMonkey-v0", *,
             n_games: int = EVAL_GAMES, gravities=(1, 4), seed: int = EVAL_SEED,
             gravity_obs: str = "inferred", max_ticks: int | None = None) -> dict:
    """Greedy scores of ``policy`` (``(n, d) obs -> (n,) actions``) on ``n_games`` games per gravity.

    Games run side by side in the batched env; each index plays one game. Returns
    ``{g: scores array}`` and, under ``"truncated"`` (and ``"truncated_g{g}"``), how many games hit
    the tick cap.
    """
    out: dict = {"truncated": 0}
    for i, g in enumerate(gravities):
        kwargs = {"gravity": int(g), "gravity_obs": gravity_obs}
        if max_ticks is not None:
            kwargs["max_episode_steps"] = int(max_ticks)
        venv = gym.make_vec(env_id, num_envs=n_games, vectorization_mode="vector_entry_point", **kwargs)
        obs, _ = venv.reset(seed=seed + i)
        scores = np.full(n_games, -1, np.int64)
        done = np.zeros(n_games, bool)
        while not done.all():
            obs, _, term, trunc, info = venv.step(np.asarray(policy(obs), np.int64))
            end = (term | trunc) & ~done
            scores[end] = info["score"][end]
            out["truncated"] += int((trunc & end).sum())
            out[f"truncated_g{g}"] = out.get(f"truncated_g{g}", 0) + int((trunc & end).sum())
            done |= end
        venv.close()
        out[int(g)] = scores
    return out


def eval_report(metrics: dict, max_ticks: int | None = None) -> dict:
    """The leaderboard's ``eval_setup``, ``truncated`` and ``env_options`` of an `evaluate` run."""
    games = {k[len("eval_games_"):]: v for k, v in sorted(metrics.items()) if k.startswith("eval_games_g")}
    # The batched env's default cap is the registered id's (100 000 ticks).
    cap = gym.spec("robomaze/SwingyMonkey-v0").max_episode_steps if max_ticks is None else int(max_ticks)
    return {"eval_setup": {"games": games, "seed": EVAL_SEED, "tick_cap": cap},
            "truncated": int(metrics.get("eval_truncated", 0)),
            "env_options": {"gravity": sorted(int(g[1:]) for g in games), "gravity_obs": "inferred",
                            "max_episode_steps": cap}}


def score_metrics(result: dict, per_game: bool = False) -> dict:
    """``mean_score_g1`` / ``mean_score_g4`` (and median, max, games) from `evaluate`'s result;
    with ``per_game`` also every game's score under ``per_game`` (``{"g1": [...], "g4": [...]}``)."""
    m: dict = {}
    if per_game:
        m["per_game"] = {f"g{g}": [int(v) for v in s] for g, s in result.items() if isinstance(g, int)}
    for g, s in result.items():
        if not isinstance(g, int):
            continue
        m[f"eval_truncated_g{g}"] = int(result.get(f"truncated_g{g}", 0))
        m[f"mean_score_g{g}"] = float(np.mean(s))
        m[f"median_score_g{g}"] = float(np.median(s))
        m[f"max_score_g{g}"] = int(np.max(s))
        m[f"eval_games_g{g}"] = int(len(s))
    m["eval_truncated"] = int(result.get("truncated", 0))
    return m


# -- tabular Q -------------------------------------------------------------------------------
class TabularQ:
    """The write-up's matrix-discretisation learner (see the module docstring)."""

    def __init__(self, *, b: float = 1000.0, gamma: float = 0.6, softmax_scale: float = 0.25,
                 bins: dict | None = None, lr_clock: str = "ticks", seed: int = 0):
        if b <= 0 or not 0 <= gamma <= 1 or not 0 <= softmax_scale <= 1:
            raise ValueError(f"need b > 0, 0 <= gamma <= 1, 0 <= softmax_scale <= 1; got {b}, {gamma}, "
                             f"{softmax_scale}")
        self.b, self.gamma, self.softmax_scale = float(b), float(gamma), float(softmax_scale)
        bins = dict(BIN_EDGES if bins is None else bins)
        if set(bins) != set(BIN_EDGES):
            raise ValueError(f"bins must give edges for {sorted(BIN_EDGES)}, got {sorted(bins)}")
        self.edges = {k: np.asarray(v, float) for k, v in bins.items()}
        shape = (2,) + tuple(len(self.edges[k]) + 1 for k in ("bm", "bt", "dt", "vm")) + (2,)
        if lr_clock not in ("ticks", "visits"):
            raise ValueError(f"lr_clock must be 'ticks' (t = ticks played) or 'visits' (t = visits of "
                             f"that state-action), got {lr_clock!r}")
        self.lr_clock = lr_clock
        self.q = np.zeros(shape)
        self.visits = np.zeros(shape, np.int64)
        self.t = 0
        self.rng = np.random.default_rng(seed)

    def index(self, obs: np.ndarray) -> tuple:
        """Table index (g, Bm, Bt, Dt, Vm) of one observation or a batch (arrays per axis)."""
        obs = np.asarray(obs)
        e = self.edges
        return (_gravity_index(obs[..., 4]), np.searchsorted(e["bm"], obs[..., 1]),
                np.searchsorted(e["bt"], obs[..., 3]), np.searchsorted(e["dt"], obs[..., 2]),
                np.searchsorted(e["vm"], obs[..., 0]))

    def greedy(self, obs: np.ndarray) -> np.ndarray:
        q = self.q[self.index(obs)]
        return (q[..., 1] > q[..., 0]).astype(np.int64)

    def act(self, obs: np.ndarray, first_tick: bool) -> int:
        if first_tick:  # no jump on the first tick, so the next tick shows the gravity
            return 0
        q = self.q[self.index(obs)]
        if self.rng.random() < math.exp(-self.t / self.b):
            z = q - q.max()
            p_jump = math.exp(z[1]) / (math.exp(z[0]) + math.exp(z[1])) * self.softmax_scale
            return int(self.rng.random() < p_jump)
        return int(q[1] > q[0])

    def update(self, obs, action, reward, next_obs, terminal) -> None:
        i = self.index(obs) + (action,)
        a_t = self.b / (self.b + (self.t if self.lr_clock == "ticks" else self.visits[i]))
        self.visits[i] += 1
        target = reward if terminal else reward + self.gamma * self.q[self.index(next_obs)].max()
        self.q[i] = (1 - a_t) * self.q[i] + a_t * target
        self.t += 1


# -- linear Q (scikit-learn SGD) -----------------------------------------------------------
def linear_features(obs: np.ndarray) -> np.ndarray:
    """The write-up's features (Vm, Bm, Dt, Bt, (Bm - Bt)^2, Vm (Bm - Bt)), unscaled; one row per
    observation (gravity is not a feature: it picks the regressor)."""
    obs = np.atleast_2d(np.asarray(obs, float))
    rel = obs[:, 1] - obs[:, 3]
    return np.column_stack([obs[:, 0], obs[:, 1], obs[:, 2], obs[:, 3], rel * rel, obs[:, 0] * rel])


N_LINEAR_FEATURES = 6


class LinearQ:
    """The write-up's linear function approximation learner, made robust across seeds.

    Q(s, a) = w_{g,a} . z(s) + c_{g,a}: one scikit-learn ``SGDRegressor`` (``partial_fit``,
    constant step ``eta0``, the write-up's L2 ``alpha`` = 1e-3) per action and per inferred
    gravity (``per_gravity``; otherwise one per action), on the write-up's six features
    standardised by a ``StandardScaler`` fitted once on the first ``warmup`` ticks. Those
    ticks explore as the write-up does (jump with probability ``explore_jump``, "only often
    enough to offset gravity") and learn nothing; after them the learner explores with
    probability p_t = exp(-(t - warmup) / b) and otherwise acts greedily. Every
    ``fit_every`` ticks one minibatch of ``batch`` transitions drawn from the last
    ``replay`` goes through ``partial_fit`` with the Q-learning target
    r + gamma max_a' Q(s', a') (r alone at a game's end). With ``average`` = N the regressors
    are averaged SGD (scikit-learn's ``average``): ``coef_``, which acts and bootstraps, is the
    mean of the SGD iterates after the first N updates, not the last iterate.

    Departures from the write-up (its settings: ``gamma`` = 0.1, no scaler, no replay,
    one regressor per action, target blended as (1 - a_t) Q + a_t target with
    a_t = b / (b + t)): with gamma = 0.1 a crash is felt one tick ahead at most, and
    raw features (positions in hundreds, (Bm - Bt)^2 in tens of thousands) make a
    constant SGD step either unstable or too slow for some of them; one transition per
    update, in order, makes the fit chase the latest game; and the last iterate of a
    constant SGD step wanders, so which policy a seed ended with was luck (averaging). Before these changes
    three seeds in five never learned (envs/swingy/study.md, linear 200 games).
    The blend is dropped because the regressor's constant step already averages the
    targets, and a blend whose a_t decays with t in ticks stops learning after a
    few thousand ticks.
    """

    def __init__(self, *, alpha: float = 1e-3, b: float = 1000.0, gamma: float = 0.9, eta0: float = 1e-2,
                 explore_jump: float = 0.1, warmup: int = 2000, replay: int = 20_000, batch: int = 32,
                 fit_every: int = 1, per_gravity: bool = True, average: int = 10_000, seed: int = 0):
        from sklearn.linear_model import SGDRegressor
        from sklearn.preprocessing import StandardScaler

        if b <= 0 or not 0 <= gamma < 1 or eta0 <= 0 or not 0 <= explore_jump <= 1:
            raise ValueError(f"need b > 0, 0 <= gamma < 1, eta0 > 0, 0 <= explore_jump <= 1; got {b}, "
                             f"{gamma}, {eta0}, {explore_jump}")
        if average < 0:
            raise ValueError(f"need average >= 0 (0: no averaging), got {average}")
        if warmup < 2 or replay < batch or batch < 1 or fit_every < 1:
            raise ValueError(f"need warmup >= 2, replay >= batch >= 1, fit_every >= 1; got {warmup}, {replay}, "
                             f"{batch}, {fit_every}")
        self.b, self.gamma, self.explore_jump = float(b), float(gamma), float(explore_jump)
        self.warmup, self.replay, self.batch, self.fit_every = int(warmup), int(replay), int(batch), int(fit_every)
        self.per_gravity = bool(per_gravity)
        ng = 2 if self.per_gravity else 1
        self.models = [[SGDRegressor(alpha=alpha, learning_rate="constant", eta0=eta0,
                                     average=int(average) if average > 0 else False,
                                     random_state=seed + 2 * gi + a) for a in (0, 1)] for gi in range(ng)]
        self.scaler = StandardScaler()
        self.scaled = False
        self.coef = np.zeros((ng, 2, N_LINEAR_FEATURES))
        self.intercept = np.zeros((ng, 2))
        d = N_LINEAR_FEATURES
        self._s, self._s2 = np.zeros((self.replay, d)), np.zeros((self.replay, d))
        self._a = np.zeros(self.replay, np.intp)
        self._r = np.zeros(self.replay)
        self._term = np.zeros(self.replay, bool)
        self._g, self._g2 = np.zeros(self.replay, np.intp), np.zeros(self.replay, np.intp)
        self.t = 0
        self.rng = np.random.default_rng(seed)

    def _gi(self, obs: np.ndarray) -> np.ndarray:
        obs = np.atleast_2d(obs)
        return _gravity_index(obs[:, 4]) if self.per_gravity else np.zeros(len(obs), np.intp)

    def _q(self, f: np.ndarray, gi: np.ndarray) -> np.ndarray:
        """Q(s, .) from raw features ``f`` and regressor rows ``gi``, computed from ``coef_`` and
        ``intercept_`` (what ``predict`` does, without its per-call validation)."""
        z = (f - self.scaler.mean_) / self.scaler.scale_
        return np.einsum("nd,nad->na", z, self.coef[gi]) + self.intercept[gi]

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        obs = np.atleast_2d(np.asarray(obs, float))
        if not self.scaled:
            return np.zeros((len(obs), 2))
        return self._q(linear_features(obs), self._gi(obs))

    def greedy(self, obs: np.ndarray) -> np.ndarray:
        q = self.q_values(obs)
        return (q[:, 1] > q[:, 0]).astype(np.int64)

    def act(self, obs: np.ndarray, first_tick: bool) -> int:
        if first_tick:
            return 0
        if self.t < self.warmup or self.rng.random() < math.exp(-(self.t - self.warmup) / self.b):
            return int(self.rng.random() < self.explore_jump)
        q = self.q_values(obs)[0]
        return int(q[1] > q[0])

    def update(self, obs, action, reward, next_obs, terminal) -> None:
        i = self.t % self.replay
        self._s[i], self._s2[i] = linear_features(obs)[0], linear_features(next_obs)[0]
        self._a[i], self._r[i], self._term[i] = action, reward, terminal
        self._g[i], self._g2[i] = self._gi(obs)[0], self._gi(next_obs)[0]
        self.t += 1
        if self.t < self.warmup:
            return
        if not self.scaled:
            self.scaler.fit(self._s[:self.t])
            self.scaled = True
        if self.t % self.fit_every:
            return
        idx = self.rng.integers(min(self.t, self.replay), size=self.batch)
        q2 = self._q(self._s2[idx], self._g2[idx]).max(axis=1)
        y = self._r[idx] + np.where(self._term[idx], 0.0, self.gamma * q2)
        z = self.scaler.transform(self._s[idx])
        g, a = self._g[idx], self._a[idx]
        for gi in np.unique(g):
            for act in (0, 1):
                sel = (g == gi) & (a == act)
                if sel.any():
                    m = self.models[gi][act]
                    m.partial_fit(z[sel], y[sel])
                    self.coef[gi, act], self.intercept[gi, act] = m.coef_, m.intercept_[0]


# -- training loop and runners ---------------------------------------------------------------
def train(learner, env_id: str = "robomaze/SwingyMonkey-v0", *, games: int = DEFAULT_GAMES, seed: int = 0,
          max_ticks_per_game: int = 20_000) -> dict:
    """Online Q-learning over ``games`` games through the Gymnasium API; returns per-game scores and
    gravities. ``max_ticks_per_game`` stops a runaway game early (its score still counts)."""
    if games < 1:
        raise ValueError(f"budget must be >= 1 game, got {games}")
    env = gym.make(env_id, gravity_obs="inferred", max_episode_steps=max_ticks_per_game)
    scores, gravs, ticks = [], [], 0
    obs, _ = env.reset(seed=seed)
    for _ in range(games):
        first, done = True, False
        info = {"score": 0}
        while not done:
            a = learner.act(obs, first)
            nxt, r, term, trunc, info = env.step(a)
            learner.update(obs, a, r, nxt, term)
            obs, first, done = nxt, False, term or trunc
            ticks += 1
        scores.append(info["score"])
        gravs.append(env.unwrapped.game.gravity)
        obs, _ = env.reset()
    env.close()
    return {"scores": np.asarray(scores), "gravity": np.asarray(gravs), "ticks": ticks}


def _run(kind: str, env_id: str, seed: int, budget, hyperparameters: dict) -> dict:
    games = DEFAULT_GAMES if budget is None else int(budget)
    eval_games = int(hyperparameters.pop("eval_games", EVAL_GAMES))
    per_game = bool(hyperparameters.pop("per_game", False))
    if eval_games < 100:
        raise ValueError(f"eval_games must be >= 100 (the benchmark's fixed evaluation), got {eval_games}")
    learner = (TabularQ if kind == "tabular" else LinearQ)(seed=seed, **hyperparameters)
    t0 = time.perf_counter()
    log = train(learner, env_id, games=games, seed=seed)
    train_s = time.perf_counter() - t0
    metrics = score_metrics(evaluate(learner.greedy, env_id, n_games=eval_games), per_game)
    last = log["scores"][-50:], log["gravity"][-50:]
    for g in (1, 4):
        sel = last[0][last[1] == g]
        metrics[f"train_last50_mean_g{g}"] = float(sel.mean()) if sel.size else float("nan")
    metrics.update(train_ticks=int(log["ticks"]), train_s=round(train_s, 2),
                   learning_curve=learning_curve(log["scores"]))
    return {"metrics": metrics, "budget": games, "budget_unit": "games", **eval_report(metrics)}


def learning_curve(values, points: int = 50) -> list[float]:
    """Training scores averaged in up to ``points`` consecutive blocks (for the leaderboard's plots)."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return []
    return [float(b.mean()) for b in np.array_split(v, min(points, v.size))]


def run_tabular(env_id: str, *, seed: int, budget: int | None = None, **hyperparameters) -> dict:
    """Train `TabularQ` for ``budget`` games (default 200), then `evaluate`."""
    return _run("tabular", env_id, seed, budget, dict(hyperparameters))


def run_linear(env_id: str, *, seed: int, budget: int | None = None, **hyperparameters) -> dict:
    """Train `LinearQ` for ``budget`` games (default 200), then `evaluate`."""
    return _run("linear", env_id, seed, budget, dict(hyperparameters))


def run_random(env_id: str, *, seed: int, budget: int | None = None, **hyperparameters) -> dict:
    """A floor: jump with probability 1/2 on every tick (no training), on the fixed evaluation."""
    hp = dict(hyperparameters)
    eval_games = int(hp.pop("eval_games", EVAL_GAMES))
    if hp or eval_games < 100:
        raise ValueError(f"random takes only eval_games (>= 100), got {sorted(hp)} / {eval_games}")
    rng = np.random.default_rng(seed)
    metrics = score_metrics(evaluate(lambda obs: rng.integers(0, 2, len(obs)), env_id, n_games=eval_games))
    return {"metrics": metrics, "budget": 0, "budget_unit": "games", **eval_report(metrics)}


# -- deep baselines (stable-baselines3, through robomaze.agents.deep) --------------------------
# Fixed observation scale for the networks: (Vm, Bm, Dt, Bt, g) to order one.
OBS_SCALE = np.array([20.0, 200.0, 200.0, 100.0, 4.0], np.float32)


class ScaledObs(gym.ObservationWrapper):
    """Divides the inferred-gravity observation by `OBS_SCALE` (the deep agents' input)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        box = env.observation_space
        if box.shape != OBS_SCALE.shape:
            raise ValueError(f"ScaledObs needs the 5-entry observation (gravity_obs='inferred' or "
                             f"'revealed'), got shape {box.shape}")
        self.observation_space = gym.spaces.Box(box.low / OBS_SCALE, box.high / OBS_SCALE, dtype=np.float32)

    def observation(self, obs):
        return (obs / OBS_SCALE).astype(np.float32)


def _run_deep(algo: str, env_id: str, seed: int, budget, hyperparameters: dict) -> dict:
    from robomaze.agents.deep import run_sb3

    eval_games = int(hyperparameters.pop("eval_games", EVAL_GAMES))
    per_game = bool(hyperparameters.pop("per_game", False))
    if eval_games < 100:
        raise ValueError(f"eval_games must be >= 100 (the benchmark's fixed evaluation), got {eval_games}")

    def evaluate_fn(model):
        def policy(obs):
            return model.predict(obs / OBS_SCALE, deterministic=True)[0]
        return score_metrics(evaluate(policy, env_id, n_games=eval_games), per_game)

    out = run_sb3(env_id, algo, seed=seed, budget=budget, hyperparams=hyperparameters, evaluate_fn=evaluate_fn,
                  env_kwargs={"gravity_obs": "inferred"}, wrapper=ScaledObs)
    out.pop("model")
    return {**out, **eval_report(out["metrics"])}


def run_dqn(env_id: str, *, seed: int, budget: int | None = None, **hyperparameters) -> dict:
    """SB3 DQN on the inferred-gravity observation for ``budget`` steps, then `evaluate`."""
    return _run_deep("dqn", env_id, seed, budget, dict(hyperparameters))


def run_ppo(env_id: str, *, seed: int, budget: int | None = None, **hyperparameters) -> dict:
    """SB3 PPO on the inferred-gravity observation for ``budget`` steps, then `evaluate`."""
    return _run_deep("ppo", env_id, seed, budget, dict(hyperparameters))


def make_policy(env, agent: str, *, seed: int, budget: int | None = None, **hyperparameters):
    """The catalog's video hook for ``tabular`` and ``linear``: train as `run_tabular` /
    `run_linear` do, then act greedily in one game of ``env`` (made with the
    default, hidden gravity) through `InferredGravityPolicy`."""
    if agent not in ("tabular", "linear"):
        raise ValueError(f"no video policy for Swingy agent {agent!r}")
    hp = dict(hyperparameters)
    hp.pop("eval_games", None)
    hp.pop("per_game", None)
    learner = (TabularQ if agent == "tabular" else LinearQ)(seed=seed, **hp)
    train(learner, env.spec.id if env.spec is not None else "robomaze/SwingyMonkey-v0",
          games=DEFAULT_GAMES if budget is None else int(budget), seed=seed)
    return InferredGravityPolicy(learner.greedy)


class InferredGravityPolicy:
    """Feeds a learner trained on ``gravity_obs="inferred"`` from a hidden-gravity game:
    gravity is read off the first tick without a jump (velocity before minus after),
    exactly as the env infers it. One instance per game."""

    def __init__(self, greedy):
        self.greedy, self.gravity = greedy, 0.0
        self._v: float | None = None
        self._a: int | None = None

    def __call__(self, obs, info) -> int:
        if self._a == 0 and not self.gravity:
            self.gravity = float(self._v - obs[0])
        x = np.append(np.asarray(obs, np.float32), np.float32(self.gravity))[None, :]
        a = int(self.greedy(x)[0])
        self._v, self._a = float(obs[0]), a
        return a
