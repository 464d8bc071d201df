"""``vin``: a value-iteration network for the tilt maze, trained by imitation of value-iteration labels.

Tamar et al. (2016), "Value Iteration Networks": a network whose recurrent core
*is* value iteration -- a learned reward map, Q = R + gamma * (transition kernel
applied to V), V = max over actions of Q, K times -- with the transition kernel
a learned 3x3 convolution, trained end to end on expert actions, so that it
learns a planner that runs on mazes it never saw. A 3x3 kernel moves value one
cell per iteration, the right model for a gridworld step; a tilt rolls the ball
until a wall stops it. Here the transition is therefore a learned *roll*: per
tilt d, a gate computed from the 3x3 wall (and goal) patch of every cell (a
small conv net, the only part that sees the maze) chooses where the rolling
ball goes next -- on diagonally, slide vertically, slide horizontally, or stop
-- and the value of "tilt d from cell c" is carried back along those gates:

    U_d(c) <- g_stop(c) V(c) + g_diag(c) U_d(c + (dr, dc)) + g_vert(c) U_d(c + (dr, 0))
              + g_hor(c) U_d(c + (0, dc))
    V(c)   <- R(c) + (1 - goal(c)) * gamma * max_d U_d(c)

iterated K = ``k_per_cell`` * (H + W) times from V = R (fully convolutional:
the same weights run on 16x16 and 32x32 mazes). ``U_d(ball)`` are the action
logits (times a learned inverse temperature); training minimises the cross
entropy to the value-iteration labels (`robomaze.agents.generalise.vi_labels`,
all optimal tilts weighted equally) on every labelled free cell of the train
mazes, with Adam. Nothing of robomaze.maze.tilt's rolling rule is given to the
network: it learns from the labels which wall patterns stop, deflect or pass
the ball. The reward conv starts at R = goal - 0.1 (a prior the labels may
overrule). ``budget`` counts gradient steps (minibatches of ``batch`` mazes).
torch runs on one CPU thread.
"""

from __future__ import annotations

import numpy as np

from robomaze.agents.generalise import protocol_runner, vi_labels
from robomaze.maze.tilt import DIAGONAL_DIRECTIONS


def _build(hidden: int, gamma: float):
    import torch
    from torch import nn
    from torch.nn import functional as F

    class RollVIN(nn.Module):
        def __init__(self):
            super().__init__()
            self.gate = nn.Sequential(nn.Conv2d(2, hidden, 3), nn.ReLU(), nn.Conv2d(hidden, hidden, 1), nn.ReLU(),
                                      nn.Conv2d(hidden, 4 * 4, 1))
            self.reward = nn.Conv2d(2, 1, 1)
            with torch.no_grad():
                self.reward.weight.zero_()
                self.reward.weight[0, 1] = 1.0
                self.reward.bias.fill_(-0.1)
            self.log_beta = nn.Parameter(torch.tensor(np.log(10.0), dtype=torch.float32))
            self.gamma = gamma
            shift = torch.zeros(12, 1, 3, 3)
            for d, (dr, dc) in enumerate(DIAGONAL_DIRECTIONS):
                for j, (er, ec) in enumerate(((dr, dc), (dr, 0), (0, dc))):
                    shift[3 * d + j, 0, 1 + er, 1 + ec] = 1.0
            self.register_buffer("shift", shift)

        def forward(self, walls, goal, k_per_cell: float = 3.0):
            """walls, goal: (B, H, W) float -> action logits (B, 4, H, W)."""
            b, h, w = walls.shape
            x = torch.stack([walls, goal], 1)
            xp = F.pad(x[:, :1], (1, 1, 1, 1), value=1.0)  # outside the grid is wall
            xp = torch.cat([xp, F.pad(x[:, 1:], (1, 1, 1, 1), value=0.0)], 1)
            g = torch.softmax(self.gate(xp).view(b, 4, 4, h, w), dim=2)  # direction, option
            r = self.reward(x)[:, 0]
            not_goal = 1.0 - goal
            v = r
            u = v.unsqueeze(1).expand(b, 4, h, w)
            for _ in range(max(1, int(round(k_per_cell * (h + w))))):
                # One grouped conv with fixed one-hot kernels reads, for every tilt, U at the
                # diagonal, vertical and horizontal neighbour: (B, 4 * 3, H, W).
                nb = F.conv2d(u, self.shift, padding=1, groups=4).view(b, 4, 3, h, w)
                u = (g[:, :, :3] * nb).sum(2) + g[:, :, 3] * v.unsqueeze(1)
                v = r + not_goal * self.gamma * u.max(dim=1).values
            return self.log_beta.exp() * u

    return RollVIN()


class VINLearner:
    def __init__(self, net, k_per_cell: float):
        self.net, self.k_per_cell = net, k_per_cell

    def scores(self, grids: np.ndarray) -> np.ndarray:
        import torch

        with torch.no_grad():
            g = torch.as_tensor(np.asarray(grids), dtype=torch.float32)
            out = [self.net(g[i:i + 64, 0], g[i:i + 64, 2], self.k_per_cell) for i in range(0, len(g), 64)]
        return torch.cat(out).numpy()


def fit_vin(train, *, budget: int, seed: int, batch: int = 16, lr: float = 1e-2, hidden: int = 32,
            gamma: float = 0.95, k_per_cell: float = 3.0, threads: int = 1) -> VINLearner:
    import torch

    if batch < 1 or hidden < 1 or not 0 < gamma < 1 or k_per_cell <= 0:
        raise ValueError(f"need batch >= 1, hidden >= 1, 0 < gamma < 1, k_per_cell > 0; got {batch}, {hidden}, "
                         f"{gamma}, {k_per_cell}")
    torch.set_num_threads(int(threads))
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    walls = torch.as_tensor(np.stack([m.walls for m in train]), dtype=torch.float32)
    goal = torch.zeros_like(walls)
    for i, m in enumerate(train):
        goal[i, m.goal[0], m.goal[1]] = 1.0
    lab = [vi_labels(m) for m in train]
    target = torch.as_tensor(np.stack([l.astype(np.float32) for l, _ in lab]))
    target = target / target.sum(1, keepdim=True).clamp(min=1.0)
    mask = torch.as_tensor(np.stack([mk for _, mk in lab]), dtype=torch.float32)
    net = _build(hidden, gamma)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    for _ in range(int(budget)):
        idx = torch.as_tensor(rng.integers(len(train), size=min(batch, len(train))))
        logits = net(walls[idx], goal[idx], k_per_cell)
        logp = torch.log_softmax(logits, dim=1)
        m = mask[idx]
        loss = -(target[idx] * logp).sum(1).mul(m).sum() / m.sum().clamp(min=1.0)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
        opt.step()
    net.eval()
    return VINLearner(net, k_per_cell)


run_vin = protocol_runner("vin", fit_vin, budget_unit="gradient steps", default_budget=1500)
