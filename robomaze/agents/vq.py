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

TRAIN_SEED_MAX = 1_000_000_000  # training starts are drawn below the evaluation seeds (robomaze.agents.crowd)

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
        env.reset(seed=int(rng.integers(TRAIN_SEED_MAX)))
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
    # Credit (robomaze's option, not the source's; issue 15): the reward an
    # agent learns from is (1 - team) x its own + team x the mean reward of
    # every agent that acted in that decision. 0 (the default, the source):
    # its own only, where nothing pays for giving way at the door; 1: one
    # shared crowd reward, where an agent that lets another through first is
    # paid for the other's arrival and progress.
    team: float = 0.0

    def __post_init__(self):
        if not 0 < self.alpha <= 1:
            raise ValueError(f"alpha must lie in (0, 1], got {self.alpha}")
        if self.alpha_min is not None and not 0 < self.alpha_min <= self.alpha:
            raise ValueError(f"alpha_min must lie in (0, alpha={self.alpha}], got {self.alpha_min}")
        if not 0 <= self.gamma <= 1:
            raise ValueError(f"gamma must lie in [0, 1], got {self.gamma}")
        if not 0 <= self.team <= 1:
            raise ValueError(f"team must lie in [0, 1], got {self.team}")
        if self.episodes < 1 or self.max_cycles < 1:
            raise ValueError(f"episodes and max_cycles must be >= 1, got {self.episodes}, {self.max_cycles}")


class VQQL:
    """Q-learning over a `VectorQuantizer`'s prototypes.

    ``n_tables`` Q-tables of shape (prototypes, 5). ``shared=False`` (the
    source: "each agent learns independently", seeds/000 slide 13): one table
    per training agent, agent i learns and acts on table i. ``shared=True``:
    parameter sharing, one table that every agent's transitions update and every
    agent acts on (``n_tables`` is then 1). The prototypes (the state
    quantizer) are common to all agents in both forms.

    Run with more agents than tables (`bind`), each extra agent copies the
    table of a trained agent drawn from the env's RNG; with fewer, agents 0..n-1
    keep their own."""

    def __init__(self, vq: VectorQuantizer, *, dim: int | None = None, q: np.ndarray | None = None,
                 n_tables: int = 1, shared: bool = True):
        self.vq = vq
        self.dim = dim  # how many observation features this table uses (INVQQL)
        self.shared = bool(shared)
        T = 1 if self.shared else int(n_tables)
        if T < 1:
            raise ValueError(f"n_tables must be >= 1, got {n_tables}")
        if q is None:
            self.q = np.zeros((T, vq.size, N_ACTIONS))
        else:
            q = np.asarray(q, dtype=np.float64)
            if q.ndim == 2:
                q = np.broadcast_to(q, (T,) + q.shape)
            if q.shape != (T, vq.size, N_ACTIONS):
                raise ValueError(f"q must have shape {(T, vq.size, N_ACTIONS)}, got {q.shape}")
            self.q = q.copy()
        self.sa_visits = np.zeros(self.q.shape, dtype=np.int64)
        self.table_of = np.zeros(1 if self.shared else T, dtype=np.int64) if self.shared else np.arange(T)
        self._alias: np.ndarray | None = None

    @property
    def n_tables(self) -> int:
        return self.q.shape[0]

    @property
    def visits(self) -> np.ndarray:
        """(tables, prototypes) visit counts."""
        return self.sa_visits.sum(2)

    def _cut(self, obs):
        return obs if self.dim is None else obs[:, :self.dim]

    def bind(self, crowd) -> None:
        """Tables for the crowd just reset (``crowd.world.n`` agents): shared, the
        one table; else agent i < n_tables keeps table i and every further agent
        copies table ``crowd.np_random.integers(n_tables)``."""
        n, T = crowd.world.n, self.n_tables
        if self.shared:
            self.table_of = np.zeros(n, dtype=np.int64)
        elif n <= T:
            self.table_of = np.arange(n)
        else:
            self.table_of = np.concatenate([np.arange(T), crowd.np_random.integers(0, T, n - T)])

    def alias(self) -> np.ndarray:
        """(tables, prototypes): the prototype whose values each prototype acts on
        in each table: itself once that table visited it in training, else the
        nearest one it visited. A state that lands in a never-visited cell would
        otherwise act on all-zero values (argmax 0: speed up, never turn)."""
        if self._alias is None:
            from scipy.spatial import cKDTree

            P = self.vq.prototypes * self.vq._w
            vis = self.visits
            al = np.tile(np.arange(self.vq.size), (self.n_tables, 1))
            for t in range(self.n_tables):
                seen = np.flatnonzero(vis[t] > 0)
                if 0 < len(seen) < self.vq.size:
                    un = np.flatnonzero(vis[t] == 0)
                    al[t, un] = seen[cKDTree(P[seen]).query(P[un], k=1)[1]]
            self._alias = al
        return self._alias

    def tables(self, agents: np.ndarray | None, m: int) -> np.ndarray:
        if self.shared:
            return np.zeros(m, dtype=np.int64)
        if agents is None:
            raise ValueError("a learner with one table per agent needs the agents' indices (act(obs, agents))")
        return self.table_of[np.asarray(agents)]

    def act(self, obs: np.ndarray, agents: np.ndarray | None = None) -> np.ndarray:
        """Greedy actions of the rows ``obs`` of agents ``agents`` (their indices
        in the crowd; not needed when shared)."""
        s = self.vq.encode(self._cut(obs))
        t = self.tables(agents, len(s))
        return np.argmax(self.q[t, self.alias()[t, s]], axis=1)

    def update(self, t: np.ndarray, s: np.ndarray, a: np.ndarray, target: np.ndarray, cfg: QConfig) -> None:
        """One Q-learning step for a batch of transitions (table ``t``, prototype
        ``s``, action ``a``, ``target`` = r + gamma max Q(s')). Transitions that
        meet in one (table, prototype, action) in one decision (only in a shared
        table) average their errors; the step size is ``alpha``, or with
        ``alpha_min`` the running-mean weight of the batch clipped to
        [alpha_min, alpha]."""
        K = self.q.shape[1]
        flat = (t * K + s) * N_ACTIONS + a
        qf, sav = self.q.reshape(-1), self.sa_visits.reshape(-1)
        delta = target - qf[flat]
        if self.shared:
            cnt = np.bincount(flat, minlength=qf.size)
            upd = np.bincount(flat, weights=delta, minlength=qf.size)
            nz = np.flatnonzero(cnt)
            c, u = cnt[nz], upd[nz] / cnt[nz]
        else:  # one transition per agent and table per decision: no collisions
            nz, c, u = flat, 1, delta
        sav[nz] += c
        lr = cfg.alpha if cfg.alpha_min is None else np.clip(c / sav[nz], cfg.alpha_min, cfg.alpha)
        qf[nz] += lr * u
        self._alias = None

    def train(self, env, cfg: QConfig, *, seed: int) -> list[dict]:
        """Train on the PettingZoo env (agent i on table i unless shared; the env
        must not have more agents than tables then); one record per episode
        (mean return per agent and fraction arrived within ``cfg.max_cycles``)."""
        if not self.shared and env.world.n != self.n_tables:
            raise ValueError(f"{self.n_tables} independent tables cannot train {env.world.n} agents")
        rng = np.random.default_rng(seed)
        hist = []
        for ep in range(cfg.episodes):
            frac = ep / max(1, cfg.episodes - 1)
            eps = cfg.eps_start + (cfg.eps_end - cfg.eps_start) * frac
            psi = cfg.reuse * (1.0 - frac)
            env.reset(seed=int(rng.integers(TRAIN_SEED_MAX)))
            w = env.world
            obs = env._last_obs
            ret = np.zeros(w.n)
            live = np.flatnonzero(w.active)
            tb = np.zeros(w.n, dtype=np.int64) if self.shared else np.arange(w.n)
            s = self.vq.encode(self._cut(obs[live]))
            for _ in range(cfg.max_cycles):
                t = tb[live]
                greedy = np.argmax(self.q[t, s], axis=1)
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
                if cfg.team > 0:
                    r = credited(r, cfg.team)
                done = arrived[live]
                s2 = self.vq.encode(self._cut(obs[live]))
                target = r + cfg.gamma * np.where(done, 0.0, self.q[t, s2].max(1))
                self.update(t, s, a, target, cfg)
                keep = ~done
                live, s = live[keep], s2[keep]
                if not len(live):
                    break
            hist.append({"episode": ep, "return": float(ret.mean()),
                         "arrived": float((w.arrival_step >= 0).mean()), "epsilon": float(eps)})
        return hist


def credited(r: np.ndarray, team: float) -> np.ndarray:
    """The rewards agents learn from under `QConfig.team`: (1 - team) r + team
    mean(r), over the agents that acted in one decision."""
    return (1.0 - team) * r + team * r.mean() if len(r) else r


def nearest_value_transfer(old: VQQL, new_vq: VectorQuantizer) -> np.ndarray:
    """Q-tables for ``new_vq``: every new prototype takes the values of the
    nearest old prototype, table by table. Only between tables of the same
    dimension (seeds/000 slide 40): a ValueError otherwise."""
    d_old, d_new = old.vq.prototypes.shape[1], new_vq.prototypes.shape[1]
    if d_old != d_new:
        raise ValueError(f"value transfer only between tables of the same dimension, got {d_old} -> {d_new}")
    return old.q[:, old.vq.encode(new_vq.prototypes)].copy()


def lloyd_with_fixed(X: np.ndarray, fixed: np.ndarray, n_free: int, *, weights: np.ndarray, seed: int,
                     max_iter: int = 20, sample: int = 200_000) -> np.ndarray:
    """The Generalized Lloyd Algorithm with some prototypes held fixed (INVQQL's
    prototype transfer: the previous iteration's prototypes are kept, not
    moved). ``fixed`` (F, D) stay where they are; ``n_free`` new ones start on
    random data rows and move to the centroid of their Voronoi cells. Returns
    the (F + n_free, D) codebook, unweighted. scikit-learn's k-means cannot hold
    centres fixed, hence this loop (SciPy KD-tree for the assignments)."""
    rng = np.random.default_rng(seed)
    X = np.asarray(X, dtype=np.float64)
    if len(X) > sample:
        X = X[rng.choice(len(X), sample, replace=False)]
    Xw, Fw = X * weights, np.asarray(fixed, dtype=np.float64) * weights
    n_free = int(min(n_free, len(np.unique(Xw.round(6), axis=0))))
    free = Xw[rng.choice(len(Xw), n_free, replace=False)].copy()
    F = len(Fw)
    for _ in range(max_iter):
        lab = cKDTree(np.vstack([Fw, free])).query(Xw, k=1)[1] - F
        mine = lab >= 0
        cnt = np.bincount(lab[mine], minlength=n_free)
        sums = np.zeros_like(free)
        np.add.at(sums, lab[mine], Xw[mine])
        moved = cnt > 0
        new = free.copy()
        new[moved] = sums[moved] / cnt[moved, None]
        if np.allclose(new, free):
            break
        free = new
    return np.vstack([Fw, free]) / weights


class FixedCodebook(VectorQuantizer):
    """A `VectorQuantizer` whose prototypes are given (the output of `lloyd_with_fixed`)."""

    def __init__(self, prototypes: np.ndarray, weights: np.ndarray):
        super().__init__(len(prototypes), weights=weights)
        self.prototypes = np.asarray(prototypes, dtype=np.float64)
        self._w = np.asarray(weights, dtype=np.float64)
        self._tree = cKDTree(self.prototypes * self._w)


# ------------------------------------------------------------ the schemes
@dataclass
class Scheme:
    name: str
    iterations: list = field(default_factory=list)  # per-iteration learning histories
    learner: VQQL | None = None
    info: list = field(default_factory=list)  # per-iteration facts (agents, dimension, kept prototypes)
    codebooks: list = field(default_factory=list)  # per-iteration prototypes (INVQQL)


def vqql(make_env, *, n_prototypes: int, cfg: QConfig, seed: int, walk_episodes: int = 6,
         method: str = "minibatch", shared: bool = False) -> Scheme:
    env = make_env()
    X = rollout_states(env, walk_episodes, None, seed=seed, max_cycles=cfg.max_cycles)
    vq = VectorQuantizer(n_prototypes, weights=feature_weights(X.shape[1]), method=method, seed=seed).fit(X)
    learner = VQQL(vq, n_tables=env.world.n, shared=shared)
    hist = learner.train(env, cfg, seed=seed + 1)
    return Scheme("vqql", [hist], learner)


def _policy_of(learner: VQQL, env):
    """The learner's greedy policy as ``fn(obs_rows_of_live_agents)`` on ``env``
    (agents in order of their index, as `rollout_states` passes them)."""
    if learner.shared:
        return learner.act
    learner.bind(env)
    return lambda o: learner.act(o, np.flatnonzero(env.world.active))


def itvqql(make_env, *, n_prototypes: int, cfg: QConfig, seed: int, iterations: int = 3, transfer: bool = True,
           walk_episodes: int = 6, method: str = "minibatch", shared: bool = False) -> Scheme:
    """Iterations of VQQL on one crowd: iteration j's data set is gathered by
    iteration j - 1's greedy policy (policy transfer); with ``transfer`` its
    Q-tables start from the nearest previous prototype's values (value-function
    transfer, same dimension throughout)."""
    env = make_env()
    sch = Scheme("itvqql" + ("+transfer" if transfer else ""))
    learner = None
    for it in range(iterations):
        policy = None if learner is None else _policy_of(learner, env)
        X = rollout_states(env, walk_episodes, policy, seed=seed + 100 * it, max_cycles=cfg.max_cycles)
        vq = VectorQuantizer(n_prototypes, weights=feature_weights(X.shape[1]), method=method,
                             seed=seed + it).fit(X)
        q0 = nearest_value_transfer(learner, vq) if (transfer and learner is not None) else None
        learner = VQQL(vq, q=q0, n_tables=env.world.n, shared=shared)
        sch.iterations.append(learner.train(env, cfg, seed=seed + 100 * it + 1))
        sch.info.append({"agents": env.world.n, "dim": X.shape[1], "prototypes": vq.size, "transferred": q0 is not None})
    sch.learner = learner
    return sch


INVQQL_ITERATIONS = 9  # seeds/000 slide 39: dimension grows through the first 8 iterations, then one at full size


def invqql_plan(n_final: int, k_max: int, iterations: int = INVQQL_ITERATIONS) -> list[tuple[int, int]]:
    """(agents, neighbours observed) per INVQQL iteration: agents grow evenly from
    2 (or 1) to ``n_final``; neighbours observed grow by one per iteration from 0
    while they can (``k_max``) and stay there. robomaze's reading of slide 39
    ("prototypes have higher dimensionality through the first 8 iterations"),
    with the state capped at the scenario's k nearest neighbours."""
    if iterations < 1 or n_final < 1:
        raise ValueError(f"iterations and agents must be >= 1, got {iterations}, {n_final}")
    agents = np.unique(np.round(np.linspace(min(2, n_final), n_final, iterations)).astype(int))
    agents = np.round(np.linspace(min(2, n_final), n_final, iterations)).astype(int)
    return [(int(a), min(j, k_max, int(a) - 1)) for j, a in enumerate(agents)]


def invqql(make_env_n, *, n_prototypes: int, cfg: QConfig, seed: int, plan: list[tuple[int, int]],
           transfer: bool = True, walk_episodes: int = 6, method: str = "minibatch", shared: bool = False) -> Scheme:
    """``make_env_n(n_agents)`` builds the env; iteration j trains with
    ``plan[j] = (agents, k)``: ``agents`` agents observing ``k`` neighbours
    (state dimension 10 + 4k). Data for the GLA is gathered by the previous
    iteration's policy (policy transfer; a lower-dimensional state is its
    projection, the first features). Prototype transfer: when the dimension
    grows, the previous prototypes are kept, padded with zeros (an absent
    neighbour reads 0), unmoved, and ``n_prototypes / distinct dimensions`` new
    ones are fitted around them (`lloyd_with_fixed`), so the codebook grows to
    ``n_prototypes`` by the last dimension; at the same dimension the prototypes
    carried from lower dimensions stay fixed and the others are refitted on the
    new data. Value transfer
    (``transfer``) only between tables of the same dimension; after the
    dimension grows the tables start at zero (seeds/000 slides 38-40). With
    independent tables, iteration j trains ``plan[j][0]`` tables; a later,
    larger crowd's new agents copy a trained agent's table drawn from the env's
    RNG (`VQQL.bind`), their values kept as the next iteration's start."""
    sch = Scheme("invqql" + ("+transfer" if transfer else ""))
    learner = None
    dims = sorted({10 + 4 * k for _, k in plan})
    per_dim = max(1, n_prototypes // len(dims))
    for it, (n, k) in enumerate(plan):
        env = make_env_n(n)
        dim = 10 + 4 * k
        policy = None if learner is None else _policy_of(learner, env)
        X = rollout_states(env, walk_episodes, policy, seed=seed + 100 * it, max_cycles=cfg.max_cycles, dim=dim)
        w = feature_weights(dim)
        q0 = None
        if learner is None:
            vq = VectorQuantizer(per_dim, weights=w, method=method, seed=seed + it).fit(X)
            kept = 0
        else:
            P = learner.vq.prototypes
            if P.shape[1] < dim:  # the dimension grows: every previous prototype is kept
                fixed = np.hstack([P, np.zeros((len(P), dim - P.shape[1]))])  # new neighbours absent
                n_free = min(per_dim * (dims.index(dim) + 1), n_prototypes) - len(fixed)
            else:  # same dimension: those from lower dimensions stay, the rest are refitted
                fixed, n_free = P[:kept], len(P) - kept
            kept = len(fixed)
            vq = FixedCodebook(lloyd_with_fixed(X, fixed, max(n_free, 0), weights=w, seed=seed + it), w)
            if transfer and P.shape[1] == dim:
                q0 = nearest_value_transfer(learner, vq)
                if not learner.shared and q0.shape[0] < n:
                    learner.bind(env)
                    q0 = q0[learner.table_of]
        learner = VQQL(vq, dim=dim, q=q0, n_tables=n, shared=shared)
        sch.iterations.append(learner.train(env, cfg, seed=seed + 100 * it + 1))
        sch.info.append({"agents": n, "neighbours": k, "dim": dim, "prototypes": vq.size, "kept": kept,
                         "transferred": q0 is not None})
        sch.codebooks.append(vq.prototypes.copy())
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
