"""Runners of the ball-maze family: plan or learn on the maze's tilt model, act in the env.

The thesis's learner trains in a simulated maze (the grid extracted from the
board) and then acts on the real board. Here too: value iteration, SARSA and
Q-learning learn on ``env.unwrapped.tabular_model()`` (``budget`` = simulated tilts
per maze for the TD learners) and the resulting policy is then executed through
the Gymnasium API on the env itself, over ``eval_mazes`` mazes drawn from the
seed. When the goal cannot be reached, the agent refuses: it takes no action.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from robomaze.agents.tabular import TabularPolicy, q_learning, sarsa, smooth_policy, value_iteration


TD_BUDGET = 50_000  # default simulated tilts per maze for SARSA / Q-learning


def plan(model, maze, agent: str, *, budget: int | None, seed: int, gamma: float = 0.99,
         smooth: bool = True) -> TabularPolicy:
    """A policy for ``maze`` from one of the tabular agents (budget: simulated tilts)."""
    start = model.state(maze.start)
    if agent == "value-iteration":
        policy = value_iteration(model, gamma=gamma)
    elif agent in ("sarsa", "q-learning"):
        steps = TD_BUDGET if budget is None else int(budget)
        if steps < 1:
            raise ValueError(f"budget must be >= 1 simulated tilt, got {steps}")
        learn = sarsa if agent == "sarsa" else q_learning
        # The tilt budget, not an episode count, ends learning.
        policy = learn(model, start, episodes=steps, gamma=gamma, max_steps=100, seed=seed,
                       step_budget=steps)
    else:
        raise ValueError(f"unknown tabular agent {agent!r}")
    return smooth_policy(policy) if smooth else policy


def run_episode(env, policy_fn, *, seed: int | None = None, options: dict | None = None,
                on_step=None) -> dict:
    """One episode through the Gymnasium API. ``policy_fn(obs, info) -> action``;
    ``None`` means the agent refuses (it never acts). ``on_step(env)`` runs after
    reset and after every step (video capture)."""
    obs, info = env.reset(seed=seed, options=options)
    result = {"solvable": bool(info["solvable"]), "optimal_moves": info["optimal_moves"],
              "layout_hash": info["layout_hash"], "refused": False, "solved": False, "moves": 0,
              "return": 0.0, "actions": [], "rest_cells": [list(info["ball_cell"])]}
    if on_step is not None:
        on_step(env)
    # Refusing is the agent's decision (policy_fn None), made on what it knows --
    # the vision's grid in a camera world -- never on the ground truth in info.
    if policy_fn is None:
        result["refused"] = True
        return result
    done = False
    while not done:
        action = int(policy_fn(obs, info))
        obs, r, term, trunc, info = env.step(action)
        result["actions"].append(action)
        result["rest_cells"].append(list(info["ball_cell"]))
        result["return"] += float(r)
        result["moves"] += 1
        done = term or trunc
        result["solved"] = bool(term)
        if "mdp_agrees" in info:  # physical worlds report whether the tilt MDP predicted the rest cell
            result["mdp_agree_n"] = result.get("mdp_agree_n", 0) + int(bool(info["mdp_agrees"]))
            possible = int(bool(info.get("mdp_possible", info["mdp_agrees"])))
            result["mdp_possible_n"] = result.get("mdp_possible_n", 0) + possible
            if info.get("mdp_from_rest"):  # the ball was placed at rest on a cell's centre
                result["mdp_rest_n"] = result.get("mdp_rest_n", 0) + 1
                result["mdp_rest_agree_n"] = result.get("mdp_rest_agree_n", 0) + int(bool(info["mdp_agrees"]))
                result["mdp_rest_possible_n"] = result.get("mdp_rest_possible_n", 0) + possible
        if on_step is not None:
            on_step(env)
    if hasattr(env.unwrapped, "sim_time"):
        result["sim_time_s"] = float(env.unwrapped.sim_time)
    if "vision_failures" in info:  # camera worlds: frames the pipeline refused this episode
        result["vision_failures"] = int(info["vision_failures"])
    return result


def _make_policy_fn(env, agent: str, *, budget: int | None, seed: int):
    inner = env.unwrapped
    if agent == "random":
        rng = np.random.default_rng(seed)
        return lambda obs, info: int(rng.integers(1, inner.action_space.n))
    if not inner.solvable:
        return None  # refusal happens in run_episode
    if agent == "value-iteration":
        return replanner(inner)
    policy = plan(inner.tabular_model(), known_maze(inner), agent, budget=budget, seed=seed)
    return lambda obs, info: policy.act(obs)


def known_maze(inner):
    """The maze the agent knows: what a camera world's eye read (``vision_maze``, its start
    included), else the env's maze."""
    return inner.vision_maze if hasattr(inner, "vision_maze") else inner.maze


class ReplanningPolicy:
    """Value iteration that folds every observed tilt into its model and replans.

    The thesis's feedback loop (eq. 4.3: a posterior from "the observations till
    date"): the planner starts from the model it was given (exact MDP, sampled
    physics, or the grid the camera read), and after each tilt it adds the rest
    cell it *saw* to that state-action's successor counts, with the model's own
    distribution as a prior of weight ``prior`` (0.2: one look outweighs the
    model; measured on 32x32 physics boards, 95 % solved at 1.7x optimal tilts
    against 1.0: 90 % and 5.0: 95 % at 3x); then it replans (a value iteration
    costs about a millisecond on 32x32). Where the board keeps disagreeing with the
    model -- a tilt that leaves the ball where it was, a corner the MDP resolves
    the other way -- the planner stops repeating it. In a world that matches its
    model exactly it behaves as plain value iteration.

    Action 0, the random tilt, is random by design: one look shows one draw,
    not what the action does, so its observations are folded in with the
    larger prior ``random_prior`` (4: the model counts as one draw of each of
    four directions). A tilt the model itself gives more than one rest cell (a
    diagonal that meets a corner tie, `robomaze.maze.tilt`) gets ``tie_prior``,
    which depends on the world (`tie_prior_for`). Where every roll draws the tie
    afresh (the grid world), one look at the likely branch must not make the
    roll look sure -- with the small prior the planner bet on tilts that fail
    the other way, and a 500-maze check lost its 1.0 -- so the tie gets the
    random prior. On a physical board the tie is decided by how the ball
    arrives, and the same tilt from the same rest cell takes the same branch
    (from (1, 1) of the hard seed-0 16x16 maze, SE went to (9, 13) five times
    of five, where the MDP gives that branch 0.16); there a look is evidence,
    and the tie gets the one-look prior.
    """

    def __init__(self, model, *, gamma: float = 0.99, prior: float = 0.2, random_prior: float = 4.0,
                 tie_prior: float | None = None, smooth: bool = True):
        if prior <= 0:
            raise ValueError(f"prior must be > 0, got {prior}")
        if random_prior <= 0:
            raise ValueError(f"random_prior must be > 0, got {random_prior}")
        if tie_prior is not None and tie_prior <= 0:
            raise ValueError(f"tie_prior must be > 0, got {tie_prior}")
        self.base, self.gamma, self.prior, self.smooth = model, gamma, float(prior), smooth
        self.random_prior = float(random_prior)
        self.tie_prior = self.random_prior if tie_prior is None else float(tie_prior)
        # (state, action) pairs the model itself calls random: more than one distinct successor.
        live = np.sort(np.where(model.prob > 0, model.succ, -1), axis=2)
        distinct = ((np.diff(live, axis=2) != 0) & (live[:, :, 1:] >= 0)).sum(axis=2) + (live[:, :, 0] >= 0)
        self._weight = np.where(distinct > 1, self.tie_prior, self.prior)
        self._weight[:, 0] = self.random_prior
        self.counts: dict[tuple[int, int], dict[int, int]] = {}
        self._prev: tuple[int, int] | None = None
        self.replans = 0
        term_succ = model.terminal[model.succ]
        self._r_goal = float(model.reward[term_succ].max()) if term_succ.any() else 1.0
        self._r_step = float(np.median(model.reward[~term_succ])) if (~term_succ).any() else 0.0
        self.policy = self._plan(model)

    def _plan(self, model) -> TabularPolicy:
        prev = getattr(self, "policy", None)
        v0 = prev.q.max(axis=1) if prev is not None else None
        pol = value_iteration(model, gamma=self.gamma, v0=v0)
        return smooth_policy(pol) if self.smooth else pol

    def model(self):
        """The base model with the observed transitions folded in."""
        base = self.base
        if not self.counts:
            return base
        extra = max(len(c) for c in self.counts.values())
        k = base.succ.shape[2] + extra
        succ = np.concatenate([base.succ, np.repeat(base.succ[:, :, :1], extra, axis=2)], axis=2)
        prob = np.concatenate([base.prob, np.zeros(base.prob.shape[:2] + (extra,))], axis=2)
        reward = np.concatenate([base.reward, np.repeat(base.reward[:, :, :1], extra, axis=2)], axis=2)
        for (s, a), seen in self.counts.items():
            n = sum(seen.values())
            w = float(self._weight[s, a])
            prob[s, a, : k - extra] *= w / (w + n)
            for j, (s2, c) in enumerate(sorted(seen.items())):
                succ[s, a, k - extra + j] = s2
                prob[s, a, k - extra + j] = c / (w + n)
                reward[s, a, k - extra + j] = self._r_goal if base.terminal[s2] else self._r_step
        return type(base)(succ=succ, prob=prob, reward=reward, terminal=base.terminal, cells=base.cells,
                          index=base.index)

    def __call__(self, obs, info) -> int:
        cell = tuple(int(v) for v in obs["ball"])
        s = int(self.base.index[cell])
        if self._prev is not None and s >= 0:
            ps, pa = self._prev
            seen = self.counts.setdefault((ps, pa), {})
            seen[s] = seen.get(s, 0) + 1
            self.policy = self._plan(self.model())
            self.replans += 1
        # A ball seen on a cell the model calls a wall (a misread) gets the random tilt.
        a = self.policy(cell) if s >= 0 else 0
        self._prev = (s, a) if s >= 0 else None
        return a


def tie_prior_for(inner) -> float | None:
    """The replanner's corner-tie prior in this world: None (the random prior) where the
    env draws each tie afresh (``inner.corner_ties_repeat`` false), else the one-look prior."""
    return 0.2 if getattr(inner, "corner_ties_repeat", False) else None


def replanner(inner) -> ReplanningPolicy:
    """The value-iteration agent for the maze ``inner`` was just reset to."""
    return ReplanningPolicy(inner.tabular_model(), tie_prior=tie_prior_for(inner))


def make_policy(env, agent: str, *, seed: int, budget: int | None = None, **_hyperparameters):
    """The catalog's policy hook: a policy for the maze the env was just reset to
    (None = refuse). Evaluation-only hyperparameters (eval_mazes, ...) are ignored."""
    return _make_policy_fn(env, agent, budget=budget, seed=seed)


def unsolvable_kind(j: int) -> str:
    """The j-th unsolvable maze of an evaluation: sealed and cut goals alternate."""
    return ("sealed", "cut")[j % 2]


def evaluate(env_id: str, agent: str, *, seed: int, budget: int | None = None, mazes: int = 20,
             unsolvable: int = 0, layouts: list | None = None, env_kwargs: dict | None = None,
             progress=None, done_rows: list[dict] | None = None, on_row=None,
             max_seconds: float | None = None) -> tuple[dict, list[dict]]:
    """Plan on and solve ``mazes`` generated mazes plus ``unsolvable`` ones (sealed and cut
    goals alternating), or every maze in ``layouts``. Returns (summary, per-maze rows).

    Chunked runs: ``done_rows`` (rows of an earlier run of the same evaluation) are kept
    and their mazes skipped; ``on_row(row)`` is called as each maze finishes; after
    ``max_seconds`` no new maze is started (the summary's ``mazes_pending`` counts the
    mazes left; ``wall_time_s`` is then the sum of the rows' own wall times)."""
    env_kwargs = dict(env_kwargs or {})
    rows = []
    done = {int(r["index"]): r for r in (done_rows or [])}
    t0 = time.perf_counter()
    pending = 0
    if layouts is not None:
        episodes = [(i, {"layout": m}) for i, m in enumerate(layouts)]
    else:
        episodes = [(i, {"unsolvable": False if i < mazes else unsolvable_kind(i - mazes)})
                    for i in range(mazes + unsolvable)]
    if max_seconds is not None:
        # A chunk that may stop early draws the unsolvable mazes first: refusing costs
        # no physics, and the refusal rates are then known after the first chunk.
        episodes = [e for e in episodes if e[1].get("unsolvable")] + [e for e in episodes
                                                                     if not e[1].get("unsolvable")]
    env = None
    for i, options in episodes:
        if i in done:
            rows.append(done[i])
            continue
        if max_seconds is not None and time.perf_counter() - t0 > max_seconds:
            pending += 1
            continue
        maze_seed = seed * 100_003 + i
        if layouts is not None:
            # Spaces depend on the maze's shape: one env per layout.
            if env is not None:
                env.close()
            env = gym.make(env_id, **dict(env_kwargs, layout=options["layout"]))
            options = {}
        elif env is None:
            env = gym.make(env_id, **env_kwargs)
        # The first reset draws the maze; the agent plans on it; the episode then
        # restarts from the same seed, hence the same maze.
        t_maze = time.perf_counter()
        env.reset(seed=maze_seed, options=options)
        policy_fn = _make_policy_fn(env, agent, budget=budget, seed=maze_seed)
        row = run_episode(env, policy_fn, seed=maze_seed, options=options)
        row["index"] = i
        row["unsolvable_kind"] = options.get("unsolvable") or None
        row["wall_time_s"] = time.perf_counter() - t_maze
        rows.append(row)
        if on_row is not None:
            on_row(row)
        if progress is not None:
            progress(i + 1, len(episodes))
    difficulty = None
    if env is not None:
        difficulty = None if layouts is not None else getattr(env.unwrapped, "difficulty", None)
        env.close()
    elif layouts is None:
        difficulty = (env_kwargs.get("difficulty") or "hard") if done else None
    rows.sort(key=lambda r: r["index"])
    chunked = bool(done) or pending > 0
    wall = sum(r["wall_time_s"] for r in rows) if chunked else time.perf_counter() - t0
    extra = {"mazes_pending": pending} if chunked else {}
    return summarize(rows, wall_time_s=wall) | {"difficulty": difficulty} | extra, rows


def summarize(rows: list[dict], *, wall_time_s: float) -> dict:
    """The `robomaze eval` keys over per-maze results."""
    solvable = [r for r in rows if r["solvable"]]
    unsolv = [r for r in rows if not r["solvable"]]
    solved = [r for r in solvable if r["solved"]]
    # Realised tilts over the optimal policy's expected tilts, over the solved mazes
    # the tilt MDP has an optimum for (a physical maze with a grid path may have none).
    ratios = [r["moves"] / r["optimal_moves"] for r in solved if r["optimal_moves"]]
    optima = [r["optimal_moves"] for r in solvable if r["optimal_moves"] is not None]

    def refusal(kind):
        some = [r for r in unsolv if r.get("unsolvable_kind") == kind]
        return sum(r["refused"] for r in some) / len(some) if some else None

    return {
        "n": len(rows),
        "solvable_n": len(solvable),
        "solved_n": len(solved),
        "solve_rate": len(solved) / len(solvable) if solvable else None,
        "moves_over_optimal": float(np.mean(ratios)) if ratios else None,
        "mean_moves": float(np.mean([r["moves"] for r in solved])) if solved else None,
        "mean_return": float(np.mean([r["return"] for r in solvable])) if solvable else None,
        "unsolvable_n": len(unsolv),
        "refusal_rate": (sum(r["refused"] for r in unsolv) / len(unsolv)) if unsolv else None,
        # Refusing a solvable maze is an error too (a camera world may misread one).
        "false_refusals": sum(r["refused"] for r in solvable),
        "refusal_rate_sealed": refusal("sealed"),
        "refusal_rate_cut": refusal("cut"),
        "optimal_moves_mean": float(np.mean(optima)) if optima else None,
        "wall_time_s": wall_time_s,
        "wall_time_per_maze_s": wall_time_s / len(rows) if rows else None,
    } | _physics_summary(rows)


def _physics_summary(rows: list[dict]) -> dict:
    """Simulated time and MDP/physics agreement, for worlds that report them."""
    out = {}
    if any("sim_time_s" in r for r in rows):
        out["sim_time_s"] = float(sum(r.get("sim_time_s", 0.0) for r in rows))
    if any("vision_failures" in r for r in rows):
        out["vision_failures"] = int(sum(r.get("vision_failures", 0) for r in rows))
    moved = [r for r in rows if "mdp_agree_n" in r]  # the key appears with the first physical step
    # mdp_agreement: physics rested in the tilt MDP's most likely cell; *_possible: in a
    # cell the MDP gives a non-zero probability (a corner tie can end a tilt in several).
    if moved:
        n = sum(r["moves"] for r in moved)
        out["mdp_agreement"] = sum(r["mdp_agree_n"] for r in moved) / n
        if all("mdp_possible_n" in r for r in moved):
            out["mdp_agreement_possible"] = sum(r["mdp_possible_n"] for r in moved) / n
    rest = [r for r in rows if r.get("mdp_rest_n")]
    if rest:  # first tilts only: the ball at rest on the start's centre, as in robomaze.maze.sampled.agreement
        n = sum(r["mdp_rest_n"] for r in rest)
        out["mdp_agreement_rest"] = sum(r["mdp_rest_agree_n"] for r in rest) / n
        if all("mdp_rest_possible_n" in r for r in rest):
            out["mdp_agreement_rest_possible"] = sum(r["mdp_rest_possible_n"] for r in rest) / n
    return out


def _runner(agent: str):
    def run(env_id: str, *, seed: int, budget: int | None = None, eval_mazes: int = 20, unsolvable: int = 2,
            env_kwargs: dict | None = None) -> dict:
        metrics, _ = evaluate(env_id, agent, seed=seed, budget=budget, mazes=eval_mazes,
                              unsolvable=unsolvable, env_kwargs=env_kwargs)
        unit = "simulated tilts per maze" if agent in ("sarsa", "q-learning") else "none (planner)"
        return {"metrics": metrics, "budget": budget if budget is not None else
                (TD_BUDGET if agent in ("sarsa", "q-learning") else 0), "budget_unit": unit}
    run.__name__ = f"run_{agent.replace('-', '_')}"
    run.__doc__ = f"Plan/learn with {agent} on each evaluation maze, then act in the env."
    return run


run_value_iteration = _runner("value-iteration")
run_sarsa = _runner("sarsa")
run_q_learning = _runner("q-learning")
run_random = _runner("random")
