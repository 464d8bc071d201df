"""Run and macroscopic metrics of seeds/000: arrival, evacuation time, exit flow,
path length, crashes, corridor success; fundamental diagram against Weidmann,
density maps, speed against distance to the nearest agent.

Everything works on a `Trace`: positions and velocities sampled at a fixed
interval (NaN rows for agents no longer in the scene) plus per-agent arrival
times, path lengths and crash counts. The kinematic world and the social force
model both produce one, so their numbers are computed by the same code.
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


@dataclass
class Trace:
    dt: float  # s between samples
    pos: np.ndarray  # (T, N, 2), NaN where the agent is gone
    vel: np.ndarray  # (T, N, 2)
    arrival_time: np.ndarray  # (N,) s, NaN if never arrived
    path_length: np.ndarray  # (N,) m
    crashes_wall: np.ndarray  # (N,)
    crashes_agent: np.ndarray  # (N,)
    duration: float  # s simulated
    n_groups: int = 1


def exit_flow(arrival_time: np.ndarray, lo: float = 0.1, hi: float = 0.9) -> float:
    """Steady exit flow in persons/s: crossings between the ``lo`` and ``hi``
    quantiles of the arrivals over the time between them (the start-up and the
    last stragglers excluded). 0 when fewer than 3 arrived."""
    t = np.sort(arrival_time[np.isfinite(arrival_time)])
    if len(t) < 3:
        return 0.0
    a, b = int(np.floor(lo * (len(t) - 1))), int(np.ceil(hi * (len(t) - 1)))
    span = t[b] - t[a]
    return float((b - a) / span) if span > 0 else 0.0


def run_metrics(tr: Trace) -> dict:
    n = len(tr.arrival_time)
    arrived = np.isfinite(tr.arrival_time)
    frac = float(arrived.mean())
    pl = tr.path_length[arrived] if arrived.any() else tr.path_length
    return {
        "arrived_fraction": frac,
        "all_arrived": bool(arrived.all()),
        "evacuation_time_s": float(np.nanmax(tr.arrival_time)) if arrived.all() else float(tr.duration),
        "exit_flow_pps": exit_flow(tr.arrival_time),
        "mean_path_length_m": float(pl.mean()) if len(pl) else 0.0,
        "crashes": int(tr.crashes_wall.sum() + tr.crashes_agent.sum()),
        "crashes_wall": int(tr.crashes_wall.sum()),
        "crashes_agent": int(tr.crashes_agent.sum()),
        "n_agents": int(n),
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
    """Collects a `Trace` from a `CrowdWorld` sample by sample."""

    def __init__(self, world):
        self.w = world
        self.pos, self.vel = [], []

    def sample(self) -> None:
        w = self.w
        p = np.where(w.active[:, None], w.pos, np.nan)
        self.pos.append(p)
        self.vel.append(np.where(w.active[:, None], w.velocities(), np.nan))

    def trace(self) -> Trace:
        w = self.w
        at = np.where(w.arrival_step >= 0, w.arrival_step * w.dt, np.nan)
        return Trace(w.dt, np.array(self.pos), np.array(self.vel), at, w.path_length.copy(),
                     w.crashes_wall.copy(), w.crashes_agent.copy(), w.time, len(w.scenario.groups))


def social_force_trace(sf, duration: float, every: float) -> Trace:
    rec = sf.run(duration, record_every=every)
    pos = np.array([np.where(a[:, None], p, np.nan) for _, p, _, a in rec])
    vel = np.array([np.where(a[:, None], v, np.nan) for _, _, v, a in rec])
    z = np.zeros(sf.n, dtype=np.int64)
    return Trace(every, pos, vel, sf.arrival_time.copy(), sf.path_length.copy(), z, z, sf.t,
                 len(sf.sc.groups))
