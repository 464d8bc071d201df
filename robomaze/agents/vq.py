"""Vector quantization + Q-learning for the pedestrian crowd (seeds/000).

* `VectorQuantizer`: the Generalized Lloyd Algorithm through scikit-learn's
  k-means (``KMeans`` = full Lloyd iterations; ``MiniBatchKMeans`` = its
  stochastic form for large data sets), features weighted before clustering;
  nearest-prototype lookup with a SciPy KD-tree.
* `VQQL`: tabular Q-learning over the prototypes, one table shared by all agents
  (every agent's transition updates it), trained on the PettingZoo env in batch.
  The step size falls from ``alpha`` to the running mean of each pair's targets
  (``QConfig.alpha_min``); a state in a prototype never visited in training acts
  on the nearest visited prototype's values (`VQQL.alias`).
* `itvqql`: iterations of VQQL; the previous iteration's policy gathers the next
  data set (policy transfer); with ``transfer=True`` each new prototype starts
  from the Q-values of its nearest previous prototype (value-function transfer).
* `invqql`: agents added incrementally and the state grows with them (more
  neighbours observed); prototypes of the lower dimension are carried over
  (zero-padded: an absent neighbour reads 0) to seed the next GLA; with
  ``transfer=True`` values move to the nearest prototype of the padded table.
* `learning_metrics`: jumpstart, asymptotic performance, time to threshold.

Learning rates, exploration and iteration sizes are robomaze's choices (the
source does not publish its own). Why the learners once failed to leave the room
(issue 7, measured with 18 training agents): the crash penalty (-0.2 per contact,
now -0.01 in `robomaze.crowd.Rewards`) made standing still pay better than
queueing; with a constant step size 0.2 the shared table's action values kept
jittering by more than the gaps between them (corridor, world of commit
02a3dd5: 50-70 % of episodes crossed, 100 % with the decaying step); the goal direction itself was resolved
(median quantisation error of its angle 2 degrees with the weights below).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree
from sklearn.cluster import KMeans, MiniBatchKMeans

from robomaze.crowd import greedy_from_obs

N_ACTIONS = 5


def feature_weights(dim: int, goal: float = 3.0, speed: float = 2.0) -> np.ndarray:
    """Weights applied before clustering (robomaze's choice): the goal direction
    counts ``goal`` times and the own speed ``speed`` times more than the other
    features, so prototypes resolve where to head and how fast first."""
    w = np.ones(dim)
    w[0] = speed
    w[3:5] = goal
    return w


class VectorQuantizer:
    """``n_prototypes`` prototypes fitted by the Generalized Lloyd Algorithm."""

    def __init__(self, n_prototypes: int, *, weights: np.ndarray | None = None, method: str = "minibatch",
                 max_iter: int = 20, seed: int = 0):
        if n_prototypes < 1:
            raise ValueError(f"n_prototypes must be >= 1, got {n_prototypes}")
        if method not in ("kmeans", "minibatch"):
            raise ValueError(f"unknown method {method!r}: expected 'kmeans' or 'minibatch'")
        self.n_prototypes, self.method, self.max_iter, self.seed = int(n_prototypes), method, int(max_iter), int(seed)
        self.weights = None if weights is None else np.asarray(weights, dtype=np.float64)
        self.prototypes: np.ndarray | None = None  # unweighted, (K, D)
        self._tree: cKDTree | None = None
        self.inertia_ = None

    def fit(self, X: np.ndarray, init: np.ndarray | None = None) -> "VectorQuantizer":
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or len(X) < 1:
            raise ValueError(f"X must be a non-empty (n, d) array, got shape {X.shape}")
        w = np.ones(X.shape[1]) if self.weights is None else self.weights
        if len(w) != X.shape[1]:
            raise ValueError(f"weights have {len(w)} entries for {X.shape[1]} features")
        Xw = X * w
        uniq = np.unique(Xw.round(6), axis=0)
        k = min(self.n_prototypes, len(uniq))
        if init is not None:
            init = np.asarray(init, dtype=np.float64)[:k] * w
            if len(init) < k:
                extra = uniq[np.random.default_rng(self.seed).choice(len(uniq), k - len(init), replace=False)]
                init = np.vstack([init, extra])
        # k-means++ seeding costs O(n k) distance passes, more than the Lloyd
        # iterations themselves at thousands of prototypes; random rows seed as well
        start = ("k-means++" if k <= 256 else "random") if init is None else init
        if self.method == "kmeans":
            km = KMeans(k, init=start, n_init=1, max_iter=self.max_iter, random_state=self.seed)
        else:
            km = MiniBatchKMeans(k, init=start, n_init=1, max_iter=self.max_iter, batch_size=max(1024, 4 * k),
                                 random_state=self.seed, reassignment_ratio=0.0)
        km.fit(Xw)
        self.inertia_ = float(km.inertia_)
        self.prototypes = km.cluster_centers_ / w
        self._w = w
        self._tree = cKDTree(km.cluster_centers_)
        return self

    @property
    def size(self) -> int:
        return 0 if self.prototypes is None else len(self.prototypes)

    def encode(self, X: np.ndarray) -> np.ndarray:
        """Index of the nearest prototype of each row (KD-tree query)."""
        if self._tree is None:
            raise RuntimeError("fit the quantizer first")
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        return self._tree.query(X * self._w, k=1)[1].astype(np.int64)


# --------------------------------------------------------------- data and Q
def rollout_states(env, n_episodes: int, policy=None, *, seed: int, max_cycles: int | None = None,
                   dim: int | None = None, every: int = 1) -> np.ndarray:
    """States visited by ``policy`` (``fn(obs (m, D)) -> actions``; None = random
    walk) over ``n_episodes`` of the PettingZoo env, every ``every``-th decision."""
    rng = np.random.default_rng(seed)
    out = []
    for ep in range(n_episodes):
        env.reset(seed=int(rng.integers(2**31 - 1)))
        obs = env._last_obs
        w = env.world
        for t in range(max_cycles or env.max_cycles):
            live = np.flatnonzero(w.active)
            if not len(live):
                break
            o = obs[live] if dim is None else obs[live, :dim]
            if t % every == 0:
                out.append(o)
            act = np.full(w.n, 4)
            act[live] = rng.integers(0, N_ACTIONS, len(live)) if policy is None else policy(o)
            obs, *_ = env.step_array(act)
    return np.concatenate(out).astype(np.float64)


@dataclass
class QConfig:
    alpha: float = 0.2
    gamma: float = 0.99
    eps_start: float = 0.3
    eps_end: float = 0.02
    episodes: int = 200
    max_cycles: int = 150  # learning episodes of the source
    # Policy reuse (seeds/000 slide 49: a pi_0 that drives agents to the goal biases
    # the corridor learners): with probability ``reuse`` (decaying linearly to 0)
    # an agent follows the greedy walk-to-goal rule instead of its Q-table.
    reuse: float = 0.0
    # Step size: ``alpha`` while a (prototype, action) pair is new, then the
    # running mean of its targets (1 / visits) down to ``alpha_min``. Many agents
    # share one table and a crowd's transitions are noisy, so a constant 0.2
    # kept the action values of a cell jittering by more than the gaps between
    # them. ``alpha_min=None``: constant ``alpha``.
    alpha_min: float | None = None

    def __post_init__(self):
        if not 0 < self.alpha <= 1:
            raise ValueError(f"alpha must lie in (0, 1], got {self.alpha}")
        if self.alpha_min is not None and not 0 < self.alpha_min <= self.alpha:
            raise ValueError(f"alpha_min must lie in (0, alpha={self.alpha}], got {self.alpha_min}")
        if not 0 <= self.gamma <= 1:
            raise ValueError(f"gamma must lie in [0, 1], got {self.gamma}")
        if self.episodes < 1 or self.max_cycles < 1:
            raise ValueError(f"episodes and max_cycles must be >= 1, got {self.episodes}, {self.max_cycles}")


class VQQL:
    """Q-learning over a `VectorQuantizer`'s prototypes, shared by all agents."""

    def __init__(self, vq: VectorQuantizer, *, dim: int | None = None, q: np.ndarray | None = None):
        self.vq = vq
        self.dim = dim  # how many observation features this table uses (INVQQL)
        self.q = np.zeros((vq.size, N_ACTIONS)) if q is None else np.asarray(q, dtype=np.float64).copy()
        self.visits = np.zeros(vq.size, dtype=np.int64)
        self.sa_visits = np.zeros(self.q.shape, dtype=np.int64)
        self._alias: np.ndarray | None = None

    def _cut(self, obs):
        return obs if self.dim is None else obs[:, :self.dim]

    def alias(self) -> np.ndarray:
        """Prototype -> the prototype whose values it acts on: itself once it was
        visited in training, else the nearest visited one. A state that lands in
        a never-visited cell would otherwise act on all-zero values (argmax 0:
        speed up, never turn); with a dense crowd at test time that happens."""
        if self._alias is None:
            seen = np.flatnonzero(self.visits > 0)
            al = np.arange(self.vq.size)
            if 0 < len(seen) < self.vq.size:
                P = self.vq.prototypes * self.vq._w
                from scipy.spatial import cKDTree

                un = np.flatnonzero(self.visits == 0)
                al[un] = seen[cKDTree(P[seen]).query(P[un], k=1)[1]]
            self._alias = al
        return self._alias

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.argmax(self.q[self.alias()[self.vq.encode(self._cut(obs))]], axis=1)

    def update(self, s: np.ndarray, a: np.ndarray, target: np.ndarray, cfg: QConfig) -> None:
        """One Q-learning step for a batch of transitions (prototype ``s``, action
        ``a``, ``target`` = r + gamma max Q(s')). Agents sharing a (prototype,
        action) in one decision average their errors; the step size is ``alpha``,
        or with ``alpha_min`` the running-mean weight of the batch clipped to
        [alpha_min, alpha]."""
        flat = s * N_ACTIONS + a
        delta = target - self.q.ravel()[flat]
        cnt = np.bincount(flat, minlength=self.q.size)
        upd = np.bincount(flat, weights=delta, minlength=self.q.size)
        nz = np.flatnonzero(cnt)
        sav = self.sa_visits.ravel()
        sav[nz] += cnt[nz]
        if cfg.alpha_min is None:
            lr = cfg.alpha
        else:
            lr = np.clip(cnt[nz] / sav[nz], cfg.alpha_min, cfg.alpha)
        self.q.ravel()[nz] += lr * upd[nz] / cnt[nz]
        np.add.at(self.visits, s, 1)
        self._alias = None

    def train(self, env, cfg: QConfig, *, seed: int) -> list[dict]:
        """Train on the PettingZoo env; returns one record per episode (mean
        return per agent and fraction arrived within ``cfg.max_cycles``)."""
        rng = np.random.default_rng(seed)
        hist = []
        for ep in range(cfg.episodes):
            frac = ep / max(1, cfg.episodes - 1)
            eps = cfg.eps_start + (cfg.eps_end - cfg.eps_start) * frac
            psi = cfg.reuse * (1.0 - frac)
            env.reset(seed=int(rng.integers(2**31 - 1)))
            w = env.world
            obs = env._last_obs
            ret = np.zeros(w.n)
            live = np.flatnonzero(w.active)
            s = self.vq.encode(self._cut(obs[live]))
            for t in range(cfg.max_cycles):
                greedy = np.argmax(self.q[s], axis=1)
                if psi > 0:
                    advised = rng.random(len(live)) < psi
                    greedy = np.where(advised, greedy_from_obs(obs[live]), greedy)
                explore = rng.random(len(live)) < eps
                a = np.where(explore, rng.integers(0, N_ACTIONS, len(live)), greedy)
                act = np.full(w.n, 4)
                act[live] = a
                obs, rew, arrived, _, _ = env.step_array(act)
                r = rew[live]
                ret[live] += r
                done = arrived[live]
                s2 = self.vq.encode(self._cut(obs[live]))
                target = r + cfg.gamma * np.where(done, 0.0, self.q[s2].max(1))
                self.update(s, a, target, cfg)
                keep = ~done
                live, s = live[keep], s2[keep]
                if not len(live):
                    break
            hist.append({"episode": ep, "return": float(ret.mean()),
                         "arrived": float((w.arrival_step >= 0).mean()), "epsilon": float(eps)})
        return hist


def nearest_value_transfer(old: VQQL, new_vq: VectorQuantizer, dim_old: int | None = None) -> np.ndarray:
    """Q-table for ``new_vq``: every new prototype takes the values of the nearest
    old prototype (new prototypes are cut to the old dimension first)."""
    P = new_vq.prototypes if dim_old is None else new_vq.prototypes[:, :dim_old]
    return old.q[old.vq.encode(P)].copy()


# ------------------------------------------------------------ the schemes
@dataclass
class Scheme:
    name: str
    iterations: list = field(default_factory=list)  # per-iteration learning histories
    learner: VQQL | None = None


def vqql(make_env, *, n_prototypes: int, cfg: QConfig, seed: int, walk_episodes: int = 6,
         method: str = "minibatch") -> Scheme:
    env = make_env()
    X = rollout_states(env, walk_episodes, None, seed=seed, max_cycles=cfg.max_cycles)
    vq = VectorQuantizer(n_prototypes, weights=feature_weights(X.shape[1]), method=method, seed=seed).fit(X)
    learner = VQQL(vq)
    hist = learner.train(env, cfg, seed=seed + 1)
    return Scheme("vqql", [hist], learner)


def itvqql(make_env, *, n_prototypes: int, cfg: QConfig, seed: int, iterations: int = 3, transfer: bool = True,
           walk_episodes: int = 6, method: str = "minibatch") -> Scheme:
    env = make_env()
    sch = Scheme("itvqql" + ("+transfer" if transfer else ""))
    learner = None
    for it in range(iterations):
        policy = None if learner is None else learner.act
        X = rollout_states(env, walk_episodes, policy, seed=seed + 100 * it, max_cycles=cfg.max_cycles)
        vq = VectorQuantizer(n_prototypes, weights=feature_weights(X.shape[1]), method=method,
                             seed=seed + it).fit(X)
        q0 = nearest_value_transfer(learner, vq) if (transfer and learner is not None) else None
        learner = VQQL(vq, q=q0)
        sch.iterations.append(learner.train(env, cfg, seed=seed + 100 * it + 1))
    sch.learner = learner
    return sch


def invqql(make_env_n, *, n_prototypes: int, cfg: QConfig, seed: int, agents: list[int], k_max: int,
           transfer: bool = True, walk_episodes: int = 6, method: str = "minibatch") -> Scheme:
    """``make_env_n(n_agents)`` builds the env; iteration j trains with
    ``agents[j]`` agents observing ``min(j + 1, k_max)`` neighbours."""
    sch = Scheme("invqql" + ("+transfer" if transfer else ""))
    learner = None
    for it, n in enumerate(agents):
        env = make_env_n(n)
        k = min(it + 1, k_max)
        dim = 10 + 4 * k
        policy = None if learner is None else learner.act
        X = rollout_states(env, walk_episodes, policy, seed=seed + 100 * it, max_cycles=cfg.max_cycles, dim=dim)
        init = None
        if learner is not None:
            P = learner.vq.prototypes
            init = np.hstack([P, np.zeros((len(P), dim - P.shape[1]))])  # carried over, new neighbours absent
        vq = VectorQuantizer(n_prototypes, weights=feature_weights(dim), method=method, seed=seed + it).fit(X, init)
        q0 = None
        if transfer and learner is not None:
            q0 = nearest_value_transfer(learner, vq, dim_old=learner.dim)
        learner = VQQL(vq, dim=dim, q=q0)
        sch.iterations.append(learner.train(env, cfg, seed=seed + 100 * it + 1))
    sch.learner = learner
    return sch


def learning_metrics(curve: np.ndarray, baseline: np.ndarray, *, threshold: float, window: int = 5) -> dict:
    """The source's transfer metrics for a learning ``curve`` against a
    ``baseline`` curve (same units, per episode): jumpstart (mean of the first
    ``window`` episodes minus the baseline's), asymptotic performance (same for
    the last ``window``), time to threshold (first episode whose moving average
    reaches ``threshold``; None if never), for both curves."""
    curve, baseline = np.asarray(curve, dtype=float), np.asarray(baseline, dtype=float)

    def ttt(c):
        if len(c) < window:
            return None
        ma = np.convolve(c, np.ones(window) / window, mode="valid")
        hit = np.flatnonzero(ma >= threshold)
        return int(hit[0] + window - 1) if len(hit) else None

    return {"jumpstart": float(curve[:window].mean() - baseline[:window].mean()),
            "asymptotic": float(curve[-window:].mean() - baseline[-window:].mean()),
            "time_to_threshold": ttt(curve), "baseline_time_to_threshold": ttt(baseline)}
