"""G2RL (Wang, Liu, Li, Prorok, RA-L 2020): Double DQN with prioritised replay on the local view.

* **Network** (the paper's): a CNN per frame (3 blocks: 32, 64, 128 kernels of 3 x 3,
  ReLU, max-pooling, 15 -> 7 -> 3 -> 2 x 2), so each frame is the paper's 2 x 2 x 128
  feature map, an LSTM of 512 over the ``frames`` stacked views (oldest first), then
  2 x FC 512 and the 5 action values. Input channels: static obstacles, moving
  obstacles *and* other robots merged (the paper treats other robots as dynamic
  obstacles, so a policy trained alone runs on every robot of a team), the local
  guidance, and a constant marker of the robot's own cell (robomaze's addition;
  `build_net` says why). ``width`` / ``hidden`` shrink the net for small budgets.
* **Learning**: Double DQN (online net picks, target net scores), proportional
  prioritised replay in a sum tree (alpha 0.6, beta 0.4 -> 1 with epsilon's schedule,
  Schaul et al. 2016), RMSprop at ``lr`` = 3e-5, epsilon 1 -> 0.1 linearly over
  ``eps_steps`` = 200 000 steps, gamma 0.99, Huber loss, hard target updates.
  `G2RLTrainer` is resumable (scripts/train_gridnav_g2rl.py trains in chunks).
* **Episodes**: GridNav-v0 (paper reward), a fresh map of a kind drawn from
  ``train_kinds`` each episode, training seeds ``seed * 10**6 + episode``
  (all below the test seeds; validation uses ``VAL_SEED`` + k, between the two).
  The paper's training-time stops are the trainer's options: ``nm_cap`` ends
  episode Ne after Nm = 50 + 10 Ne steps (a time limit: bootstrapped),
  ``stop_no_guidance`` ends it when no guidance cell is left in view (with
  ``lost_terminal``, the default, a terminal transition: the robot has lost the
  path, as at test time, where nothing brings it back).
* ``g2rl-naive`` (the paper's ablation): the same learner on the paper's naive
  reward (`naive_reward`): +0.01 for a step onto the global path, else
  r1 + D r4 (r1 = -0.01, r4 = -0.03, D the distance to the nearest path cell).

torch is imported lazily (the ``deep`` extra).
"""

from __future__ import annotations

import time

import numpy as np

from robomaze.agents.gridnav import ENV_ID, _pop_common, evaluate_multi, evaluate_single

# the paper's settings; gamma is not among them (neither the paper nor the survey states a discount):
# 0.99 is robomaze's default, kept under this name for the callers that read it
PAPER = {"lr": 3e-5, "eps_start": 1.0, "eps_end": 0.1, "eps_steps": 200_000, "gamma": 0.99}
# settings a resumed run may change (`G2RLTrainer.change`); each change is recorded with its step
CHANGEABLE = ("gamma", "lr", "target_every", "eps_end")


def _torch():
    import torch

    return torch


def build_net(frames: int = 4, fov: int = 15, hidden: int = 512, width: int = 32):
    """The paper's net: ``width`` (32) kernels in the first conv block, doubling after; each
    frame's features are a 2 x 2 x 4 ``width`` map (the paper's 4 x 2 x 2 x 128 for 4 frames),
    flattened into the LSTM; ``hidden`` (512) is the LSTM and FC width. Tests shrink both.

    Input channels: static obstacles; moving obstacles and other robots merged; the local
    guidance; and (robomaze's addition, not the paper's) a constant channel marking the
    robot's own cell, the centre. The convolutions are translation-equivariant and the first
    2 x 2 max-pool merges the robot's cell with a neighbour's, so without the marker the net
    can tell "guidance just above me" from "just left of me" only through how each pixel's
    response straddles the pooling grid; the marker puts the robot and its neighbours in
    one 3 x 3 kernel. Measured on the distance-1 sanity check (`sanity_check`): 800 steps
    of a small net reach 18 / 20 greedy successes with the marker and 0.8 without it, so
    it helps little there; it is kept as cheap insurance. The 2 x 2 output map keeps coarse
    direction (an earlier version pooled it to 1 x 1)."""
    torch = _torch()
    nn = torch.nn
    w = int(width)

    class G2RLNet(nn.Module):
        def __init__(self):
            super().__init__()
            centre = torch.zeros(1, 1, 1, fov, fov)
            centre[..., fov // 2, fov // 2] = 1.0
            self.register_buffer("centre", centre, persistent=False)
            self.cnn = nn.Sequential(
                nn.Conv2d(4, w, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
                nn.Conv2d(w, 2 * w, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
                nn.Conv2d(2 * w, 4 * w, 3, padding=1), nn.ReLU(), nn.AdaptiveMaxPool2d(2), nn.Flatten())
            self.lstm = nn.LSTM(16 * w, hidden, batch_first=True)
            self.head = nn.Sequential(nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                                      nn.Linear(hidden, 5))

        def forward(self, x):  # x: (B, T, 4, F, F) uint8 or float
            x = x.float()
            B, T = x.shape[:2]
            x = torch.cat([x[:, :, 0:1], torch.clamp(x[:, :, 1:2] + x[:, :, 2:3], max=1.0), x[:, :, 3:4],
                           self.centre.expand(B, T, 1, -1, -1)], dim=2)
            f = self.cnn(x.reshape(B * T, *x.shape[2:])).reshape(B, T, -1)
            out, _ = self.lstm(f)
            return self.head(out[:, -1])

    net = G2RLNet()
    net.arch = {"frames": int(frames), "fov": int(fov), "hidden": int(hidden), "width": w}
    return net


class SumTree:
    """Proportional priorities over a ring of ``capacity`` slots; sampling descends the tree
    for a whole batch at once."""

    def __init__(self, capacity: int):
        self.cap = 1 << int(np.ceil(np.log2(max(2, capacity))))
        self.tree = np.zeros(2 * self.cap)

    def update(self, idx: np.ndarray, p: np.ndarray) -> None:
        i = np.asarray(idx, np.int64) + self.cap
        self.tree[i] = p
        while i[0] > 1:
            i = np.unique(i // 2)
            self.tree[i] = self.tree[2 * i] + self.tree[2 * i + 1]

    def total(self) -> float:
        return float(self.tree[1])

    def sample(self, u: np.ndarray) -> np.ndarray:
        i = np.ones(u.size, np.int64)
        u = u.copy()
        while i[0] < self.cap:
            left = self.tree[2 * i]
            go_right = u > left
            u = np.where(go_right, u - left, u)
            i = 2 * i + go_right
        return i - self.cap


class PrioritisedReplay:
    def __init__(self, capacity: int, obs_shape, rng: np.random.Generator, alpha: float = 0.6):
        self.capacity, self.rng, self.alpha = int(capacity), rng, float(alpha)
        self.obs = np.zeros((self.capacity, *obs_shape), np.uint8)
        self.nxt = np.zeros((self.capacity, *obs_shape), np.uint8)
        self.act = np.zeros(self.capacity, np.int64)
        self.rew = np.zeros(self.capacity, np.float32)
        self.done = np.zeros(self.capacity, np.float32)
        self.tree = SumTree(self.capacity)
        self.n, self.head, self.max_p = 0, 0, 1.0

    def add(self, o, a, r, o2, d) -> None:
        i = self.head
        self.obs[i], self.act[i], self.rew[i], self.nxt[i], self.done[i] = o, a, r, o2, d
        self.tree.update(np.array([i]), np.array([self.max_p]))
        self.head = (i + 1) % self.capacity
        self.n = min(self.n + 1, self.capacity)

    def sample(self, batch: int, beta: float):
        total = self.tree.total()
        seg = total / batch
        u = (np.arange(batch) + self.rng.random(batch)) * seg
        idx = np.minimum(self.tree.sample(np.minimum(u, total - 1e-9)), self.n - 1)
        p = self.tree.tree[idx + self.tree.cap] / total
        w = (self.n * np.maximum(p, 1e-12)) ** (-beta)
        return idx, w / w.max()

    def set_priorities(self, idx, td) -> None:
        p = (np.abs(td) + 1e-3) ** self.alpha
        self.max_p = max(self.max_p, float(p.max()))
        self.tree.update(idx, p)


VAL_SEED = 5 * 10**8  # validation instances: above the training seeds (< 10**8), below the test seeds (>= 10**9)
R_NAIVE_ON, R_NAIVE_FAR = 0.01, -0.03  # the paper's naive reward: +0.01 on the path, else r1 + D r4


def naive_reward(env, info) -> float:
    """The paper's naive reward (its ablation): +0.01 when the robot's new cell is on the global
    path, else r1 + D r4 with r1 = -0.01, r4 = -0.03 and D the Manhattan distance to the nearest
    path cell (the survey's transcription drops the signs; "a substantial negative reward")."""
    w = env.unwrapped.world
    path = w.paths[0]
    r, c = info["pos"]
    d = int(np.min(np.abs(path // w.W - r) + np.abs(path % w.W - c)))
    return R_NAIVE_ON if d == 0 else -0.01 + R_NAIVE_FAR * d


class G2RLTrainer:
    """The paper's training loop, resumable: ``run(steps)`` trains until ``steps`` env steps in
    all (or a wall-clock cap), ``save_state`` / ``load_state`` keep everything needed to go on
    exactly (nets, optimiser, replay buffer and sum tree, RNG states, counters, curve).

    Every ``log_every`` steps the curve gets a point: the mean return and success of the last
    50 training episodes (under exploration), the mean TD loss and max Q since the last point,
    and, every ``val_every`` steps, the greedy policy on ``val_pairs`` fixed validation
    instances (``val_kind`` map, Manhattan ``val_distance``, seeds ``VAL_SEED + k``)."""

    def __init__(self, *, seed: int = 0, naive: bool = False, lr: float = PAPER["lr"],
                 gamma: float = PAPER["gamma"], eps_start: float = PAPER["eps_start"],
                 eps_end: float = PAPER["eps_end"], eps_steps: int = PAPER["eps_steps"], batch: int = 32,
                 buffer: int = 50_000, learn_start: int = 1000, train_every: int = 4, target_every: int = 2000,
                 train_kinds=("random", "regular", "free"), size: int = 100, distance: int | None = None,
                 env_kwargs: dict | None = None, nm_cap: bool = True, stop_no_guidance: bool = True,
                 lost_terminal: bool = True,
                 hidden: int = 512, width: int = 32, threads: int = 1, log_every: int = 2000,
                 val_every: int = 0, val_pairs: int = 10, val_distance: int = 50, val_kind: str = "random"):
        torch = _torch()
        from robomaze.envs.gridnav import GridNavEnv

        self.hp = {"seed": int(seed), "naive": bool(naive), "lr": float(lr), "gamma": float(gamma),
                   "eps_start": float(eps_start), "eps_end": float(eps_end), "eps_steps": int(eps_steps),
                   "batch": int(batch), "buffer": int(buffer), "learn_start": int(learn_start),
                   "train_every": int(train_every), "target_every": int(target_every),
                   "train_kinds": list(train_kinds), "size": int(size), "distance": distance,
                   "env_kwargs": dict(env_kwargs or {}), "nm_cap": bool(nm_cap),
                   "stop_no_guidance": bool(stop_no_guidance), "lost_terminal": bool(lost_terminal),
                   "hidden": int(hidden), "width": int(width),
                   "threads": int(threads), "log_every": int(log_every), "val_every": int(val_every),
                   "val_pairs": int(val_pairs), "val_distance": int(val_distance), "val_kind": val_kind}
        torch.set_num_threads(int(threads))
        torch.manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        self.envs = {k: GridNavEnv(map_kind=k, size=size, distance=distance, **self.hp["env_kwargs"])
                     for k in train_kinds}
        e0 = self.envs[train_kinds[0]]
        self.net = build_net(e0.frames, e0.fov, hidden, width)
        self.tgt = build_net(e0.frames, e0.fov, hidden, width)
        self.tgt.load_state_dict(self.net.state_dict())
        self.opt = torch.optim.RMSprop(self.net.parameters(), lr=lr)
        self.rb = PrioritisedReplay(buffer, e0.observation_space.shape, self.rng)
        self.t, self.episode, self.train_seconds = 0, 0, 0.0
        self.curve: list[dict] = []
        self.changes: list[dict] = []
        self.ep_returns: list[float] = []
        self.ep_success: list[float] = []
        self._loss, self._q, self._n_upd = 0.0, 0.0, 0

    # -- state -----------------------------------------------------------------------------------------
    def save_state(self, path: str) -> None:
        torch = _torch()
        rb = self.rb
        torch.save({"hp": self.hp, "net": self.net.state_dict(), "tgt": self.tgt.state_dict(),
                    "opt": self.opt.state_dict(), "rng": self.rng.bit_generator.state,
                    "torch_rng": torch.get_rng_state(), "t": self.t, "episode": self.episode,
                    "train_seconds": self.train_seconds, "curve": self.curve, "ep_returns": self.ep_returns,
                    "ep_success": self.ep_success, "changes": self.changes,
                    "rb": {"obs": rb.obs[:rb.n], "nxt": rb.nxt[:rb.n], "act": rb.act[:rb.n], "rew": rb.rew[:rb.n],
                           "done": rb.done[:rb.n], "tree": rb.tree.tree, "n": rb.n, "head": rb.head,
                           "max_p": rb.max_p}}, path)

    @classmethod
    def load_state(cls, path: str) -> "G2RLTrainer":
        torch = _torch()
        st = torch.load(path, map_location="cpu", weights_only=False)
        old = "lost_terminal" not in st["hp"]  # a state saved before the lost-robot stop was terminal
        self = cls(**st["hp"])
        self.net.load_state_dict(st["net"])
        self.tgt.load_state_dict(st["tgt"])
        self.opt.load_state_dict(st["opt"])
        self.rng.bit_generator.state = st["rng"]
        torch.set_rng_state(st["torch_rng"])
        self.t, self.episode, self.train_seconds = st["t"], st["episode"], st["train_seconds"]
        self.curve, self.ep_returns, self.ep_success = st["curve"], st["ep_returns"], st["ep_success"]
        self.changes = st.get("changes", [])
        rb, b = self.rb, st["rb"]
        n = int(b["n"])
        rb.obs[:n], rb.nxt[:n], rb.act[:n], rb.rew[:n], rb.done[:n] = b["obs"], b["nxt"], b["act"], b["rew"], b["done"]
        rb.tree.tree[:] = b["tree"]
        rb.n, rb.head, rb.max_p = n, int(b["head"]), float(b["max_p"])
        rb.rng = self.rng
        if old and self.hp["stop_no_guidance"] and self.hp["lost_terminal"]:
            # such a state's buffer holds its lost-robot stops as bootstrapped: they are exactly the
            # non-terminal transitions into a view with no guidance (an episode stops at the first)
            lost = (rb.done[:n] == 0) & (rb.nxt[:n, -1, 3].reshape(n, -1).sum(1) == 0)
            rb.done[:n][lost] = 1.0
            self.relabelled_lost = int(lost.sum())
        return self

    def meta(self) -> dict:
        s = self.hp["seed"] * 10**6
        return {**self.hp, "changes": self.changes, "steps_done": self.t, "episodes": self.episode,
                "train_seconds": round(self.train_seconds, 1), "train_seeds": f"{s}..{s + self.episode - 1}",
                "arch": self.net.arch, "curve": self.curve}

    def change(self, **kw) -> None:
        """Change settings of a resumed run from now on (only `CHANGEABLE` ones); recorded in
        ``changes`` with the step, the old and the new value."""
        bad = sorted(set(kw) - set(CHANGEABLE))
        if bad:
            raise ValueError(f"cannot change {bad} in a resumed run: changeable settings are {list(CHANGEABLE)}")
        for k, v in kw.items():
            v = type(self.hp[k])(v)
            if v == self.hp[k]:
                continue
            self.changes.append({"step": self.t, "setting": k, "old": self.hp[k], "new": v})
            self.hp[k] = v
            if k == "lr":
                for g in self.opt.param_groups:
                    g["lr"] = v

    # -- learning --------------------------------------------------------------------------------------
    def epsilon(self) -> float:
        h = self.hp
        return max(h["eps_end"], h["eps_start"] - (h["eps_start"] - h["eps_end"]) * self.t / max(1, h["eps_steps"]))

    def _update(self) -> None:
        torch = _torch()
        h, rb = self.hp, self.rb
        beta = min(1.0, 0.4 + 0.6 * self.t / max(1, h["eps_steps"]))
        idx, w = rb.sample(h["batch"], beta)
        o, o2 = torch.from_numpy(rb.obs[idx]), torch.from_numpy(rb.nxt[idx])
        with torch.no_grad():
            a2 = self.net(o2).argmax(1, keepdim=True)  # Double DQN: the online net picks,
            q2 = self.tgt(o2).gather(1, a2).squeeze(1)  # the target net scores
            y = torch.from_numpy(rb.rew[idx]) + h["gamma"] * (1 - torch.from_numpy(rb.done[idx])) * q2
        qa = self.net(o)
        q = qa.gather(1, torch.from_numpy(rb.act[idx])[:, None]).squeeze(1)
        td = y - q
        loss = (torch.from_numpy(w).float() * torch.nn.functional.smooth_l1_loss(q, y, reduction="none")).mean()
        self.opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.net.parameters(), 10.0)
        self.opt.step()
        rb.set_priorities(idx, td.detach().numpy())
        self._loss += float(loss.detach())
        self._q += float(qa.detach().max(1).values.mean())
        self._n_upd += 1

    def validate(self) -> dict:
        from robomaze.envs.gridnav import GridNavEnv

        h = self.hp
        env = GridNavEnv(map_kind=h["val_kind"], size=h["size"], distance=h["val_distance"], **h["env_kwargs"])
        act = greedy_actor(self.net)(env)
        ok, mc = [], []
        for k in range(h["val_pairs"]):
            obs, info = env.reset(seed=VAL_SEED + k)
            steps, term, trunc = 0, False, False
            while not (term or trunc):
                obs, _, term, trunc, info = env.step(act(obs, info))
                steps += 1
            ok.append(float(term))
            if term:
                mc.append(steps / info["manhattan"])
        self.net.train()
        return {"val_success": float(np.mean(ok)), "val_moving_cost": float(np.mean(mc)) if mc else None}

    def _log_point(self, log) -> None:
        h = self.hp
        last = slice(-50, None)
        pt = {"step": self.t, "episodes": self.episode, "eps": round(self.epsilon(), 3),
              "return50": float(np.mean(self.ep_returns[last])) if self.ep_returns else None,
              "success50": float(np.mean(self.ep_success[last])) if self.ep_success else None,
              "loss": self._loss / self._n_upd if self._n_upd else None,
              "q_max": self._q / self._n_upd if self._n_upd else None}
        self._loss, self._q, self._n_upd = 0.0, 0.0, 0
        if h["val_every"] and self.t % h["val_every"] == 0:
            pt.update(self.validate())
        pt["wall_s"] = round(self.train_seconds + time.time() - self._t0, 1)
        self.curve.append(pt)
        if log:
            log(" ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in pt.items()))

    def run(self, steps: int, *, time_limit_s: float | None = None, log=None, on_log=None) -> "G2RLTrainer":
        """Train until ``steps`` env steps in all, or ``time_limit_s`` of wall time in this call
        (an episode cut there is dropped; its transitions stay in the buffer)."""
        torch = _torch()
        h, rb = self.hp, self.rb
        kinds = h["train_kinds"]
        self._t0 = time.time()
        stop = False
        while self.t < steps and not stop:
            env = self.envs[kinds[int(self.rng.integers(len(kinds)))]]
            obs, info = env.reset(seed=h["seed"] * 10**6 + self.episode)
            cap = 50 + 10 * self.episode if h["nm_cap"] else None
            ret, n, term, trunc = 0.0, 0, False, False
            while not (term or trunc) and self.t < steps:
                if self.rng.random() < self.epsilon():
                    a = int(self.rng.integers(5))
                else:
                    with torch.no_grad():
                        a = int(self.net(torch.from_numpy(obs[None])).argmax(1).item())
                obs2, r, term, trunc, info = env.step(a)
                if h["naive"]:
                    r = naive_reward(env, info)
                n += 1
                self.t += 1
                if cap is not None and n >= cap:
                    trunc = True
                lost = h["stop_no_guidance"] and not term and obs2[-1, 3].sum() == 0
                if lost:
                    trunc = True
                # a lost robot's episode is over for good (the paper's stop 2): stored as terminal,
                # so Q learns that losing the guidance forfeits the rest of it. Bootstrapping it
                # (as before) took its target from a view with no guidance, a state never itself
                # trained on, so losing the path cost nothing in Q.
                rb.add(obs, a, r, obs2, float(term or (lost and h["lost_terminal"])))
                ret += r
                obs = obs2
                if self.t >= h["learn_start"] and self.t % h["train_every"] == 0:
                    self._update()
                if self.t % h["target_every"] == 0:
                    self.tgt.load_state_dict(self.net.state_dict())
                if h["log_every"] and self.t % h["log_every"] == 0:
                    self._log_point(log)
                    if on_log is not None:
                        on_log(self)
                if time_limit_s is not None and time.time() - self._t0 > time_limit_s:
                    stop = True
                    break
            if term or trunc:  # only whole episodes enter the curve; a cut one still uses up its seed
                self.ep_returns.append(ret)
                self.ep_success.append(float(term))
            self.episode += 1
        self.train_seconds += time.time() - self._t0
        return self


def sanity_check(steps: int = 800, seed: int = 0, pairs: int = 20) -> dict:
    """The learner on a trivial task: a free 15 x 15 map, no moving obstacles, goal one cell
    away (time limit 2 steps), a small net (width 8, hidden 32) at lr 1e-3. The optimal first
    move pays r1 + r3 = 0.09 and ends the episode, so max Q should approach 0.09 and the greedy
    first move should reach the goal; the TD loss should fall. About 20 s on one core."""
    torch = _torch()
    from robomaze.envs.gridnav import GridNavEnv

    tr = G2RLTrainer(seed=seed, size=15, distance=1, env_kwargs={"dynamic_density": 0.0}, train_kinds=("free",),
                     hidden=32, width=8, lr=1e-3, eps_steps=steps // 3, learn_start=64, train_every=1,
                     target_every=50, batch=16, buffer=2000, log_every=steps // 8, nm_cap=False)
    tr.run(steps)
    env = GridNavEnv(map_kind="free", size=15, distance=1, dynamic_density=0.0)
    ok, qs = 0, []
    for k in range(pairs):
        obs, _ = env.reset(seed=VAL_SEED + k)
        with torch.no_grad():
            q = tr.net(torch.from_numpy(obs[None]))[0]
        qs.append(float(q.max()))
        ok += int(env.step(int(q.argmax()))[2])
    losses = [p["loss"] for p in tr.curve if p["loss"] is not None]
    return {"steps": steps, "loss_first": losses[0], "loss_last": losses[-1], "q_max_mean": float(np.mean(qs)),
            "q_optimal": 0.09, "greedy_success": ok / pairs, "pairs": pairs}


def train_g2rl(*, steps: int, time_limit_s: float | None = None, log=None, on_log=None, **kw) -> dict:
    """Train a fresh `G2RLTrainer` for ``steps`` env steps; returns {"net", "curve", ...} (its meta)."""
    tr = G2RLTrainer(**kw).run(steps, time_limit_s=time_limit_s, log=log, on_log=on_log)
    return {"net": tr.net, "trainer": tr, **tr.meta()}


def greedy_actor(net):
    torch = _torch()
    net.eval()

    def make(env=None):
        def act(obs, info=None):
            with torch.no_grad():
                return int(net(torch.from_numpy(np.asarray(obs)[None])).argmax(1).item())
        return act

    return make


def team_actor(net):
    """Every robot runs the same net on its own view, in one batch (decentralised: no robot
    sees more than its own view)."""
    torch = _torch()
    net.eval()

    def make(env):
        def act(obs, infos):
            names = list(obs)
            if not names:
                return {}
            with torch.no_grad():
                a = net(torch.from_numpy(np.stack([obs[n] for n in names]))).argmax(1).numpy()
            return {n: int(v) for n, v in zip(names, a)}
        return act

    return make


def save(net, path: str, meta: dict) -> None:
    """The policy alone (for evaluation and video); ``meta["arch"]`` rebuilds its net."""
    torch = _torch()
    torch.save({"state_dict": net.state_dict(), "meta": {**meta, "arch": net.arch}}, path)


def load(path: str):
    torch = _torch()
    ck = torch.load(path, map_location="cpu", weights_only=False)
    meta = ck.get("meta", {})
    net = build_net(**meta.get("arch", {}))
    net.load_state_dict(ck["state_dict"])
    return net, ck.get("meta", {})


_TRAIN_KEYS = ("lr", "gamma", "eps_start", "eps_end", "eps_steps", "batch", "buffer", "learn_start", "train_every",
               "target_every", "train_kinds", "size", "distance", "nm_cap", "stop_no_guidance", "lost_terminal",
               "threads", "hidden", "width")


def _split(hp: dict):
    train = {k: hp.pop(k) for k in list(hp) if k in _TRAIN_KEYS}
    checkpoint = hp.pop("checkpoint", None)
    return train, checkpoint


def _run(naive: bool, seed: int, budget, hp: dict) -> dict:
    hp = dict(hp)
    train, checkpoint = _split(hp)
    c = _pop_common(hp)
    if checkpoint:
        net, meta = load(checkpoint)
        info = {"checkpoint": checkpoint, **{k: meta[k] for k in ("steps_done", "episodes", "train_seconds",
                                                                    "train_seeds", "lr", "eps_steps") if k in meta}}
        steps = int(meta.get("steps_done", 0))
    else:
        steps = int(budget if budget is not None else 2000)
        res = train_g2rl(steps=steps, seed=seed, naive=naive, **train)
        net = res["net"]
        info = {k: res[k] for k in ("episodes", "steps_done", "train_seconds", "train_seeds", "lr", "eps_steps")}
        info["curve"] = res["curve"]
    m = evaluate_single(greedy_actor(net), map_kind=c["map_kind"], distances=c["distances"], pairs=c["pairs"],
                        seed=seed, size=c["size"])
    m.update({f"train_{k}": v for k, v in info.items()})
    return {"metrics": m, "budget": steps, "budget_unit": "env steps", "net": net}


def run_g2rl(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    out = _run(False, seed, budget, hp)
    out.pop("net")
    return out


def run_g2rl_naive(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    out = _run(True, seed, budget, hp)
    out.pop("net")
    return out


def make_policy(env, agent: str, *, seed: int, budget: int | None = None, **hyperparameters):
    """Video hook: a checkpoint (``checkpoint=...``, else the ``ROBOMAZE_GRIDNAV_CHECKPOINT``
    environment variable, as written by scripts/train_gridnav_g2rl.py) or a net trained for
    ``budget`` steps (default 2000)."""
    import os

    hp = dict(hyperparameters)
    train, checkpoint = _split(hp)
    checkpoint = checkpoint or os.environ.get("ROBOMAZE_GRIDNAV_CHECKPOINT")
    if checkpoint:
        net, _ = load(checkpoint)
    else:
        net = train_g2rl(steps=int(budget if budget is not None else 2000), seed=seed, naive=agent == "g2rl-naive",
                         **train)["net"]
    return greedy_actor(net)(env)


__all__ = ["ENV_ID", "G2RLTrainer", "sanity_check", "build_net", "naive_reward", "evaluate_multi", "greedy_actor", "run_g2rl", "run_g2rl_naive", "team_actor",
           "train_g2rl"]
