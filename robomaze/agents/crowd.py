"""Runners of the pedestrian family (catalog signature: ``fn(env_id, *, seed, budget, **hp)``).

Every runner builds its env through ``gym.make(env_id, ...)``, trains (or not)
and evaluates on ``episodes`` episodes of the env's own decision budget (700
decisions room, 80 corridor), all agents moved through the batched view of the
shared-policy env (``env.unwrapped.crowd.step_array``).

Same starts for every agent: `eval_starts` gives the episode seeds of an
evaluation (``EVAL_SEED_BASE + 1000 seed + episode``), so greedy, random, social
force and every learner run from the same positions and headings for a given
seed. Training draws its episode seeds below ``EVAL_SEED_BASE`` (`TRAIN_SEED_MAX`),
so training and evaluation starts are disjoint by construction.

One measurement (`robomaze.crowd.metrics.run_metrics`), computed from the
trajectory for every agent, social force included: ``score`` (arrived fraction
x (1 - contact share), the ranked metric), ``arrived_fraction``,
``crashes_per_agent``, ``agent_contacts``, ``wall_contacts``, ``overlap_max_m``,
``contact_share``, ``evacuation_time_s`` with ``censored`` (fraction of episodes
that ran out of budget: the time is then the budget, a lower bound),
``exit_flow_pps`` (while a queue stands at the door; None in the corridor),
``path_length_m`` (every agent) and ``path_length_arrived_m``,
``crossing_success`` (fraction of episodes in which every agent arrived: the
corridor's success), averaged over episodes (None where no episode had one).

``social-force`` is not a policy over the five actions: it simulates the same
start positions with the Helbing-Farkas-Vicsek model at 0.01 s for the same
simulated time, sampled every 0.2 s, and is measured by the same function at its
own radius (its discs may overlap: ``overlap_max_m`` says by how much).
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from robomaze.crowd import greedy_from_obs
from robomaze.crowd.metrics import TraceRecorder, run_metrics, social_force_trace
from robomaze.crowd.social_force import HFVParams, SocialForce

SUMMARY_KEYS = ("score", "arrived_fraction", "evacuation_time_s", "exit_flow_pps", "queue_s", "path_length_m",
                "path_length_arrived_m", "crashes_per_agent", "agent_contacts", "wall_contacts", "overlap_max_m",
                "contact_share", "exit_flow_10_90_pps")
_DEFAULT_PROTOTYPES = {"room": 4096, "corridor": 8192}  # seeds/000 slide 31
EVAL_SEED_BASE = 1_000_000_000
TRAIN_SEED_MAX = EVAL_SEED_BASE  # training episode seeds are drawn from [0, TRAIN_SEED_MAX)


def eval_starts(seed: int, episodes: int) -> list[int]:
    """The episode seeds every agent is evaluated on for ``seed``."""
    if not 0 <= int(seed) < 1_000_000:
        raise ValueError(f"seed must lie in [0, 1e6) for evaluation starts, got {seed}")
    return [EVAL_SEED_BASE + 1000 * int(seed) + e for e in range(int(episodes))]


def make_crowd(env_id: str, n_agents: int | None = None, **env_kwargs):
    """The PettingZoo crowd under a shared-policy Gymnasium id."""
    import robomaze  # noqa: F401  (registers the envs)

    kw = dict(env_kwargs)
    if n_agents is not None:
        kw["n_agents"] = int(n_agents)
    env = gym.make(env_id, **kw)
    return env.unwrapped.crowd


def _summarise(rows: list[dict]) -> dict:
    out = {}
    for k in SUMMARY_KEYS:
        xs = [r[k] for r in rows if r.get(k) is not None]
        out[k] = float(np.mean(xs)) if xs else None
    out["crossing_success"] = float(np.mean([r["all_arrived"] for r in rows]))
    out["censored"] = float(np.mean([r["censored"] for r in rows]))
    out["arrived_fraction_min"] = float(np.min([r["arrived_fraction"] for r in rows]))
    out["episodes"] = len(rows)
    out["n_agents"] = rows[0]["n_agents"]
    out["radius_m"] = rows[0]["radius_m"]
    out["per_episode_score"] = [float(r["score"]) for r in rows]
    return out


def evaluate(env_id: str, policy, *, seed: int, episodes: int = 3, n_agents: int | None = None,
             env_kwargs: dict | None = None, traces: bool = False):
    """Run a policy for every agent on the starts `eval_starts(seed, episodes)`;
    summary metrics (and the traces when asked). ``policy`` is
    ``fn(obs (m, D)) -> actions (m,)``, or an object with ``act(obs, agents)``
    (``agents``: the indices of the rows) and ``bind(crowd)``, called after every
    reset (a learner with one table per agent assigns them there)."""
    crowd = make_crowd(env_id, n_agents, **dict(env_kwargs or {}))
    bind = getattr(policy, "bind", None)
    act_fn = policy.act if bind is not None else (lambda o, idx: policy(o))
    rows, trs = [], []
    for s in eval_starts(seed, episodes):
        crowd.reset(seed=s)
        if bind is not None:
            bind(crowd)
        w = crowd.world
        rec = TraceRecorder(w, budget_s=crowd.max_cycles * w.dt)
        rec.sample()
        obs = crowd._last_obs
        for _ in range(crowd.max_cycles):
            live = np.flatnonzero(w.active)
            if not len(live):
                break
            act = np.full(w.n, 4)
            act[live] = act_fn(obs[live], live)
            obs, *_ = crowd.step_array(act)
            rec.sample()
        tr = rec.trace()
        rows.append(run_metrics(tr))
        if traces:
            trs.append(tr)
    out = _summarise(rows)
    out["eval_starts"] = [eval_starts(seed, episodes)[0], episodes]
    return (out, trs) if traces else out


def _episodes(hp: dict, default: int = 3) -> int:
    e = int(hp.pop("episodes", default))
    if e < 1:
        raise ValueError(f"episodes must be >= 1, got {e}")
    return e


def _no_extra(hp: dict, runner: str) -> None:
    if hp:
        raise ValueError(f"{runner}: unknown hyperparameter(s) {sorted(hp)}")


# ------------------------------------------------------------------ baselines
def run_random(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    episodes, n = _episodes(hp), hp.pop("n_agents", None)
    _no_extra(hp, "random")
    rng = np.random.default_rng(seed + 17)
    m = evaluate(env_id, lambda o: rng.integers(0, 5, len(o)), seed=seed, episodes=episodes, n_agents=n)
    return {"metrics": m, "budget": 0, "budget_unit": "episodes"}


def run_greedy(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    episodes, n = _episodes(hp), hp.pop("n_agents", None)
    cruise = float(hp.pop("cruise", 1.34))
    _no_extra(hp, "greedy")
    m = evaluate(env_id, lambda o: greedy_from_obs(o, cruise=cruise), seed=seed, episodes=episodes, n_agents=n)
    return {"metrics": m, "budget": 0, "budget_unit": "episodes"}


def social_force_evaluate(env_id: str, *, seed: int, episodes: int = 3, n_agents: int | None = None,
                          params: HFVParams | None = None, radius: float = 0.25, traces: bool = False):
    """HFV on the starts `eval_starts(seed, episodes)`, measured by `run_metrics`."""
    crowd = make_crowd(env_id, n_agents)
    rows, trs = [], []
    for s in eval_starts(seed, episodes):
        crowd.reset(seed=s)
        sf = SocialForce(crowd.scenario, crowd.world.pos, params=params, radius=radius)
        tr = social_force_trace(sf, crowd.max_cycles * crowd.world.dt, crowd.world.dt)
        rows.append(run_metrics(tr))
        trs.append(tr)
    m = _summarise(rows)
    m["eval_starts"] = [eval_starts(seed, episodes)[0], episodes]
    return (m, trs) if traces else m


def run_social_force(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    """HFV 2000 on the env's start positions (the same starts as every agent).
    Hyperparameters: ``v0`` (desired speed, 1.34 m/s, Weidmann's free speed),
    ``radius`` (0.25 m: HFV's body diameter 0.5 m; reported as ``radius_m``),
    ``dt`` (0.01 s). At the kinematic world's r = 0.3 m a lone pedestrian stalls
    in the 0.8 m door: at its centre the two jambs push back with 2 x 144 N, as
    much as the drive m v0 / tau (288 N even at v0 = 1.8 m/s); see
    envs/pedestrians/README.md."""
    episodes, n = _episodes(hp), hp.pop("n_agents", None)
    params = HFVParams(v0=float(hp.pop("v0", 1.34)), dt=float(hp.pop("dt", 0.01)))
    radius = float(hp.pop("radius", 0.25))
    _no_extra(hp, "social-force")
    m = social_force_evaluate(env_id, seed=seed, episodes=episodes, n_agents=n, params=params, radius=radius)
    m["v0"] = params.v0
    return {"metrics": m, "budget": 0, "budget_unit": "episodes"}


# ------------------------------------------------------------------ VQ learners
# Learning episodes of a whole training run (all iterations together: the
# iterative schemes split it evenly, so every scheme sees the same experience),
# random-walk episodes gathered for the first GLA, and policy reuse of the
# greedy pi_0 (seeds/000 slide 49 uses it in the corridor only).
VQ_DEFAULTS = {"room": dict(episodes=600, walks=15, reuse=0.0, train_agents=36),
               "corridor": dict(episodes=1500, walks=100, reuse=0.5, train_agents=8)}


def _vq_setup(env_id: str, hp: dict, budget: int | None, iterations: int = 1):
    from robomaze.agents.vq import QConfig

    scen = gym.spec(env_id).kwargs["scenario"]
    d = VQ_DEFAULTS[scen]
    train_agents = int(hp.pop("train_agents", d["train_agents"]))
    per_iter = max(1, d["episodes"] // iterations)
    amin = hp.pop("alpha_min", 0.02)
    cfg = QConfig(episodes=int(budget) if budget is not None else int(hp.pop("train_episodes", per_iter)),
                  max_cycles=int(hp.pop("learn_cycles", 150 if scen == "room" else 80)),
                  alpha=float(hp.pop("alpha", 0.2)), gamma=float(hp.pop("gamma", 0.99)),
                  eps_start=float(hp.pop("eps_start", 0.3)), eps_end=float(hp.pop("eps_end", 0.02)),
                  reuse=float(hp.pop("reuse", d["reuse"])), alpha_min=None if amin is None else float(amin),
                  team=float(hp.pop("team", 0.0)))
    if cfg.episodes < 1:
        raise ValueError(f"budget must be >= 1 training episode, got {cfg.episodes}")
    k = int(hp.pop("n_prototypes", _DEFAULT_PROTOTYPES[scen]))
    walks = int(hp.pop("walk_episodes", d["walks"]))
    if walks < 1:
        raise ValueError(f"walk_episodes must be >= 1, got {walks}")
    shared = hp.pop("shared", False)
    if not isinstance(shared, bool):
        raise ValueError(f"shared must be true or false, got {shared!r}")
    return scen, train_agents, cfg, k, walks, shared


def _finish(env_id, learner, sch, *, seed, episodes, n_eval, train_s, cfg) -> dict:
    m = evaluate(env_id, learner, seed=seed, episodes=episodes, n_agents=n_eval)
    last = [h["arrived"] for h in sch.iterations[-1][-10:]]
    m.update(train_s=round(train_s, 1), prototypes=int(learner.vq.size), shared=learner.shared,
             q_tables=learner.n_tables, train_last10_arrived=float(np.mean(last)), iterations=len(sch.iterations))
    arrived = np.array([h["arrived"] for it in sch.iterations for h in it], dtype=float)
    m["learning_curve"] = [float(b.mean()) for b in np.array_split(arrived, min(50, arrived.size))] \
        if arrived.size else []
    total = sum(len(h) for h in sch.iterations)
    return {"metrics": m, "budget": total, "budget_unit": "episodes", "learner": learner, "scheme": sch}


def run_vqql(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    """``budget`` = training episodes (600 room / 1500 corridor); ``shared``
    (False: one Q-table per training agent, the source; True: parameter
    sharing), ``train_agents`` (36 room, 8 corridor), ``n_prototypes``,
    ``team`` (0: each agent learns from its own reward, the source; up to 1:
    from the crowd's mean reward, robomaze's option, `QConfig.team`)."""
    from robomaze.agents.vq import vqql

    episodes, n_eval = _episodes(hp), hp.pop("n_agents", None)
    scen, n_train, cfg, k, walks, shared = _vq_setup(env_id, hp, budget)
    _no_extra(hp, "vqql")
    t0 = time.perf_counter()
    sch = vqql(lambda: make_crowd(env_id, n_train, max_cycles=cfg.max_cycles), n_prototypes=k, cfg=cfg,
               seed=seed, walk_episodes=walks, shared=shared)
    return _finish(env_id, sch.learner, sch, seed=seed, episodes=episodes, n_eval=n_eval,
                   train_s=time.perf_counter() - t0, cfg=cfg)


def run_itvqql(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    """``budget`` = training episodes per iteration (default: the scheme's total,
    600 room / 1500 corridor, split over the iterations); ``iterations`` (3),
    ``transfer`` (True), ``shared`` (False)."""
    from robomaze.agents.vq import itvqql

    episodes, n_eval = _episodes(hp), hp.pop("n_agents", None)
    iters, transfer = int(hp.pop("iterations", 3)), bool(hp.pop("transfer", True))
    if iters < 1:
        raise ValueError(f"iterations must be >= 1, got {iters}")
    scen, n_train, cfg, k, walks, shared = _vq_setup(env_id, hp, budget, iters)
    _no_extra(hp, "itvqql")
    t0 = time.perf_counter()
    sch = itvqql(lambda: make_crowd(env_id, n_train, max_cycles=cfg.max_cycles), n_prototypes=k, cfg=cfg,
                 seed=seed, iterations=iters, transfer=transfer, walk_episodes=walks, shared=shared)
    return _finish(env_id, sch.learner, sch, seed=seed, episodes=episodes, n_eval=n_eval,
                   train_s=time.perf_counter() - t0, cfg=cfg)


def run_invqql(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    """``budget`` = training episodes per iteration (default: 600 room / 1500
    corridor split over the iterations); ``iterations`` (9,
    `robomaze.agents.vq.INVQQL_ITERATIONS`): agents grow to ``train_agents`` and
    the neighbours observed grow by one per iteration up to the scenario's k
    (`robomaze.agents.vq.invqql_plan`); ``transfer`` (True), ``shared`` (False)."""
    from robomaze.agents.vq import INVQQL_ITERATIONS, invqql, invqql_plan

    episodes, n_eval = _episodes(hp), hp.pop("n_agents", None)
    iters = int(hp.pop("iterations", INVQQL_ITERATIONS))
    transfer = bool(hp.pop("transfer", True))
    scen, n_train, cfg, k, walks, shared = _vq_setup(env_id, hp, budget, iters)
    _no_extra(hp, "invqql")
    k_max = make_crowd(env_id, 2).scenario.k_neighbours
    plan = invqql_plan(n_train, k_max, iters)
    t0 = time.perf_counter()
    sch = invqql(lambda n: make_crowd(env_id, n, max_cycles=cfg.max_cycles), n_prototypes=k, cfg=cfg, seed=seed,
                 plan=plan, transfer=transfer, walk_episodes=walks, shared=shared)
    out = _finish(env_id, sch.learner, sch, seed=seed, episodes=episodes, n_eval=n_eval,
                  train_s=time.perf_counter() - t0, cfg=cfg)
    out["metrics"]["plan"] = [list(p) for p in plan]
    return out


# ------------------------------------------------------------------ PPO
PPO_DEFAULTS = dict(n_steps=256, batch_size=1024, n_epochs=4, learning_rate=3e-4, gamma=0.99, gae_lambda=0.95,
                    ent_coef=0.01, clip_range=0.2, policy_kwargs=dict(net_arch=[64, 64]))
PPO_BUDGET = 1_000_000  # agent decisions (env steps summed over the crowd's agents)


def run_ppo(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    """SB3 PPO with one policy shared by every agent (parameter sharing): the
    crowd is an SB3 VecEnv with one slot per agent (`CrowdVecEnv`), so one
    decision of the whole crowd is one vectorised step and every agent's
    transition trains the same network. ``train_agents`` (18 room, 8
    corridor), ``learn_cycles`` (150 / 80 decisions per training episode),
    ``budget`` agent decisions (default `PPO_BUDGET` = 10^6); evaluated with the
    deterministic policy on the same starts as every agent."""
    import torch
    from stable_baselines3 import PPO

    episodes, n_eval = _episodes(hp), hp.pop("n_agents", None)
    scen = gym.spec(env_id).kwargs["scenario"]
    n_train = int(hp.pop("train_agents", 18 if scen == "room" else 8))
    learn_cycles = int(hp.pop("learn_cycles", 150 if scen == "room" else 80))
    steps = PPO_BUDGET if budget is None else int(budget)
    if steps < 1:
        raise ValueError(f"budget must be >= 1 agent decision, got {steps}")
    ppo_hp = {**PPO_DEFAULTS, **hp}
    torch.set_num_threads(1)
    venv = CrowdVecEnv(make_crowd(env_id, n_train, max_cycles=learn_cycles), seed=seed)
    model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **ppo_hp)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, progress_bar=False)
    train_s = time.perf_counter() - t0
    m = evaluate(env_id, lambda o: model.predict(o, deterministic=True)[0], seed=seed, episodes=episodes,
                 n_agents=n_eval)
    m.update(train_s=round(train_s, 1), train_steps_per_s=round(steps / max(train_s, 1e-9), 1),
             train_agents=n_train, learning_curve=venv.curve())
    return {"metrics": m, "budget": steps, "budget_unit": "agent decisions", "model": model}


def _vecenv_base():
    from stable_baselines3.common.vec_env import VecEnv

    return VecEnv


class CrowdVecEnv(_vecenv_base()):
    """A pedestrian crowd as an SB3 ``VecEnv`` with one slot per agent: the
    standard way to train one shared policy on a parallel multi-agent env
    (SuperSuit's pettingzoo-to-vec-env does the same). An agent that arrives
    reports ``done`` once; until the crowd resets its slot shows zeros, earns 0
    and its actions are ignored. When every agent has arrived or the episode's
    decisions are up, every slot is done (a time-limit truncation for those
    still walking) and the crowd resets from its own RNG."""

    render_mode = None

    def __init__(self, crowd, *, seed: int = 0):
        import gymnasium.spaces as sp

        self.crowd = crowd
        n = crowd.world.n
        super().__init__(n, crowd.observation_space(crowd.possible_agents[0]), sp.Discrete(5))
        self._rng = np.random.default_rng(seed)
        self._act = np.full(n, 4, dtype=np.int64)
        self._hist: list[float] = []

    def _reset_crowd(self) -> np.ndarray:
        from robomaze.agents.vq import TRAIN_SEED_MAX

        self.crowd.reset(seed=int(self._rng.integers(TRAIN_SEED_MAX)))
        return self.crowd._last_obs.copy()

    def reset(self):
        return self._reset_crowd()

    def step_async(self, actions):
        self._act = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)

    def step_wait(self):
        w = self.crowd.world
        was = w.active.copy()
        obs, rew, arrived, trunc, _ = self.crowd.step_array(self._act)
        obs = obs.copy()
        rew = np.where(was, rew, 0.0).astype(np.float32)
        dones = arrived & was
        infos = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = obs[i].copy()
        if trunc or not w.active.any():
            self._hist.append(float((w.arrival_step >= 0).mean()))
            for i in np.flatnonzero(w.active):
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = True
            dones = np.ones(self.num_envs, dtype=bool)
            obs = self._reset_crowd()
        return obs, rew, dones, infos

    def curve(self) -> list[float]:
        """Fraction arrived per training episode, in up to 50 bins."""
        h = np.asarray(self._hist)
        return [float(b.mean()) for b in np.array_split(h, min(50, h.size))] if h.size else []

    def close(self):
        return None

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name)] * len(self._idx(indices))

    def set_attr(self, attr_name, value, indices=None):
        setattr(self, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self, method_name)(*args, **kwargs) for _ in self._idx(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._idx(indices))

    def seed(self, seed=None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        return [seed] * self.num_envs

    def _idx(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else list(indices)


# ------------------------------------------------------------------ video hook
class SharedPolicy:
    """Feeds a batch policy ``policy(obs (m, D)) -> actions (m,)`` the one agent's
    view the shared-policy Gymnasium env shows per step (the catalog's
    ``policy_fn(obs, info)`` signature)."""

    def __init__(self, policy):
        self.policy = policy

    def __call__(self, obs, info) -> int:
        return int(np.asarray(self.policy(np.asarray(obs, np.float32)[None, :]))[0])


class _TableActs:
    """A learner with one table per agent behind the shared-policy video env,
    which names the agent whose view it shows (``info["agent"]``): agent i acts
    on table i, or on table i mod the number of tables in a larger crowd."""

    def __init__(self, learner):
        self.learner = learner

    def __call__(self, obs, info) -> int:
        L = self.learner
        L.table_of = np.arange(L.n_tables)
        i = int(info.get("agent", 0)) % L.n_tables
        return int(L.act(np.asarray(obs, np.float32)[None, :], np.array([i]))[0])


def make_policy(env, agent: str, *, seed: int, budget: int | None = None, **hyperparameters):
    """The catalog's video hook for ``greedy``, ``random`` and the VQ learners: the
    baselines act at once; a learner trains as its runner does (its own
    evaluation included), then acts greedily on its Q table."""
    env_id = env.spec.id if env.spec is not None else None
    hp = dict(hyperparameters)
    hp.pop("episodes", None)
    hp.pop("n_agents", None)
    if agent == "greedy":
        cruise = float(hp.pop("cruise", 1.34))
        _no_extra(hp, "greedy")
        return SharedPolicy(lambda o: greedy_from_obs(o, cruise=cruise))
    if agent == "random":
        _no_extra(hp, "random")
        rng = np.random.default_rng(seed + 17)
        return SharedPolicy(lambda o: rng.integers(0, 5, len(o)))
    runners = {"vqql": run_vqql, "itvqql": run_itvqql, "invqql": run_invqql}
    if agent not in runners:
        raise ValueError(f"no video policy for pedestrian agent {agent!r}")
    if env_id is None:
        raise ValueError("the env has no spec: make it with gym.make(<pedestrian id>)")
    learner = runners[agent](env_id, seed=seed, budget=budget, episodes=1, **hp)["learner"]
    return SharedPolicy(learner.act) if learner.shared else _TableActs(learner)
