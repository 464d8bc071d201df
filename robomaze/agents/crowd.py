"""Runners of the pedestrian family (catalog signature: ``fn(env_id, *, seed, budget, **hp)``).

Every runner builds its env through ``gym.make(env_id, ...)``, trains (or not)
and evaluates on ``episodes`` episodes of the env's own decision budget (700
decisions room, 80 corridor), all agents moved by the same policy through the
batched view of the shared-policy env (``env.unwrapped.crowd.step_array``).
The metrics are the same code for every agent (`robomaze.crowd.metrics`):
``arrived_fraction``, ``evacuation_time_s`` (last arrival, or the whole budget
when someone never arrived), ``exit_flow_pps`` (steady arrival flow through the
door), ``mean_path_length_m`` (of the agents that arrived), ``crashes`` (wall +
agent), ``crossing_success`` (fraction of episodes in which every agent
arrived: the corridor's success), averaged over episodes.

``social-force`` is not a policy over the five actions: it simulates the same
start positions with the Helbing-Farkas-Vicsek model at 0.01 s for the same
simulated time and is scored by the same metrics.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from robomaze.crowd import greedy_from_obs
from robomaze.crowd.metrics import TraceRecorder, run_metrics, social_force_trace
from robomaze.crowd.social_force import HFVParams, SocialForce

SUMMARY_KEYS = ("arrived_fraction", "evacuation_time_s", "exit_flow_pps", "mean_path_length_m", "crashes",
                "crashes_wall", "crashes_agent")
_DEFAULT_PROTOTYPES = {"room": 4096, "corridor": 8192}  # seeds/000 slide 31


def make_crowd(env_id: str, n_agents: int | None = None, **env_kwargs):
    """The PettingZoo crowd under a shared-policy Gymnasium id."""
    import robomaze  # noqa: F401  (registers the envs)

    kw = dict(env_kwargs)
    if n_agents is not None:
        kw["n_agents"] = int(n_agents)
    env = gym.make(env_id, **kw)
    return env.unwrapped.crowd


def _summarise(rows: list[dict]) -> dict:
    out = {k: float(np.mean([r[k] for r in rows])) for k in SUMMARY_KEYS}
    out["crashes"] = float(np.mean([r["crashes"] for r in rows]))
    out["crossing_success"] = float(np.mean([r["all_arrived"] for r in rows]))
    out["arrived_fraction_min"] = float(np.min([r["arrived_fraction"] for r in rows]))
    out["episodes"] = len(rows)
    out["n_agents"] = rows[0]["n_agents"]
    return out


def evaluate(env_id: str, policy, *, seed: int, episodes: int = 3, n_agents: int | None = None,
             env_kwargs: dict | None = None, traces: bool = False):
    """Run ``policy(obs (m, D)) -> actions (m,)`` for every agent; summary metrics
    (and the traces when asked)."""
    crowd = make_crowd(env_id, n_agents, **dict(env_kwargs or {}))
    rng = np.random.default_rng(seed)
    rows, trs = [], []
    for ep in range(episodes):
        crowd.reset(seed=int(rng.integers(2**31 - 1)))
        w = crowd.world
        rec = TraceRecorder(w)
        rec.sample()
        obs = crowd._last_obs
        for _ in range(crowd.max_cycles):
            live = np.flatnonzero(w.active)
            if not len(live):
                break
            act = np.full(w.n, 4)
            act[live] = policy(obs[live])
            obs, *_ = crowd.step_array(act)
            rec.sample()
        tr = rec.trace()
        tr.duration = crowd.max_cycles * w.dt if w.active.any() else tr.duration
        rows.append(run_metrics(tr))
        if traces:
            trs.append(tr)
    out = _summarise(rows)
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


def run_social_force(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    """HFV 2000 on the env's start positions. Hyperparameters: ``v0`` (desired
    speed, 1.34 m/s, Weidmann's free speed), ``radius`` (0.25 m: HFV's body
    diameter 0.5 m), ``dt`` (0.01 s). At the kinematic world's r = 0.3 m a lone
    pedestrian stalls in the 0.8 m door: at its centre the two jambs push back
    with 2 x 144 N, as much as the drive m v0 / tau (288 N even at v0 = 1.8 m/s);
    see envs/pedestrians/README.md."""
    episodes, n = _episodes(hp), hp.pop("n_agents", None)
    params = HFVParams(v0=float(hp.pop("v0", 1.34)), dt=float(hp.pop("dt", 0.01)))
    radius = float(hp.pop("radius", 0.25))
    _no_extra(hp, "social-force")
    crowd = make_crowd(env_id, n)
    rng = np.random.default_rng(seed)
    rows = []
    for ep in range(episodes):
        crowd.reset(seed=int(rng.integers(2**31 - 1)))
        sf = SocialForce(crowd.scenario, crowd.world.pos, params=params, radius=radius)
        tr = social_force_trace(sf, crowd.max_cycles * crowd.world.dt, crowd.world.dt)
        tr.duration = crowd.max_cycles * crowd.world.dt if sf.active.any() else tr.duration
        rows.append(run_metrics(tr))
    m = _summarise(rows)
    m["v0"], m["radius"] = params.v0, radius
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
                  reuse=float(hp.pop("reuse", d["reuse"])), alpha_min=None if amin is None else float(amin))
    if cfg.episodes < 1:
        raise ValueError(f"budget must be >= 1 training episode, got {cfg.episodes}")
    k = int(hp.pop("n_prototypes", _DEFAULT_PROTOTYPES[scen]))
    walks = int(hp.pop("walk_episodes", d["walks"]))
    if walks < 1:
        raise ValueError(f"walk_episodes must be >= 1, got {walks}")
    return scen, train_agents, cfg, k, walks


def _finish(env_id, learner, sch, *, seed, episodes, n_eval, train_s, cfg) -> dict:
    m = evaluate(env_id, learner.act, seed=seed + 999, episodes=episodes, n_agents=n_eval)
    last = [h["arrived"] for h in sch.iterations[-1][-10:]]
    m.update(train_s=round(train_s, 1), prototypes=int(learner.vq.size),
             train_last10_arrived=float(np.mean(last)), iterations=len(sch.iterations))
    total = sum(len(h) for h in sch.iterations)
    arrived = np.array([h["arrived"] for it in sch.iterations for h in it], dtype=float)
    m["learning_curve"] = [float(b.mean()) for b in np.array_split(arrived, min(50, arrived.size))] \
        if arrived.size else []
    return {"metrics": m, "budget": total, "budget_unit": "episodes", "learner": learner, "scheme": sch}


def run_vqql(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    from robomaze.agents.vq import vqql

    episodes, n_eval = _episodes(hp), hp.pop("n_agents", None)
    scen, n_train, cfg, k, walks = _vq_setup(env_id, hp, budget)
    _no_extra(hp, "vqql")
    t0 = time.perf_counter()
    sch = vqql(lambda: make_crowd(env_id, n_train, max_cycles=cfg.max_cycles), n_prototypes=k, cfg=cfg,
               seed=seed, walk_episodes=walks)
    return _finish(env_id, sch.learner, sch, seed=seed, episodes=episodes, n_eval=n_eval,
                   train_s=time.perf_counter() - t0, cfg=cfg)


def run_itvqql(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    """``budget`` = training episodes per iteration (default: the scheme's total,
    600 room / 1500 corridor, split over the iterations); ``iterations`` (3),
    ``transfer`` (True)."""
    from robomaze.agents.vq import itvqql

    episodes, n_eval = _episodes(hp), hp.pop("n_agents", None)
    iters, transfer = int(hp.pop("iterations", 3)), bool(hp.pop("transfer", True))
    if iters < 1:
        raise ValueError(f"iterations must be >= 1, got {iters}")
    scen, n_train, cfg, k, walks = _vq_setup(env_id, hp, budget, iters)
    _no_extra(hp, "itvqql")
    t0 = time.perf_counter()
    sch = itvqql(lambda: make_crowd(env_id, n_train, max_cycles=cfg.max_cycles), n_prototypes=k, cfg=cfg,
                 seed=seed, iterations=iters, transfer=transfer, walk_episodes=walks)
    return _finish(env_id, sch.learner, sch, seed=seed, episodes=episodes, n_eval=n_eval,
                   train_s=time.perf_counter() - t0, cfg=cfg)


def run_invqql(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    """``budget`` = training episodes per iteration (default: 600 room / 1500
    corridor split over the iterations); agents added per iteration
    (``agents``, default room [9, 18, 36], corridor [2, 4, 8]), neighbours observed
    growing 1, 2, ... up to the scenario's k; ``transfer`` (True)."""
    from robomaze.agents.vq import invqql

    episodes, n_eval = _episodes(hp), hp.pop("n_agents", None)
    scen = gym.spec(env_id).kwargs["scenario"]
    agents = [int(a) for a in hp.pop("agents", [9, 18, 36] if scen == "room" else [2, 4, 8])]
    if not agents or min(agents) < 1:
        raise ValueError(f"agents must be a non-empty list of crowd sizes >= 1, got {agents}")
    transfer = bool(hp.pop("transfer", True))
    scen, n_train, cfg, k, walks = _vq_setup(env_id, hp, budget, len(agents))
    _no_extra(hp, "invqql")
    k_max = make_crowd(env_id, 2).scenario.k_neighbours
    t0 = time.perf_counter()
    sch = invqql(lambda n: make_crowd(env_id, n, max_cycles=cfg.max_cycles), n_prototypes=k, cfg=cfg, seed=seed,
                 agents=agents, k_max=k_max, transfer=transfer, walk_episodes=walks)
    return _finish(env_id, sch.learner, sch, seed=seed, episodes=episodes, n_eval=n_eval,
                   train_s=time.perf_counter() - t0, cfg=cfg)


# ------------------------------------------------------------------ PPO
def run_ppo(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    """SB3 PPO on the shared-policy env (``train_agents`` agents, default 18 room,
    8 corridor), through `robomaze.agents.deep.run_sb3`; evaluated on the full
    crowd with the deterministic policy. ``budget``: env steps (agent decisions)."""
    from robomaze.agents.deep import run_sb3

    episodes, n_eval = _episodes(hp), hp.pop("n_agents", None)
    scen = gym.spec(env_id).kwargs["scenario"]
    n_train = int(hp.pop("train_agents", 18 if scen == "room" else 8))
    learn_cycles = int(hp.pop("learn_cycles", 150 if scen == "room" else 80))

    def ev(model):
        return evaluate(env_id, lambda o: model.predict(o, deterministic=True)[0], seed=seed + 999,
                        episodes=episodes, n_agents=n_eval)

    ppo_hp = dict(n_envs=2, n_steps=1024, batch_size=256, n_epochs=4, learning_rate=3e-4, gamma=0.99,
                  gae_lambda=0.95, ent_coef=0.01, policy_kwargs=dict(net_arch=[64, 64]))
    ppo_hp.update(hp)
    out = run_sb3(env_id, "ppo", seed=seed, budget=100_000 if budget is None else budget, hyperparams=ppo_hp,
                  evaluate_fn=ev, env_kwargs={"n_agents": n_train, "max_cycles": learn_cycles})
    out.pop("model", None)
    return out


# ------------------------------------------------------------------ video hook
class SharedPolicy:
    """Feeds a batch policy ``policy(obs (m, D)) -> actions (m,)`` the one agent's
    view the shared-policy Gymnasium env shows per step (the catalog's
    ``policy_fn(obs, info)`` signature)."""

    def __init__(self, policy):
        self.policy = policy

    def __call__(self, obs, info) -> int:
        return int(np.asarray(self.policy(np.asarray(obs, np.float32)[None, :]))[0])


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
    return SharedPolicy(learner.act)
