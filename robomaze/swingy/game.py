"""Swingy Monkey, one game at a time, in plain Python scalars.

A headless re-implementation of the Harvard CS181 Practical 4 game
(``SwingyMonkey.py``, 2018-19 version; constants in REFERENCES.md "Swingy
Monkey"). Internally, like the original, vertical positions are screen rows
(y grows downwards) and the monkey's velocity is positive upwards; the state the
player sees is in heights above the screen's bottom edge, as in the original's
``get_state()``.

One tick of the original's ``game_loop`` is: maybe spawn a tree, ask the player,
maybe jump (velocity := Poisson(15)), move the monkey, apply gravity, move the
trees, collide, score. Here a tree spawn that opens tick ``t + 1`` happens at the
end of tick ``t`` so that the state the player sees after ``step`` is exactly the
state the original's action callback would see; the random draws come in the
original's order (geometric gap, tree height, jump impulse).

Scalars rather than NumPy arrays because a single game is a handful of numbers:
array overhead would dominate (the batched form in ``batch.py`` is the array one).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SwingyConfig:
    """The original's constants ("Don't change these!!!" in SwingyMonkey.py)."""

    screen_width: int = 600
    screen_height: int = 400
    horz_speed: int = 25
    impulse: float = 15.0  # mean of the Poisson jump velocity
    gravities: tuple[int, ...] = (1, 4)
    tree_mean: float = 5.0  # geometric(1 / tree_mean) extra pixels between trees
    tree_gap: int = 200
    tree_width: int = 115  # width of res/tree-pixel.bmp: the trunk
    monkey_width: int = 62  # res/monkey.bmp
    monkey_height: int = 57
    monkey_hit_inset: int = 15  # the original tests collisions from monkey_left + 15
    edge_penalty: float = -10.0
    tree_penalty: float = -5.0
    tree_reward: float = 1.0
    # The original's get_state() still uses the offsets of an older tree image
    # (trunk at x + 215 .. x + 290): selection tests x + 290 >= monkey_left and
    # dist reports x + 215 - monkey_right.
    legacy_select: int = 290
    legacy_dist: int = 215

    @property
    def monkey_left(self) -> float:
        return self.screen_width / 2 - self.monkey_width / 2

    @property
    def monkey_right(self) -> float:
        return self.monkey_left + self.monkey_width

    @property
    def monkey_start(self) -> float:
        """Screen row of the monkey's centre at the start (the original's monkey_loc)."""
        return self.screen_height / 2 - self.monkey_height / 2

    @property
    def tree_spacing(self) -> int:
        return self.tree_width * 5


DEFAULT = SwingyConfig()

EVENT_NONE, EVENT_TREE, EVENT_EDGE = 0, 1, 2


def check_gravity(gravity, config: SwingyConfig = DEFAULT):
    """``None`` (draw per game) or one of the config's gravities; anything else is an error."""
    if gravity is None:
        return None
    if isinstance(gravity, bool) or not isinstance(gravity, (int, np.integer)) or int(gravity) <= 0:
        raise ValueError(f"gravity must be None (drawn per game from {config.gravities}) or a positive "
                         f"integer, got {gravity!r}")
    return int(gravity)


class SwingyGame:
    """One game. ``reset()`` starts a game, ``step(jump)`` plays one tick.

    ``gravity``: None draws it per game from ``config.gravities`` (the original);
    an integer fixes it. ``original_offsets``: report the next tree as the
    original's ``get_state()`` does (legacy offsets); otherwise the next tree is
    the nearest one the monkey has not yet passed and ``dist`` is the horizontal
    gap between its trunk and the monkey's right edge (negative while they
    overlap; when no unpassed tree is on screen yet, the last passed one).
    """

    def __init__(self, rng: np.random.Generator, *, gravity=None, original_offsets: bool = False,
                 config: SwingyConfig = DEFAULT):
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.rng = rng
        self.config = config
        self.fixed_gravity = check_gravity(gravity, config)
        self.original_offsets = bool(original_offsets)
        c = config
        self._ml, self._mr = c.monkey_left, c.monkey_right
        self._hit_l = c.monkey_left + c.monkey_hit_inset
        self._half_h = c.monkey_height / 2
        self.reset()

    # -- game -------------------------------------------------------------------------------
    def reset(self) -> None:
        c = self.config
        if self.fixed_gravity is None:
            self.gravity = int(c.gravities[self.rng.integers(len(c.gravities))])
        else:
            self.gravity = self.fixed_gravity
        self.trees: list[list] = []  # [x, y (screen row of the gap's top), passed]
        self.next_tree = 0
        self.loc = c.monkey_start
        self.vel = 0
        self.score = 0
        self.tick = 0
        self.over = False
        self.event = EVENT_NONE
        self._spawn()

    def _spawn(self) -> None:
        if self.next_tree <= 0:
            c = self.config
            rng = self.rng
            self.next_tree = c.tree_spacing + int(rng.geometric(1.0 / c.tree_mean))
            y = int((0.3 + rng.random() * 0.65) * (c.screen_height - c.tree_gap))
            self.trees.append([c.screen_width + 1, y, False])

    def step(self, jump) -> float:
        """Play one tick; return the reward. ``self.over`` / ``self.event`` say how it ended."""
        if self.over:
            raise RuntimeError("the game is over: call reset() first")
        c = self.config
        if jump:
            self.vel = int(self.rng.poisson(c.impulse))
        trees = self.trees
        if trees[0][0] <= -c.tree_width:
            trees.pop(0)
        self.loc -= self.vel
        self.vel -= self.gravity
        top = self.loc - self._half_h
        bot = self.loc + self._half_h
        self.next_tree -= c.horz_speed
        hit_l, mr, w = self._hit_l, self._mr, c.tree_width
        tree_hit = passed = False
        for t in trees:
            x = t[0] = t[0] - c.horz_speed
            if (x < hit_l < x + w) or (x < mr < x + w):
                if top < t[1] or bot > t[1] + c.tree_gap:
                    tree_hit = True
            if not t[2] and hit_l > x + w:
                t[2] = True
                self.score += 1
                passed = True
        self.tick += 1
        if bot > c.screen_height or top < 0:
            self.over, self.event = True, EVENT_EDGE
            return c.edge_penalty
        if tree_hit:
            self.over, self.event = True, EVENT_TREE
            return c.tree_penalty
        self._spawn()
        return c.tree_reward if passed else 0.0

    # -- what the player sees ---------------------------------------------------------------
    def _next_tree(self) -> list:
        trees = self.trees
        if self.original_offsets:
            for t in trees:
                if t[0] + self.config.legacy_select >= self._ml:
                    return t
            return trees[0]
        for t in trees:
            if not t[2]:
                return t
        return trees[-1]

    def features(self) -> tuple[float, float, float, float]:
        """The write-up's four quantities: (Vm, Bm, Dt, Bt) = monkey velocity, monkey bottom,
        distance to the next tree, bottom of that tree's gap (heights above the screen bottom)."""
        c = self.config
        t = self._next_tree()
        off = c.legacy_dist if self.original_offsets else 0
        return (float(self.vel), c.screen_height - self.loc - self._half_h, float(t[0] + off - self._mr),
                float(c.screen_height - t[1] - c.tree_gap))

    def state(self) -> dict:
        """The original's state dictionary (score, tree dist/top/bot, monkey vel/top/bot)."""
        c = self.config
        vel, bot, dist, tbot = self.features()
        return {"score": self.score,
                "tree": {"dist": dist, "top": tbot + c.tree_gap, "bot": tbot},
                "monkey": {"vel": vel, "top": bot + c.monkey_height, "bot": bot}}
