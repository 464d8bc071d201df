"""Run and macroscopic metrics of seeds/000: arrival, evacuation time, exit flow,
path length, crashes, corridor success; fundamental diagram against Weidmann,
density maps, speed against distance to the nearest agent.

Everything works on a `Trace`: positions and velocities sampled at a fixed
interval (NaN rows for agents no longer in the scene) plus per-agent arrival
times and path lengths. The kinematic world and the social force model both
produce one, and every number, crashes included, is computed from it by the
same code (`run_metrics`): no agent reports its own crash count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def weidmann_speed(rho) -> np.ndarray:
    """Weidmann 1993: v(rho) = 1.34 [1 - exp(-1.913 (1/rho - 1/5.4))] m/s (0 beyond 5.4 m^-2)."""
    rho = np.asarray(rho, dtype=np.float64)
    with np.errstate(divide="ignore"):
        v = 1.34 * (1.0 - np.exp(-1.913 * (1.0 / rho - 1.0 / 5.4)))
    return np.clip(np.where(rho > 0, v, 1.34), 0.0, None)


# Contact distance: two discs are in contact while their surfaces are within
# CONTACT_MARGIN of each other (a disc and a wall likewise). The kinematic world
# stops a move 1e-6 m short of contact, so 2 cm counts every touch and no near miss
# of a walker passing at a normal distance; social-force discs, which may overlap,
# are measured by the same rule with their own radius.
CONTACT_MARGIN = 0.02  # m
# Exit flow is counted while a queue stands at the door: at least QUEUE_MIN
# agents within QUEUE_RADIUS of the door's centre (a half disc of 3.5 m^2: a
# density of 1.4 m^-2 or more). That is the bottleneck flow the measurements
# (Seyfried 2009, Kretz 2006, Nagai 2006) report, not the mean over a run whose
# start and tail are thin.
QUEUE_MIN, QUEUE_RADIUS = 5, 1.5  # agents, m
QUEUE_MIN_S = 2.0  # s of standing queue below which no flow is reported (n/a)


@dataclass
class Trace:
    dt: float  # s between samples
    pos: np.ndarray  # (T, N, 2), NaN where the agent is gone
    vel: np.ndarray  # (T, N, 2)
    arrival_time: np.ndarray  # (N,) s, NaN if never arrived
    path_length: np.ndarray  # (N,) m
    duration: float  # s simulated
    radius: float  # m, the discs' radius (contacts are measured with it)
    walls: np.ndarray  # (M, 2, 2) wall segments
    budget_s: float  # s the run was allowed (evacuation time is censored there)
    door: tuple | None = None  # ((x, y), (x, y)) where the exit flow is counted
    n_groups: int = 1


class ContactCounter:
    """The contact rule of `contacts`, one sample at a time (a frame's running
    count uses it too, so pictures and tables count alike)."""

    def __init__(self, n: int, radius: float, walls: np.ndarray, margin: float = CONTACT_MARGIN):
        self.r, self.walls = float(radius), np.asarray(walls, dtype=np.float64)
        self.lim_a, self.lim_w = 2 * self.r + margin, self.r + margin
        self.prev_a = np.zeros((n, n), dtype=bool)
        self.prev_w = np.zeros((n, len(self.walls)), dtype=bool)
        self.crashes = np.zeros(n, dtype=np.int64)
        self.agent_contacts = self.wall_contacts = 0
        self.overlap_max = 0.0
        self._iu = np.triu_indices(n, 1)

    def update(self, p: np.ndarray) -> np.ndarray:
        """Take one sample ``p`` (N, 2), NaN for agents gone; returns which agents
        are in a contact now (N,)."""
        from robomaze.crowd.geometry import point_segment

        ok = np.isfinite(p[:, 0])
        n = len(p)
        if not ok.any():
            self.prev_a[:] = False
            self.prev_w[:] = False
            return np.zeros(n, dtype=bool)
        q = np.where(ok[:, None], p, 0.0)
        d = np.hypot(q[:, None, 0] - q[None, :, 0], q[:, None, 1] - q[None, :, 1])
        both = ok[:, None] & ok[None, :]
        np.fill_diagonal(both, False)
        cur_a = both & (d <= self.lim_a)
        if both.any():
            self.overlap_max = max(self.overlap_max, float((2 * self.r - d[both]).max()))
        new_a = cur_a & ~self.prev_a
        self.agent_contacts += int(new_a[self._iu].sum())
        self.crashes += new_a.sum(1)
        wd = np.full((n, len(self.walls)), np.inf)
        wd[ok] = point_segment(q[ok], self.walls)[0]
        cur_w = wd <= self.lim_w
        self.overlap_max = max(self.overlap_max, float((self.r - wd[ok]).max()))
        new_w = cur_w & ~self.prev_w
        self.wall_contacts += int(new_w.sum())
        self.crashes += new_w.sum(1)
        self.prev_a, self.prev_w = cur_a, cur_w
        return cur_a.any(1) | cur_w.any(1)

    @property
    def total(self) -> int:
        return self.agent_contacts + self.wall_contacts


def contacts(pos: np.ndarray, radius: float, walls: np.ndarray, margin: float = CONTACT_MARGIN) -> dict:
    """Contacts measured from a trajectory ``pos`` (T, N, 2), NaN for agents gone.

    A contact between two discs starts at the first sample at which their centres
    are within ``2 radius + margin`` and counts once until they part (are farther
    apart again, or one leaves); a disc and a wall segment likewise within
    ``radius + margin``. Returns ``agent_contacts`` and ``wall_contacts`` (event
    counts), ``crashes`` (N,) (events each agent took part in), ``in_contact``
    (T, N) bool (in any contact at that sample), ``overlap_max_m`` (deepest
    overlap of two discs or of a disc into a wall, 0 when none).
    """
    T, N = pos.shape[:2]
    cc = ContactCounter(N, radius, walls, margin)
    in_contact = np.zeros((T, N), dtype=bool)
    for t in range(T):
        in_contact[t] = cc.update(pos[t])
    over = cc.overlap_max
    return {"agent_contacts": cc.agent_contacts, "wall_contacts": cc.wall_contacts, "crashes": cc.crashes,
            "in_contact": in_contact,
            "overlap_max_m": over if over > 1e-9 else 0.0}  # rounding of an exact touch is no overlap


def queue_flow(tr: Trace, queue_min: int = QUEUE_MIN, queue_radius: float = QUEUE_RADIUS) -> tuple:
    """(persons/s through the door while a queue stands there, seconds of
    standing queue): arrivals in the sample intervals that begin with at least
    ``queue_min`` agents within ``queue_radius`` of the door's centre, over the
    time of those intervals. (None, s) when the queue stood under `QUEUE_MIN_S`
    or there is no door."""
    if tr.door is None:
        return None, 0.0
    c = 0.5 * (np.asarray(tr.door[0], float) + np.asarray(tr.door[1], float))
    d = np.hypot(tr.pos[..., 0] - c[0], tr.pos[..., 1] - c[1])
    queued = (np.nan_to_num(d, nan=np.inf) <= queue_radius).sum(1) >= queue_min  # (T,)
    standing = queued[:-1]  # interval [t, t + dt) starts with a queue
    secs = float(standing.sum() * tr.dt)
    if secs < QUEUE_MIN_S:
        return None, secs
    at = tr.arrival_time[np.isfinite(tr.arrival_time)]
    k = np.clip(np.ceil(at / tr.dt - 1e-9).astype(np.int64) - 1, 0, len(standing) - 1)
    return float(standing[k].sum() / secs), secs


def exit_flow(arrival_time: np.ndarray, lo: float = 0.1, hi: float = 0.9) -> float | None:
    """Arrival flow in persons/s between the ``lo`` and ``hi`` quantiles of the
    arrivals (start-up and last stragglers excluded); None when fewer than 3
    arrived. The leaderboard's flow is `queue_flow`; this is kept for comparison."""
    t = np.sort(arrival_time[np.isfinite(arrival_time)])
    if len(t) < 3:
        return None
    a, b = int(np.floor(lo * (len(t) - 1))), int(np.ceil(hi * (len(t) - 1)))
    span = t[b] - t[a]
    return float((b - a) / span) if span > 0 else None


def run_metrics(tr: Trace) -> dict:
    """Every run's metrics, the same function for every agent (learners,
    baselines, social force).

    ``score`` (the primary one, room and corridor alike) = arrived fraction x
    (1 - contact share), where the contact share is the fraction of agent-samples
    (an agent still in the scene, at one sample) spent in contact with another
    disc or a wall (`contacts`). 1 means everyone arrived without touching
    anyone; standing still scores 0, and so does a crowd that gets out only by
    shoving. ``crashes_per_agent`` = contact events each agent took part in,
    averaged over all agents (an agent-agent contact counts for both).
    ``evacuation_time_s`` is the last arrival, or the budget with ``censored``
    True when someone never arrived (then it is a lower bound).
    ``path_length_m`` averages every agent, ``path_length_arrived_m`` those that
    arrived (None if none). ``exit_flow_pps`` is `queue_flow` (None without a
    door or a standing queue)."""
    n = len(tr.arrival_time)
    arrived = np.isfinite(tr.arrival_time)
    frac = float(arrived.mean())
    c = contacts(tr.pos, tr.radius, tr.walls)
    present = np.isfinite(tr.pos[..., 0])
    share = float(c["in_contact"][present].mean()) if present.any() else 0.0
    flow, qsecs = queue_flow(tr)
    censored = not bool(arrived.all())
    return {
        "score": frac * (1.0 - share),
        "arrived_fraction": frac,
        "all_arrived": bool(arrived.all()),
        "evacuation_time_s": float(tr.budget_s) if censored else float(np.max(tr.arrival_time)),
        "censored": censored,
        "exit_flow_pps": flow,
        "queue_s": qsecs,
        "exit_flow_10_90_pps": exit_flow(tr.arrival_time),
        "path_length_m": float(tr.path_length.mean()),
        "path_length_arrived_m": float(tr.path_length[arrived].mean()) if arrived.any() else None,
        "crashes_per_agent": float(c["crashes"].mean()),
        "agent_contacts": int(c["agent_contacts"]),
        "wall_contacts": int(c["wall_contacts"]),
        "overlap_max_m": float(c["overlap_max_m"]),
        "contact_share": share,
        "n_agents": int(n),
        "radius_m": float(tr.radius),
        "simulated_s": float(tr.duration),
    }


def fundamental_diagram(tr: Trace, area: tuple[float, float, float, float], bins=None) -> dict:
    """Mean speed by density in a measurement box (x0, y0, x1, y1): each sample
    gives rho = N_in / area and the mean speed of those inside."""
    x0, y0, x1, y1 = area
    A = (x1 - x0) * (y1 - y0)
    p, v = tr.pos, tr.vel
    inside = (p[..., 0] >= x0) & (p[..., 0] <= x1) & (p[..., 1] >= y0) & (p[..., 1] <= y1)
    cnt = inside.sum(1)
    sp = np.hypot(v[..., 0], v[..., 1])
    ok = cnt > 0
    rho = cnt[ok] / A
    vmean = np.where(inside, sp, 0.0).sum(1)[ok] / cnt[ok]
    bins = np.arange(0.0, 5.6, 0.25) if bins is None else np.asarray(bins)
    which = np.digitize(rho, bins) - 1
    centres, speeds, counts = [], [], []
    for b in range(len(bins) - 1):
        sel = which == b
        if sel.sum() >= 3:
            centres.append(0.5 * (bins[b] + bins[b + 1]))
            speeds.append(float(vmean[sel].mean()))
            counts.append(int(sel.sum()))
    c = np.array(centres)
    return {"density": c.tolist(), "speed": speeds, "samples": counts,
            "weidmann": weidmann_speed(c).tolist() if len(c) else [],
            "rmse_vs_weidmann": float(np.sqrt(np.mean((np.array(speeds) - weidmann_speed(c)) ** 2)))
            if len(c) else None}


def density_map(tr: Trace, bounds: tuple[float, float, float, float], cell: float = 0.25) -> np.ndarray:
    """Mean persons per m^2 in each ``cell`` over the trace (rows = y, cols = x)."""
    x0, y0, x1, y1 = bounds
    nx, ny = max(1, int(np.ceil((x1 - x0) / cell))), max(1, int(np.ceil((y1 - y0) / cell)))
    p = tr.pos.reshape(-1, 2)
    p = p[np.isfinite(p[:, 0])]
    h, _, _ = np.histogram2d(p[:, 1], p[:, 0], bins=[ny, nx], range=[[y0, y0 + ny * cell], [x0, x0 + nx * cell]])
    return h / (len(tr.pos) * cell * cell)


def speed_vs_nearest(tr: Trace, bins=None) -> dict:
    """Mean speed against the centre distance to the nearest other agent."""
    bins = np.arange(0.6, 3.01, 0.2) if bins is None else np.asarray(bins)
    ds, ss = [], []
    for p, v in zip(tr.pos, tr.vel):
        ok = np.isfinite(p[:, 0])
        q = p[ok]
        if len(q) < 2:
            continue
        d = np.hypot(*(q[:, None] - q[None]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        ds.append(d.min(1))
        ss.append(np.hypot(v[ok, 0], v[ok, 1]))
    if not ds:
        return {"distance": [], "speed": []}
    d, s = np.concatenate(ds), np.concatenate(ss)
    which = np.digitize(d, bins) - 1
    cen, spd = [], []
    for b in range(len(bins) - 1):
        sel = which == b
        if sel.sum() >= 5:
            cen.append(0.5 * (bins[b] + bins[b + 1]))
            spd.append(float(s[sel].mean()))
    return {"distance": cen, "speed": spd}


def save_heatmap(grid: np.ndarray, path: str, *, scale_px: int = 16, vmax: float | None = None) -> None:
    """Write a density grid as a colour heat-map PNG (OpenCV, y up)."""
    import cv2

    g = np.flipud(grid)
    top = vmax if vmax is not None else max(float(g.max()), 1e-9)
    img = np.clip(g / top * 255.0, 0, 255).astype(np.uint8)
    img = cv2.resize(img, (img.shape[1] * scale_px, img.shape[0] * scale_px), interpolation=cv2.INTER_NEAREST)
    if not cv2.imwrite(path, cv2.applyColorMap(img, cv2.COLORMAP_INFERNO)):
        raise OSError(f"could not write {path}")


class TraceRecorder:
    """Collects a `Trace` from a `CrowdWorld` sample by sample (one per decision)."""

    def __init__(self, world, budget_s: float | None = None):
        self.w = world
        self.budget_s = budget_s
        self.pos, self.vel = [], []

    def sample(self) -> None:
        w = self.w
        p = np.where(w.active[:, None], w.pos, np.nan)
        self.pos.append(p)
        self.vel.append(np.where(w.active[:, None], w.velocities(), np.nan))

    def trace(self) -> Trace:
        w = self.w
        at = np.where(w.arrival_step >= 0, w.arrival_step * w.dt, np.nan)
        sc = w.scenario
        return Trace(w.dt, np.array(self.pos), np.array(self.vel), at, w.path_length.copy(), w.time, w.r,
                     np.asarray(sc.walls), w.time if self.budget_s is None else float(self.budget_s),
                     sc.door, len(sc.groups))


def social_force_trace(sf, duration: float, every: float) -> Trace:
    """Run ``sf`` for ``duration`` s, sampled every ``every`` s (the kinematic
    world's decision interval), as a `Trace` measured like any other: its
    contacts and overlaps come from this trajectory, at its own radius."""
    rec = sf.run(duration, record_every=every)
    pos = np.array([np.where(a[:, None], p, np.nan) for _, p, _, a in rec])
    vel = np.array([np.where(a[:, None], v, np.nan) for _, _, v, a in rec])
    return Trace(every, pos, vel, sf.arrival_time.copy(), sf.path_length.copy(), sf.t, sf.r,
                 np.asarray(sf.sc.walls), float(duration), sf.sc.door, len(sf.sc.groups))
