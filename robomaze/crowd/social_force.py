"""Helbing-Farkas-Vicsek (2000) social force model, vectorised over agents.

m dv/dt = m (v0 e - v) / tau + sum_j f_ij + sum_W f_iW with
f_ij = [A exp((r_ij - d_ij)/B) + k g(r_ij - d_ij)] n_ij + kappa g(r_ij - d_ij) (dv_ji . t_ij) t_ij
and the same shape against walls (Helbing, Farkas, Vicsek, Nature 407, 2000;
constants from that paper, see REFERENCES.md "Pedestrians"). Semi-implicit Euler
at a small step (0.01 s by default); speeds are capped at ``v_max``. Discs may
compress each other here (the body force k is what resists), unlike the
kinematic world, which never lets discs overlap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robomaze.crowd.geometry import V_MAX, Scenario, point_segment


@dataclass(frozen=True)
class HFVParams:
    A: float = 2000.0  # N
    B: float = 0.08  # m
    k: float = 1.2e5  # kg s^-2
    kappa: float = 2.4e5  # kg m^-1 s^-1
    mass: float = 80.0  # kg
    tau: float = 0.5  # s
    v0: float = 1.34  # desired speed, m/s (Weidmann's free speed)
    v_max: float = V_MAX
    dt: float = 0.01  # s
    cutoff: float = 2.0  # m: neighbours beyond this centre distance exert no force
    lookahead: float = 0.0  # m: how far past the goal line the desired direction aims
    noise: float = 0.0  # N: std of the individual fluctuation force (HFV's xi), breaks symmetric jams


class SocialForce:
    """HFV crowd in a robomaze `Scenario`; agents leave when they reach their goal.

    ``pos`` (N, 2), ``vel`` (N, 2), ``active`` (N,), ``arrival_time`` (N,) (NaN
    until arrived), ``path_length`` (N,), ``t`` (s).
    """

    def __init__(self, scenario: Scenario, pos: np.ndarray, *, params: HFVParams | None = None,
                 radius: float | None = None, seed: int = 0):
        self.sc, self.p = scenario, params or HFVParams()
        if not self.p.dt > 0:
            raise ValueError(f"dt must be > 0, got {self.p.dt}")
        self.pos = np.array(pos, dtype=np.float64)
        n = len(self.pos)
        self.n = n
        self.r = scenario.radius if radius is None else float(radius)
        self.vel = np.zeros((n, 2))
        self.active = np.ones(n, dtype=bool)
        self.arrival_time = np.full(n, np.nan)
        self.path_length = np.zeros(n)
        self.t = 0.0
        self.rng = np.random.default_rng(seed)
        grp = scenario.group_of(n)
        goals = [scenario.groups[g].goal for g in grp]
        self._target = np.array([g.target for g in goals], dtype=np.float64)
        self._axis = np.array([g.axis for g in goals])
        self._thr = np.array([g.threshold for g in goals])
        self._sign = np.array([g.sign for g in goals], dtype=np.float64)
        self._walls = np.asarray(scenario.walls, dtype=np.float64)

    def _desired(self, p, idx):
        # aim at the target moved ``lookahead`` metres on along the arrival axis:
        # aiming at the door line itself leaves people beside the door pressed
        # against the wall in a force balance with it
        tg = self._target[idx].copy()
        tg[np.arange(len(idx)), :, self._axis[idx]] += (self._sign[idx] * self.p.lookahead)[:, None]
        a, ab = tg[:, 0], tg[:, 1] - tg[:, 0]
        t = np.clip(((p - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-18), 0.0, 1.0)
        g = a + t[:, None] * ab - p
        d = np.hypot(g[:, 0], g[:, 1])
        # past the target line keep walking along the arrival axis
        e = np.where(d[:, None] > 1e-9, g / np.maximum(d, 1e-9)[:, None], 0.0)
        ax = np.zeros_like(e)
        ax[np.arange(len(idx)), self._axis[idx]] = self._sign[idx]
        return np.where(d[:, None] > 1e-6, e, ax)

    def step(self) -> None:
        P = self.p
        idx = np.flatnonzero(self.active)
        if len(idx) == 0:
            self.t += P.dt
            return
        x, v = self.pos[idx], self.vel[idx]
        f = P.mass * (P.v0 * self._desired(x, idx) - v) / P.tau
        if len(idx) > 1:
            d = x[:, None, :] - x[None, :, :]
            dist = np.hypot(d[..., 0], d[..., 1])
            np.fill_diagonal(dist, np.inf)
            near = dist < P.cutoff
            n_ = d / np.where(np.isfinite(dist), np.maximum(dist, 1e-9), 1.0)[..., None]
            over = np.where(near, 2 * self.r - dist, -np.inf)
            g = np.maximum(over, 0.0)
            mag = np.where(near, P.A * np.exp(np.minimum(over, 50.0) / P.B) + P.k * g, 0.0)
            t_ = np.stack([-n_[..., 1], n_[..., 0]], -1)
            dvt = ((v[None, :, :] - v[:, None, :]) * t_).sum(-1)  # (v_j - v_i) . t_ij
            f += (mag[..., None] * n_ + (P.kappa * g * dvt)[..., None] * t_).sum(1)
        wd, wc = point_segment(x, self._walls)
        nw = (x[:, None, :] - wc) / np.maximum(wd, 1e-9)[..., None]
        over = self.r - wd
        g = np.maximum(over, 0.0)
        mag = P.A * np.exp(np.minimum(over, 50.0) / P.B) + P.k * g
        tw = np.stack([-nw[..., 1], nw[..., 0]], -1)
        vt = (v[:, None, :] * tw).sum(-1)
        f += (mag[..., None] * nw - (P.kappa * g * vt)[..., None] * tw).sum(1)
        if P.noise > 0:
            f += self.rng.normal(0.0, P.noise, f.shape)
        v = v + P.dt * f / P.mass
        s = np.hypot(v[:, 0], v[:, 1])
        v = v * np.minimum(1.0, P.v_max / np.maximum(s, 1e-12))[:, None]
        step = v * P.dt
        x = x + step
        self.pos[idx], self.vel[idx] = x, v
        self.path_length[idx] += np.hypot(step[:, 0], step[:, 1])
        self.t += P.dt
        arr = self._sign[idx] * (x[np.arange(len(idx)), self._axis[idx]] - self._thr[idx]) >= 0.0
        if arr.any():
            gone = idx[arr]
            self.active[gone] = False
            self.arrival_time[gone] = self.t
            self.vel[gone] = 0.0

    def run(self, duration: float, *, record_every: float | None = None):
        """Simulate ``duration`` seconds (stops early once everyone arrived). With
        ``record_every``, returns a list of (t, pos copy, vel copy, active copy)."""
        rec = []
        every = None if record_every is None else max(1, int(round(record_every / self.p.dt)))
        n_steps = int(round(duration / self.p.dt))
        for s in range(n_steps):
            if every is not None and s % every == 0:
                rec.append((self.t, self.pos.copy(), self.vel.copy(), self.active.copy()))
            if not self.active.any():
                break
            self.step()
        if every is not None:
            rec.append((self.t, self.pos.copy(), self.vel.copy(), self.active.copy()))
        return rec
