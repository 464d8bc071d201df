"""G2RL (Wang, Liu, Li, Prorok, RA-L 2020): Double DQN with prioritised replay on the local view.

* **Network** (the paper's): a CNN per frame (3 blocks: 32, 64, 128 kernels of 3 x 3,
  ReLU; max-pooling after the first two, 15 -> 7 -> 3 -> 1), an LSTM of 512 over
  the ``frames`` stacked views (oldest first), then 2 x FC 512 and the 5 action
  values. Input channels: static obstacles, moving obstacles *and* other robots
  merged (the paper treats other robots as dynamic obstacles, so a policy trained
  alone runs on every robot of a team), and the local guidance.
* **Learning**: Double DQN (online net picks, target net scores), proportional
  prioritised replay in a sum tree (alpha 0.6, beta 0.4 -> 1, Schaul et al.
  2016), RMSprop at ``lr`` = 3e-5, epsilon 1 -> 0.1 linearly over
  ``eps_steps`` = 200 000 steps, gamma 0.99, Huber loss, hard target updates.
* **Episodes**: GridNav-v0 (paper reward), a fresh map of a kind drawn from
  ``train_kinds`` each episode, training seeds ``seed * 10**6 + episode``
  (all below the test seeds). The paper's training-time stops are the trainer's
  options: ``nm_cap`` ends episode Ne after Nm = 50 + 10 Ne steps, ``stop_no_guidance``
  ends it when no guidance cell is left in view.
* ``g2rl-naive`` (the paper's ablation): the same learner on the naive reward,
  r1 per step and r2 per conflict plus, on reaching the goal, a bonus equal to what
  the guidance reward would have paid along the A* path (0.1 per path cell; the
  bonus size is robomaze's choice), no guidance term.

torch is imported lazily (the ``deep`` extra).
"""

from __future__ import annotations

import time

import numpy as np

from robomaze.agents.gridnav import ENV_ID, _pop_common, evaluate_multi, evaluate_single

PAPER = {"lr": 3e-5, "eps_start": 1.0, "eps_end": 0.1, "eps_steps": 200_000, "gamma": 0.99}


def _torch():
    import torch

    return torch


def build_net(frames: int = 4, fov: int = 15, hidden: int = 512):
    """The paper's net; ``hidden`` (512) is the LSTM and FC width (tests shrink it)."""
    torch = _torch()
    nn = torch.nn

    class G2RLNet(nn.Module):
        def __init__(self):
            super().__init__()
            self.cnn = nn.Sequential(
                nn.Conv2d(3, 32, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
                nn.Conv2d(32, 64, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
                nn.Conv2d(64, 128, 3, padding=1), nn.ReLU(), nn.AdaptiveMaxPool2d(1), nn.Flatten())
            self.lstm = nn.LSTM(128, hidden, batch_first=True)
            self.head = nn.Sequential(nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                                      nn.Linear(hidden, 5))

        def forward(self, x):  # x: (B, T, 4, F, F) uint8 or float
            x = x.float()
            x = torch.stack([x[:, :, 0], torch.clamp(x[:, :, 1] + x[:, :, 2], max=1.0), x[:, :, 3]], dim=2)
            B, T = x.shape[:2]
            f = self.cnn(x.reshape(B * T, *x.shape[2:])).reshape(B, T, -1)
            out, _ = self.lstm(f)
            return self.head(out[:, -1])

    return G2RLNet()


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


def train_g2rl(*, steps: int, seed: int = 0, naive: bool = False, lr: float = PAPER["lr"],
               gamma: float = PAPER["gamma"], eps_start: float = PAPER["eps_start"], eps_end: float = PAPER["eps_end"],
               eps_steps: int = PAPER["eps_steps"], batch: int = 32, buffer: int = 50_000, learn_start: int = 1000,
               train_every: int = 4, target_every: int = 2000, train_kinds=("random", "regular", "free"),
               size: int = 100, distance: int | None = None, nm_cap: bool = True, stop_no_guidance: bool = True,
               log_every: int = 2000, log=None, threads: int = 1, time_limit_s: float | None = None,
               on_log=None, hidden: int = 512) -> dict:
    """Train for ``steps`` env steps; returns {"net", "curve" [(step, mean return, success)], ...}."""
    torch = _torch()
    from robomaze.envs.gridnav import GridNavEnv

    torch.set_num_threads(int(threads))
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    envs = {k: GridNavEnv(map_kind=k, size=size, distance=distance) for k in train_kinds}
    net = build_net(envs[train_kinds[0]].frames, envs[train_kinds[0]].fov, hidden)
    tgt = build_net(envs[train_kinds[0]].frames, envs[train_kinds[0]].fov, hidden)
    tgt.load_state_dict(net.state_dict())
    opt = torch.optim.RMSprop(net.parameters(), lr=lr)
    obs_shape = envs[train_kinds[0]].observation_space.shape
    rb = PrioritisedReplay(buffer, obs_shape, rng)
    curve, ep_returns, ep_success = [], [], []
    t, episode, t0 = 0, 0, time.time()
    while t < steps:
        kind = train_kinds[int(rng.integers(len(train_kinds)))]
        env = envs[kind]
        obs, info = env.reset(seed=int(seed) * 10**6 + episode)
        cap = 50 + 10 * episode if nm_cap else None
        ret, n, term, trunc = 0.0, 0, False, False
        while not (term or trunc) and t < steps:
            eps = max(eps_end, eps_start - (eps_start - eps_end) * t / max(1, eps_steps))
            if rng.random() < eps:
                a = int(rng.integers(5))
            else:
                with torch.no_grad():
                    a = int(net(torch.from_numpy(obs[None])).argmax(1).item())
            obs2, r, term, trunc, info = env.step(a)
            if naive:
                r = info["reward_step"] + info["reward_conflict"] + (0.1 * info["astar_length"] if term else 0.0)
            n += 1
            t += 1
            if cap is not None and n >= cap:
                trunc = True
            if stop_no_guidance and not term and obs2[-1, 3].sum() == 0:
                trunc = True
            rb.add(obs, a, r, obs2, float(term))
            ret += r
            obs = obs2
            if t >= learn_start and t % train_every == 0:
                beta = min(1.0, 0.4 + 0.6 * t / max(1, steps))
                idx, w = rb.sample(batch, beta)
                o = torch.from_numpy(rb.obs[idx])
                o2 = torch.from_numpy(rb.nxt[idx])
                with torch.no_grad():
                    a2 = net(o2).argmax(1, keepdim=True)
                    q2 = tgt(o2).gather(1, a2).squeeze(1)
                    y = torch.from_numpy(rb.rew[idx]) + gamma * (1 - torch.from_numpy(rb.done[idx])) * q2
                q = net(o).gather(1, torch.from_numpy(rb.act[idx])[:, None]).squeeze(1)
                td = y - q
                loss = (torch.from_numpy(w).float() * torch.nn.functional.smooth_l1_loss(q, y, reduction="none")).mean()
                opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
                opt.step()
                rb.set_priorities(idx, td.detach().numpy())
            if t % target_every == 0:
                tgt.load_state_dict(net.state_dict())
            if log_every and t % log_every == 0:
                recent = slice(-50, None)
                curve.append((t, float(np.mean(ep_returns[recent])) if ep_returns else None,
                              float(np.mean(ep_success[recent])) if ep_success else None, episode,
                              round(time.time() - t0, 1)))
                if on_log is not None:
                    on_log(net, curve)
                if log:
                    log(f"step {t} episodes {episode} eps {eps:.3f} return(50) {curve[-1][1]} "
                        f"success(50) {curve[-1][2]} {curve[-1][4]} s")
            if time_limit_s is not None and time.time() - t0 > time_limit_s:
                steps = t  # out of wall time: stop here and say so (steps_done)
        ep_returns.append(ret)
        ep_success.append(float(term))
        episode += 1
    return {"net": net, "curve": curve, "episodes": episode, "steps_done": t, "train_seconds": time.time() - t0,
            "naive": bool(naive), "lr": lr, "eps_steps": eps_steps, "train_kinds": list(train_kinds),
            "train_seeds": f"{int(seed) * 10**6}..{int(seed) * 10**6 + episode - 1}"}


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
    torch = _torch()
    torch.save({"state_dict": net.state_dict(), "meta": meta}, path)


def load(path: str):
    torch = _torch()
    ck = torch.load(path, map_location="cpu", weights_only=False)
    net = build_net()
    net.load_state_dict(ck["state_dict"])
    return net, ck.get("meta", {})


_TRAIN_KEYS = ("lr", "gamma", "eps_steps", "batch", "buffer", "learn_start", "train_every", "target_every",
               "size", "nm_cap", "stop_no_guidance", "threads")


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
        info = {"checkpoint": checkpoint, **{k: v for k, v in meta.items() if k != "curve"}}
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


__all__ = ["ENV_ID", "build_net", "evaluate_multi", "greedy_actor", "run_g2rl", "run_g2rl_naive", "team_actor",
           "train_g2rl"]
