"""Lookahead planning for Swingy Monkey: the game's ceiling and a model-based learner.

What the player sees each tick is (Vm, Bm, Dt, Bt, g): its velocity and bottom
height, the next trunk's distance and its gap bottom, and the gravity it inferred
from the first no-jump tick. The vertical motion is all that the player controls:

    no jump:  Bm' = Bm + Vm,  Vm' = Vm - g
    jump:     Bm' = Bm + K,   Vm' = K - g,   K ~ impulse distribution (Poisson(15))

and the monkey dies when Bm' leaves [0, 343] (the screen) or, on the ticks its
hit box overlaps the trunk, leaves [Bt, Bt + 143] (the 200 px gap less its 57 px
height). Trees scroll at 25 px per tick and a new one appears at the right edge
every 24 ticks (a spawn spacing of 575 px plus a Geometric(1/5) draw: 24 ticks
unless the draw exceeds 25, p = 0.4 %), so the state within one tree's cycle is the
tick k = (270 - Dt) / 25 since that tree appeared, and the next tree's gap is
unknown until it appears. That makes the game, seen through this observation, a
small finite MDP over (k, Bm, Vm) per gap, which `plan_gravity` solves by
backward induction over one cycle, the value at the end of a cycle being the
gap-averaged value of the start of the next (value iteration over cycles, one
discount ``gamma`` = 0.97 per tree, 25 sweeps from zero: in effect a lookahead of
about 25 trees). The value is the expected discounted number of trees
passed; penalties do not enter (dying ends the count).

* `planner` (`run_planner`): this DP with the game's true model (gravity, Poisson(15)
  impulse, uniform gap bottoms 11..140). No learning; it is the reference ceiling
  for what any learner on this observation can score.
* `model-based` (`run_model_based`): a learner that plays ``budget`` training games
  and learns the model's unknowns from its own experience, then plans with them:
  the gravity values (the inferred gravities of the games it played), the jump
  impulse distribution (the empirical histogram of K = Vm' + g over its own jumps,
  add-one smoothed over 0..55) and the distribution of gap bottoms (the histogram of
  the gaps it has seen, smoothed uniformly over their observed range). It knows a
  priori the *form* of the dynamics above (position += velocity; gravity
  subtracted each tick; a jump replaces the velocity by a random impulse) and the
  geometry: screen 400 px, monkey height 57, gap 200, trunk 115 wide, monkey hit
  box 284..331, scroll 25 px per tick and a 24-tick tree cycle (the game's
  published constants, REFERENCES.md). In its first games it has no impulse data and
  plans with the uniform prior; it replans after games 1, 2, 4, 8, ... and at the end.

Both act greedily on the planned Q in evaluation and take no jump until the
gravity is known (the first tick), as the write-up's learners do.
"""

from __future__ import annotations

import math
import time

import gymnasium as gym
import numpy as np

from robomaze.swingy import DEFAULT

# -- the grid the DP runs on -------------------------------------------------------------------
C = DEFAULT
BM_MAX = int(C.screen_height - C.monkey_height)  # 343: highest bottom still on screen
NB = BM_MAX + 1
VMIN, VMAX = -64, 55  # falling from the top at g = 4 reaches about -56; jumps are at most ~50
NV = VMAX - VMIN + 1
KMAX = 55  # impulse support; P(Poisson(15) > 55) ~ 1e-13
CYCLE = 24  # ticks between tree spawns
GAP_HOLD = int(C.tree_gap - C.monkey_height)  # 143: the monkey fits when Bt <= Bm <= Bt + 143
_SPAWN_X = C.screen_width + 1  # 601
_HIT_L = C.monkey_left + C.monkey_hit_inset  # 284
_MR = C.monkey_right  # 331
DT0 = _SPAWN_X - _MR  # 270: Dt of a tree that has just appeared


def _tick_events() -> tuple[np.ndarray, np.ndarray]:
    """Per tick j = 1..CYCLE of a cycle (the tree at x = 601 - 25 j after the move): does the trunk
    overlap the monkey's hit box, and is this the tick it is passed (+1)?"""
    x = _SPAWN_X - C.horz_speed * np.arange(CYCLE + 1)
    right = x + C.tree_width
    overlap = ((x < _HIT_L) & (right > _HIT_L)) | ((x < _MR) & (right > _MR))
    passed_by = _HIT_L > right
    first_pass = passed_by & ~np.concatenate([[False], passed_by[:-1]])
    return overlap, first_pass


OVERLAP, PASS_TICK = _tick_events()


def poisson_pmf(lam: float = C.impulse) -> np.ndarray:
    k = np.arange(KMAX + 1)
    logp = k * math.log(lam) - lam - np.array([math.lgamma(i + 1) for i in k])
    p = np.exp(logp)
    return p / p.sum()


def uniform_gaps() -> np.ndarray:
    """The game's gap bottoms: y = int((0.3 + 0.65 U) * 200) in 60..189, so Bt = 200 - y in 11..140."""
    p = np.zeros(C.screen_height - C.tree_gap + 1)
    ys = np.arange(60, 190)
    p[C.screen_height - C.tree_gap - ys] = 1.0
    return p / p.sum()


class CyclePlan:
    """The solved cycle DP for one gravity: ``W`` (value at the start of a cycle, gap-averaged) and,
    per gap bottom, the greedy jump decision over (k, Bm, Vm), computed on demand and cached."""

    def __init__(self, g: int, impulse: np.ndarray, gaps: np.ndarray, gamma: float,
                 W: np.ndarray | None = None, iterations: int = 25, gap_stride: int = 3):
        if g < 1:
            raise ValueError(f"gravity must be a positive integer, got {g}")
        if iterations < 1 or gap_stride < 1:
            raise ValueError(f"need iterations >= 1 and gap_stride >= 1, got {iterations}, {gap_stride}")
        self.g, self.gamma = int(g), float(gamma)
        self.impulse = np.asarray(impulse, np.float64)
        self.gaps = np.asarray(gaps, np.float64)
        bm = np.arange(NB)[:, None]
        vm = np.arange(VMIN, VMAX + 1)[None, :]
        nb = bm + vm
        valid = (nb >= 0) & (nb <= BM_MAX)
        nv = np.clip(vm - self.g, VMIN, VMAX) - VMIN + np.zeros_like(bm)
        # no jump, as one flat gather per gap row; off-screen moves read a zero column appended at NB * NV
        self._take0 = np.where(valid, np.clip(nb, 0, BM_MAX) * NV + nv, NB * NV).ravel()
        ks = np.flatnonzero(self.impulse > 1e-9)
        self._ks, self._pk = ks, self.impulse[ks].astype(np.float32)
        self._bm = np.arange(NB)
        self.W = np.zeros((NB, NV), np.float32) if W is None else W.astype(np.float32)
        self._cache: dict[int, np.ndarray] = {}
        # The start-of-cycle value W averages over the next gap; for W (not for the per-gap policies,
        # which are solved exactly) gaps are grouped ``gap_stride`` at a time, each group at its
        # probability-weighted mean gap: the value varies smoothly with the gap.
        bts = np.flatnonzero(self.gaps > 0)
        groups = [bts[i:i + gap_stride] for i in range(0, len(bts), gap_stride)]
        pb = np.array([self.gaps[gr].sum() for gr in groups], np.float32)
        rep = np.array([int(round(float((self.gaps[gr] * gr).sum() / self.gaps[gr].sum()))) for gr in groups])
        self.iterations = int(iterations)
        for _ in range(self.iterations):
            self.W = np.tensordot(pb, self._sweep(rep)[0], axes=1).astype(np.float32)

    def _alive(self, bts: np.ndarray, j: int) -> np.ndarray:
        """(n_gaps, NB) 1 where a bottom height survives tick j of the cycle."""
        if not OVERLAP[j]:
            return np.ones((len(bts), NB), np.float32)
        b = self._bm[None, :]
        return ((b >= bts[:, None]) & (b <= bts[:, None] + GAP_HOLD)).astype(np.float32)

    def _sweep(self, bts: np.ndarray, keep_policy: bool = False):
        """Backward induction over one cycle for gap bottoms ``bts``; returns V_0 (n, NB, NV) and,
        with ``keep_policy``, the jump decisions (CYCLE, n, NB, NV)."""
        n = len(bts)
        V = np.broadcast_to(self.gamma * self.W, (n, NB, NV))
        policy = np.zeros((CYCLE, n, NB, NV), bool) if keep_policy else None
        for k in range(CYCLE - 1, -1, -1):
            j = k + 1
            U = self._alive(bts, j)[:, :, None] * (float(PASS_TICK[j]) + V)
            flat = np.concatenate([U.reshape(n, NB * NV), np.zeros((n, 1), np.float32)], axis=1)
            q0 = np.take(flat, self._take0, axis=1).reshape(n, NB, NV)
            # a jump: Bm' = Bm + K, Vm' = K - g, whatever the velocity was
            q1 = np.zeros((n, NB), np.float32)
            for K, p in zip(self._ks, self._pk):
                vi = min(max(K - self.g, VMIN), VMAX) - VMIN
                top = NB - K
                if top > 0:
                    q1[:, :top] += p * U[:, K:, vi]
            jump = q1[:, :, None] > q0
            V = np.where(jump, q1[:, :, None], q0)
            if keep_policy:
                policy[k] = jump
        return V, policy

    def policy_for(self, bt: int) -> np.ndarray:
        """(CYCLE, NB, NV) bool: jump or not, for gap bottom ``bt``."""
        return np.unpackbits(self._packed(bt), axis=-1, count=NV).astype(bool)

    def _packed(self, bt: int) -> np.ndarray:
        # bit-packed along Vm: 130 gaps x 2 gravities would otherwise hold ~260 MB of decisions
        bt = int(bt)
        p = self._cache.get(bt)
        if p is None:
            p = np.packbits(self._sweep(np.array([bt]), keep_policy=True)[1][:, 0], axis=-1)
            self._cache[bt] = p
        return p

    def jump(self, bt: int, k: int, bm: int, vi: int) -> int:
        """The decision for gap bottom ``bt`` at cycle tick ``k``, bottom ``bm``, velocity index ``vi``."""
        return int(self._packed(bt)[k, bm, vi >> 3] >> (7 - (vi & 7)) & 1)


def cycle_tick(dt: np.ndarray) -> np.ndarray:
    """Tick k within the tree cycle from the observed distance (Dt = 270 - 25 k)."""
    return np.clip(np.rint((DT0 - np.asarray(dt, float)) / C.horz_speed), 0, CYCLE - 1).astype(np.intp)


class LookaheadPolicy:
    """Greedy on the cycle DP of each gravity; ``plans`` maps a gravity to its `CyclePlan`
    (a gravity without a plan, or 0 = not yet inferred, gets no jump)."""

    def __init__(self, plans: dict[int, CyclePlan]):
        self.plans = plans

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.atleast_2d(np.asarray(obs))
        if obs.shape[1] != 5:
            raise ValueError(f"the planner needs the 5-entry observation (gravity_obs='inferred'), "
                             f"got shape {obs.shape}")
        out = np.zeros(len(obs), np.int64)
        g = np.rint(obs[:, 4]).astype(int)
        k = cycle_tick(obs[:, 2])
        bm = np.clip(np.rint(obs[:, 1]).astype(int), 0, BM_MAX)
        vm = np.clip(np.rint(obs[:, 0]).astype(int), VMIN, VMAX) - VMIN
        bt = np.rint(obs[:, 3]).astype(int)
        for i in range(len(obs)):
            plan = self.plans.get(int(g[i]))
            if plan is not None:
                out[i] = plan.jump(bt[i], k[i], bm[i], vm[i])
        return out


# -- the model-based learner --------------------------------------------------------------------
class ModelBasedPlanner:
    """Learns gravity values, impulse and gap distributions from play; plans with `CyclePlan`
    (see the module docstring for what it knows a priori)."""

    def __init__(self, *, gamma: float = 0.97, prior: float = 1.0, iterations: int = 25,
                 warm_iterations: int = 10, seed: int = 0):
        if not 0 < gamma < 1 or prior <= 0 or iterations < 1 or warm_iterations < 1:
            raise ValueError(f"need 0 < gamma < 1, prior > 0, iterations >= 1, warm_iterations >= 1; got {gamma}, "
                             f"{prior}, {iterations}, {warm_iterations}")
        self.gamma, self.prior = float(gamma), float(prior)
        self.iterations, self.warm_iterations = int(iterations), int(warm_iterations)
        self.impulse_counts = np.zeros(KMAX + 1)
        self.gap_counts = np.zeros(C.screen_height - C.tree_gap + 1)
        self.gravities: set[int] = set()
        self.plans: dict[int, CyclePlan] = {}
        self.policy = LookaheadPolicy(self.plans)
        self.rng = np.random.default_rng(seed)
        self._last_bt: float | None = None

    def impulse_pmf(self) -> np.ndarray:
        c = self.impulse_counts + self.prior
        return c / c.sum()

    def gap_pmf(self) -> np.ndarray:
        seen = np.flatnonzero(self.gap_counts)
        if seen.size == 0:
            raise RuntimeError("no tree seen yet")
        p = self.gap_counts.copy()
        p[seen.min():seen.max() + 1] += self.prior / (seen.max() - seen.min() + 1)
        return p / p.sum()

    def observe(self, obs, action, next_obs, terminal) -> None:
        """Learn from one tick: the gap of a new tree, the impulse of a jump (once gravity is known)."""
        bt = float(obs[3])
        if bt != self._last_bt:
            self.gap_counts[int(round(bt))] += 1
            self._last_bt = bt
        g = int(round(float(next_obs[4])))
        if g > 0:
            self.gravities.add(g)
        if action == 1 and g > 0 and not terminal:
            K = int(round(float(next_obs[0]))) + g
            if 0 <= K <= KMAX:
                self.impulse_counts[K] += 1

    def replan(self) -> None:
        """Re-solve each seen gravity's plan with the current model (warm-started from its last W)."""
        gaps, imp = self.gap_pmf(), self.impulse_pmf()
        for g in sorted(self.gravities):
            old = self.plans.get(g)
            self.plans[g] = CyclePlan(g, imp, gaps, self.gamma, W=None if old is None else old.W,
                                      iterations=self.iterations if old is None else self.warm_iterations)

    def act(self, obs) -> int:
        return int(self.policy(np.asarray(obs)[None, :])[0])


def train_model_based(learner: ModelBasedPlanner, env_id: str, *, games: int, seed: int,
                      max_ticks_per_game: int = 20_000) -> dict:
    if games < 1:
        raise ValueError(f"budget must be >= 1 game, got {games}")
    env = gym.make(env_id, gravity_obs="inferred", max_episode_steps=max_ticks_per_game)
    obs, _ = env.reset(seed=seed)
    learner._last_bt = None
    learner.observe(obs, 0, obs, False)  # the first tree's gap, so that there is something to plan on
    replan_at = {2 ** i for i in range(20)}
    scores, gravs, ticks = [], [], 0
    for game in range(1, games + 1):
        done, info = False, {"score": 0}
        while not done:
            a = learner.act(obs)
            nxt, r, term, trunc, info = env.step(a)
            learner.observe(obs, a, nxt, term)
            obs, done = nxt, term or trunc
            ticks += 1
        scores.append(info["score"])
        gravs.append(env.unwrapped.game.gravity)
        if game in replan_at or game == games:
            learner.replan()
        obs, _ = env.reset()
        learner._last_bt = None
    env.close()
    return {"scores": np.asarray(scores), "gravity": np.asarray(gravs), "ticks": ticks}


# -- runners -------------------------------------------------------------------------------------
def run_planner(env_id: str, *, seed: int, budget: int | None = None, **hyperparameters) -> dict:
    """Plan with the game's true model (no learning; ``budget`` must be None or 0), then evaluate."""
    from robomaze.agents.swingy import EVAL_GAMES, eval_report, evaluate, score_metrics

    if budget not in (None, 0):
        raise ValueError(f"the planner does not train: budget must be None or 0, got {budget!r}")
    hp = dict(hyperparameters)
    eval_games = int(hp.pop("eval_games", EVAL_GAMES))
    per_game = bool(hp.pop("per_game", False))
    eval_max_ticks = hp.pop("eval_max_ticks", None)
    gamma = float(hp.pop("gamma", 0.97))
    iterations = int(hp.pop("iterations", 25))
    if hp:
        raise ValueError(f"unknown planner hyperparameters {sorted(hp)}: known are eval_games, per_game, "
                         f"eval_max_ticks, gamma, iterations")
    if eval_games < 100:
        raise ValueError(f"eval_games must be >= 100 (the benchmark's fixed evaluation), got {eval_games}")
    t0 = time.perf_counter()
    plans = {g: CyclePlan(g, poisson_pmf(), uniform_gaps(), gamma, iterations=iterations) for g in C.gravities}
    plan_s = time.perf_counter() - t0
    metrics = score_metrics(evaluate(LookaheadPolicy(plans), env_id, n_games=eval_games, max_ticks=eval_max_ticks),
                            per_game)
    metrics.update(train_s=round(plan_s, 2), plan_iterations={str(g): p.iterations for g, p in plans.items()})
    return {"metrics": metrics, "budget": 0, "budget_unit": "games", **eval_report(metrics, eval_max_ticks)}


def run_model_based(env_id: str, *, seed: int, budget: int | None = None, **hyperparameters) -> dict:
    """Train `ModelBasedPlanner` for ``budget`` games (default 20), then evaluate its plan."""
    from robomaze.agents.swingy import EVAL_GAMES, eval_report, evaluate, learning_curve, score_metrics

    hp = dict(hyperparameters)
    eval_games = int(hp.pop("eval_games", EVAL_GAMES))
    per_game = bool(hp.pop("per_game", False))
    eval_max_ticks = hp.pop("eval_max_ticks", None)
    if eval_games < 100:
        raise ValueError(f"eval_games must be >= 100 (the benchmark's fixed evaluation), got {eval_games}")
    games = 20 if budget is None else int(budget)
    learner = ModelBasedPlanner(seed=seed, **hp)
    t0 = time.perf_counter()
    log = train_model_based(learner, env_id, games=games, seed=seed)
    train_s = time.perf_counter() - t0
    metrics = score_metrics(evaluate(learner.policy, env_id, n_games=eval_games, max_ticks=eval_max_ticks),
                            per_game)
    imp = learner.impulse_pmf()
    metrics.update(train_ticks=int(log["ticks"]), train_s=round(train_s, 2),
                   learning_curve=learning_curve(log["scores"]),
                   learned_gravities=sorted(learner.gravities),
                   learned_impulse_mean=float((np.arange(KMAX + 1) * imp).sum()),
                   impulse_samples=int(learner.impulse_counts.sum()))
    return {"metrics": metrics, "budget": games, "budget_unit": "games", **eval_report(metrics, eval_max_ticks)}


def make_policy(env, agent: str, *, seed: int, budget: int | None = None, **hyperparameters):
    """The catalog's video hook for ``planner`` and ``model-based``: plan (or train and
    plan) as `run_planner` / `run_model_based` do, then act greedily in one
    hidden-gravity game through `robomaze.agents.swingy.InferredGravityPolicy`."""
    from robomaze.agents.swingy import InferredGravityPolicy

    hp = dict(hyperparameters)
    for k in ("eval_games", "per_game", "eval_max_ticks"):
        hp.pop(k, None)
    if agent == "planner":
        if budget not in (None, 0):
            raise ValueError(f"the planner does not train: budget must be None or 0, got {budget!r}")
        gamma, iterations = float(hp.pop("gamma", 0.97)), int(hp.pop("iterations", 25))
        if hp:
            raise ValueError(f"unknown planner hyperparameters {sorted(hp)}: known are gamma, iterations")
        greedy = LookaheadPolicy({g: CyclePlan(g, poisson_pmf(), uniform_gaps(), gamma, iterations=iterations)
                                  for g in C.gravities})
    elif agent == "model-based":
        learner = ModelBasedPlanner(seed=seed, **hp)
        train_model_based(learner, env.spec.id if env.spec is not None else "robomaze/SwingyMonkey-v0",
                          games=20 if budget is None else int(budget), seed=seed)
        greedy = learner.policy
    else:
        raise ValueError(f"no video policy for Swingy agent {agent!r}")
    return InferredGravityPolicy(greedy)
