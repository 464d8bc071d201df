"""Scenario geometry: walls as segments, spawn areas, goals; vectorised distance queries.

A scenario is a set of zero-thickness wall segments, one or more groups (where
their agents start, where they must go) and the figures of the source (seeds/000):
room 15 x 15 m with one 0.8 m door, corridor 15 x 2 m with two opposing groups,
agents of radius 0.3 m. RiMEA test 1 (a 2 x 40 m corridor, one agent) is here
too, to check the social force baseline against its 26-34 s window.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

RADIUS = 0.3  # m, seeds/000 slide 16
V_MAX = 1.8  # m/s, seeds/000 slide 16


@dataclass(frozen=True)
class Goal:
    """Where a group heads: ``target`` is a segment the agent walks towards (its
    nearest point gives the goal direction); the agent has arrived once its
    centre's coordinate ``axis`` passes ``threshold`` in direction ``sign``."""

    target: tuple[tuple[float, float], tuple[float, float]]
    axis: int
    threshold: float
    sign: int

    def __post_init__(self):
        if self.axis not in (0, 1) or self.sign not in (-1, 1):
            raise ValueError(f"goal axis must be 0/1 and sign -1/+1, got axis={self.axis}, sign={self.sign}")


@dataclass(frozen=True)
class Group:
    name: str
    spawn: tuple[float, float, float, float]  # x0, y0, x1, y1 of the agents' centres
    goal: Goal
    heading: float | None = None  # initial heading (rad); None = uniform at random
    heading_spread: float = np.pi  # half-width of the uniform initial-heading window


@dataclass(frozen=True)
class Scenario:
    name: str
    walls: np.ndarray  # (M, 2, 2) segments
    bounds: tuple[float, float, float, float]  # drawing extent x0, y0, x1, y1
    groups: tuple[Group, ...]
    k_neighbours: int
    decisions: int  # decision budget when simulating (700 room, 80 corridor, seeds/000)
    learn_decisions: int = 150  # episode length when learning (seeds/000 slide 43)
    door: tuple[tuple[float, float], tuple[float, float]] | None = None  # where exit flow is counted
    measure_area: tuple[float, float, float, float] | None = None  # fundamental-diagram box
    radius: float = RADIUS
    extent: float = field(default=0.0)  # normalisation length of goal distances

    def group_of(self, n_agents: int) -> np.ndarray:
        """Group index of each of ``n_agents`` agents (split as evenly as possible)."""
        g = len(self.groups)
        return np.arange(n_agents) % g if g > 1 else np.zeros(n_agents, dtype=np.int64)


def room(size: float = 15.0, door_width: float = 0.8, radius: float = RADIUS, decisions: int = 700,
         k_neighbours: int = 2) -> Scenario:
    """The room of seeds/000: a ``size`` square, one door of ``door_width`` in the
    middle of its east wall; agents start anywhere inside and leave through the door."""
    if size <= 4 * radius:
        raise ValueError(f"room size {size} m is too small for agents of radius {radius} m")
    if not 2 * radius < door_width < size:
        raise ValueError(f"door_width must exceed the agent diameter {2 * radius} m and be under the room "
                         f"size {size} m, got {door_width}")
    c, h = size / 2, door_width / 2
    walls = np.array([
        [[0, 0], [size, 0]],
        [[size, size], [0, size]],
        [[0, size], [0, 0]],
        [[size, 0], [size, c - h]],
        [[size, c + h], [size, size]],
    ], dtype=np.float64)
    m = radius + 1e-3
    goal = Goal(target=((size + radius, c - h + radius), (size + radius, c + h - radius)), axis=0,
                threshold=size + radius, sign=1)
    grp = Group("evacuees", (m, m, size - m, size - m), goal)
    return Scenario("room", walls, (0.0, 0.0, size + 1.5, size), (grp,), k_neighbours, decisions,
                    door=((size, c - h), (size, c + h)), measure_area=(size - 3.0, c - 1.5, size, c + 1.5),
                    radius=radius, extent=float(np.hypot(size, size)))


def corridor(length: float = 15.0, width: float = 2.0, radius: float = RADIUS, decisions: int = 80,
             k_neighbours: int = 3, start_depth: float = 3.0) -> Scenario:
    """The corridor of seeds/000: ``length`` x ``width``, closed at both ends; group
    "east" starts in the west ``start_depth`` metres and must reach the east ones,
    group "west" the other way round."""
    if width <= 2 * radius or length <= 2 * start_depth:
        raise ValueError(f"corridor {length} x {width} m cannot hold two start areas of {start_depth} m "
                         f"and agents of radius {radius} m")
    walls = np.array([
        [[0, 0], [length, 0]],
        [[length, 0], [length, width]],
        [[length, width], [0, width]],
        [[0, width], [0, 0]],
    ], dtype=np.float64)
    m = radius + 1e-3
    lo, hi = radius, width - radius
    east = Group("east", (m, m, start_depth, width - m),
                 Goal(((length - start_depth, lo), (length - start_depth, hi)), 0, length - start_depth, 1),
                 heading=0.0, heading_spread=np.pi / 4)
    west = Group("west", (length - start_depth, m, length - m, width - m),
                 Goal(((start_depth, lo), (start_depth, hi)), 0, start_depth, -1),
                 heading=np.pi, heading_spread=np.pi / 4)
    return Scenario("corridor", walls, (0.0, 0.0, length, width), (east, west), k_neighbours, decisions,
                    measure_area=(length / 2 - 1.5, 0.0, length / 2 + 1.5, width), radius=radius,
                    extent=float(length))


def rimea_test1(length: float = 40.0, width: float = 2.0, radius: float = RADIUS) -> Scenario:
    """RiMEA test 1: one person walks a ``length`` m corridor (arrival at 40 m walked)."""
    walls = np.array([[[0, 0], [length + 2, 0]], [[length + 2, width], [0, width]], [[0, width], [0, 0]]],
                     dtype=np.float64)
    y = width / 2
    goal = Goal(((length + radius, y), (length + radius, y)), 0, length + radius, 1)
    grp = Group("walker", (radius, y, radius, y), goal, heading=0.0, heading_spread=0.0)
    return Scenario("rimea1", walls, (0.0, 0.0, length + 2, width), (grp,), 1, 1000, radius=radius,
                    extent=float(length))


SCENARIOS = {"room": room, "corridor": corridor, "rimea1": rimea_test1}


def make_scenario(name: str, **kwargs) -> Scenario:
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}: expected one of {sorted(SCENARIOS)}")
    return SCENARIOS[name](**kwargs)


# --------------------------------------------------------------------- queries
def point_segment(points: np.ndarray, segs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each point (N, 2) to each segment (M, 2, 2) and the closest
    points (N, M, 2), in one broadcast."""
    a = segs[None, :, 0, :]
    ab = segs[None, :, 1, :] - a
    ap = points[:, None, :] - a
    denom = np.maximum((ab * ab).sum(-1), 1e-18)
    t = np.clip((ap * ab).sum(-1) / denom, 0.0, 1.0)
    closest = a + t[..., None] * ab
    diff = points[:, None, :] - closest
    return np.sqrt((diff * diff).sum(-1)), closest


def _cross(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def swept_segment_distance(p0: np.ndarray, p1: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Smallest distance between each motion segment p0[i] -> p1[i] and each wall
    segment (N, M): zero when they cross, else the least endpoint-to-segment distance."""
    d0, _ = point_segment(p0, segs)
    d1, _ = point_segment(p1, segs)
    dist = np.minimum(d0, d1)
    # the wall's endpoints against the motion segments
    motion = np.stack([p0, p1], axis=1)
    e0, _ = point_segment(segs[:, 0, :], motion)
    e1, _ = point_segment(segs[:, 1, :], motion)
    dist = np.minimum(dist, np.minimum(e0, e1).T)
    a, b = segs[None, :, 0, :], segs[None, :, 1, :]
    p, q = p0[:, None, :], p1[:, None, :]
    o1, o2 = _cross(b - a, p - a), _cross(b - a, q - a)
    o3, o4 = _cross(q - p, a - p), _cross(q - p, b - p)
    crossing = (o1 * o2 < 0) & (o3 * o4 < 0)
    return np.where(crossing, 0.0, dist)


def pair_min_distance(pos: np.ndarray, disp: np.ndarray) -> np.ndarray:
    """Smallest distance (N, N) between agents i and j while both move linearly
    from ``pos`` by ``disp`` over the same interval (continuous collision check)."""
    d0 = pos[:, None, :] - pos[None, :, :]
    dv = disp[:, None, :] - disp[None, :, :]
    vv = (dv * dv).sum(-1)
    t = np.clip(-(d0 * dv).sum(-1) / np.maximum(vv, 1e-18), 0.0, 1.0)
    c = d0 + t[..., None] * dv
    return np.sqrt((c * c).sum(-1))


def start_capacity(rect, radius: float, gap: float = 0.02) -> int:
    """How many centres a start area (x0, y0, x1, y1 of the centres) holds at
    the sampler's spacing ``2 radius + gap``, on the densest (hexagonal) lattice
    in either orientation: an upper bound; random placement fills far less
    (about half, random sequential adsorption jams near 55 % of the plane)."""
    x0, y0, x1, y1 = rect
    s = 2 * radius + gap
    best = 0
    for w, h in ((x1 - x0, y1 - y0), (y1 - y0, x1 - x0)):
        rows = int(np.floor(h / (s * np.sqrt(3) / 2) + 1e-9)) + 1
        per = int(np.floor(w / s + 1e-9)) + 1
        per_odd = int(np.floor((w - s / 2) / s + 1e-9)) + 1 if w >= s / 2 else 0
        best = max(best, (rows + 1) // 2 * per + rows // 2 * per_odd)
    return best


def sample_positions(rng: np.random.Generator, rects: np.ndarray, radius: float, walls: np.ndarray,
                     max_tries: int = 20000) -> np.ndarray:
    """Non-overlapping centres, agent i uniform in ``rects[i]`` (x0, y0, x1, y1),
    clear of walls and of each other by a small gap (rejection sampling)."""
    n = len(rects)
    out = np.empty((n, 2))
    gap = 2 * radius + 0.02
    for i in range(n):
        x0, y0, x1, y1 = rects[i]
        for _ in range(max_tries):
            p = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
            if i and np.min(np.hypot(*(out[:i] - p).T)) < gap:
                continue
            if point_segment(p[None], walls)[0].min() < radius + 0.01:
                continue
            out[i] = p
            break
        else:
            cap = start_capacity(rects[i], radius)
            raise ValueError(f"could not place {n} agents of radius {radius} m in their start areas "
                             f"(placed {i}; the area holds at most {cap} by hexagonal packing, random "
                             f"placement far fewer): use fewer agents or a larger area")
    return out
