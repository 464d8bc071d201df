"""Swingy Monkey, thousands of games at once, as NumPy arrays.

The same tick as `robomaze.swingy.game.SwingyGame` (see its module docstring),
written over arrays of ``n`` games. Trees are at least ``5 * 115 + 1`` pixels
apart and leave the screen at ``x <= -115``, so no more than two are ever alive
in a game: each game holds ``TREE_SLOTS`` tree slots.
"""

from __future__ import annotations

import numpy as np

from robomaze.swingy.game import DEFAULT, EVENT_EDGE, EVENT_NONE, EVENT_TREE, SwingyConfig, check_gravity

TREE_SLOTS = 3
_BIG = np.int32(1 << 30)


class SwingyBatch:
    """``n`` independent games stepped together.

    ``step(jump)`` plays one tick of every game that is not over and returns the
    rewards; games that end set ``over`` and ``event`` and stay frozen until
    ``reset(mask)``. Arguments as in `SwingyGame`.
    """

    def __init__(self, n: int, rng: np.random.Generator, *, gravity=None, original_offsets: bool = False,
                 config: SwingyConfig = DEFAULT):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n (number of games) must be a positive integer, got {n!r}")
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.n, self.rng, self.config = int(n), rng, config
        self.fixed_gravity = check_gravity(gravity, config)
        self.original_offsets = bool(original_offsets)
        n, k = self.n, TREE_SLOTS
        self.gravity = np.zeros(n, np.int64)
        self.loc = np.zeros(n)
        self.vel = np.zeros(n, np.int64)
        self.score = np.zeros(n, np.int64)
        self.tick = np.zeros(n, np.int64)
        self.next_tree = np.zeros(n, np.int64)
        self.over = np.zeros(n, bool)
        self.event = np.zeros(n, np.int8)
        # int32 halves the memory traffic of the per-tick tree arithmetic (|x| < 1000)
        self.tx = np.zeros((n, k), np.int32)
        self.ty = np.zeros((n, k), np.int32)
        self.alive = np.zeros((n, k), bool)
        self.passed = np.zeros((n, k), bool)
        self._rows = np.arange(n)
        self.reset()

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Start new games where ``mask`` is True (all games when None)."""
        c = self.config
        idx = self._rows if mask is None else np.flatnonzero(mask)
        if idx.size == 0:
            return
        if self.fixed_gravity is None:
            g = np.asarray(c.gravities)[self.rng.integers(len(c.gravities), size=idx.size)]
        else:
            g = self.fixed_gravity
        self.gravity[idx] = g
        self.loc[idx] = c.monkey_start
        self.vel[idx] = 0
        self.score[idx] = 0
        self.tick[idx] = 0
        self.next_tree[idx] = 0
        self.over[idx] = False
        self.event[idx] = EVENT_NONE
        self.alive[idx] = False
        self.passed[idx] = False
        self._spawn(idx)

    def _spawn(self, idx: np.ndarray) -> None:
        idx = idx[self.next_tree[idx] <= 0]
        if idx.size == 0:
            return
        c, rng = self.config, self.rng
        self.next_tree[idx] = c.tree_spacing + rng.geometric(1.0 / c.tree_mean, size=idx.size)
        y = ((0.3 + rng.random(idx.size) * 0.65) * (c.screen_height - c.tree_gap)).astype(np.int32)
        slot = np.argmin(self.alive[idx], axis=1)  # first free slot
        self.tx[idx, slot] = c.screen_width + 1
        self.ty[idx, slot] = y
        self.alive[idx, slot] = True
        self.passed[idx, slot] = False

    def step(self, jump: np.ndarray, active: np.ndarray | None = None) -> np.ndarray:
        """One tick of every live game (and, with ``active``, only where it is True); ``jump`` is a
        boolean (or 0/1) array of length n. Games that do not tick get reward 0."""
        c = self.config
        jump = np.asarray(jump)
        if jump.shape != (self.n,):
            raise ValueError(f"jump must have shape ({self.n},), got {jump.shape}")
        live = ~self.over if active is None else ~self.over & np.asarray(active, bool)
        j = np.flatnonzero(live & (jump != 0))
        if j.size:
            self.vel[j] = self.rng.poisson(c.impulse, size=j.size)
        self.alive &= self.tx > -c.tree_width
        g = np.where(live, self.gravity, 0)
        self.loc -= np.where(live, self.vel, 0)
        self.vel -= g
        half = c.monkey_height / 2
        top = self.loc - half
        bot = self.loc + half
        self.next_tree -= c.horz_speed * live
        self.tx -= c.horz_speed * live[:, None]
        hit_l, mr = c.monkey_left + c.monkey_hit_inset, c.monkey_right
        x, right = self.tx, self.tx + c.tree_width
        overlap = self.alive & (((x < hit_l) & (right > hit_l)) | ((x < mr) & (right > mr)))
        outside = (top[:, None] < self.ty) | (bot[:, None] > self.ty + c.tree_gap)
        tree_hit = (overlap & outside).any(axis=1) & live
        newly = self.alive & ~self.passed & (hit_l > right) & live[:, None]
        self.passed |= newly
        gained = newly.sum(axis=1)
        self.score += gained
        self.tick += live
        edge_hit = live & ((bot > c.screen_height) | (top < 0))
        tree_hit &= ~edge_hit
        reward = np.where(gained > 0, c.tree_reward, 0.0)
        reward[tree_hit] = c.tree_penalty
        reward[edge_hit] = c.edge_penalty
        reward[~live] = 0.0
        self.event[edge_hit] = EVENT_EDGE
        self.event[tree_hit] = EVENT_TREE
        self.over |= edge_hit | tree_hit
        self._spawn(np.flatnonzero(~self.over & live))
        return reward

    def _next_slot(self) -> np.ndarray:
        c = self.config
        if self.original_offsets:
            cand = self.alive & (self.tx + c.legacy_select >= c.monkey_left)
            fallback = np.where(self.alive, self.tx, _BIG).argmin(axis=1)  # oldest
            first = np.where(cand, self.tx, _BIG).argmin(axis=1)
        else:
            cand = self.alive & ~self.passed
            fallback = np.where(self.alive, self.tx, -_BIG).argmax(axis=1)  # newest
            first = np.where(cand, self.tx, _BIG).argmin(axis=1)
        return np.where(cand.any(axis=1), first, fallback)

    def features(self, out: np.ndarray | None = None) -> np.ndarray:
        """(n, 4) float32: Vm, Bm, Dt, Bt per game (see `SwingyGame.features`)."""
        c = self.config
        slot = self._next_slot()
        rows = self._rows
        if out is None:
            out = np.empty((self.n, 4), np.float32)
        off = c.legacy_dist if self.original_offsets else 0
        out[:, 0] = self.vel
        out[:, 1] = c.screen_height - self.loc - c.monkey_height / 2
        out[:, 2] = self.tx[rows, slot] + off - c.monkey_right
        out[:, 3] = c.screen_height - self.ty[rows, slot] - c.tree_gap
        return out
