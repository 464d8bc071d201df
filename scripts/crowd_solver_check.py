"""What the mutual contact solver's KKT stopping test (issue 15, fourth pass)
changes, measured step by step against the solver before it and against the
exact projection.

Runs a 90-agent room (the bench's starts: seed 0) under the default physics
for ``--steps`` decisions, greedy or random actions. At every decision, from
the same state, the contact step is solved twice on copies:

* ``old``: Hildreth stopped only when no move changes by 0.1 um in a sweep
  (``kkt_tol=0``), at most 200 sweeps, as before this pass;
* ``new``: the same, also stopped once the KKT residual is below the solver
  gap (``kernels.KKT_TOL``, the default).

Printed: sweeps used (mean, median, share at the cap), solve time (mean ms),
the largest per-disc difference of the resulting positions (new vs old), the
share of agents whose crash flag differs, and, every ``--every`` decisions,
the distance of both solvers' moves (before the speed cap and repair, which
are the same code for both) from the exact projection, solved by SciPy's
NNLS in Lawson and Hanson's least-distance form. The world steps with the
new solver, so both solvers see the states the default physics produces.

    python scripts/crowd_solver_check.py [--steps 300] [--policy greedy|random] [--every 10]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import nnls

from robomaze.crowd import greedy_from_obs
from robomaze.crowd import kernels as K
from robomaze.envs.pedestrians_v0 import parallel_env


def solve(w, idx, ux, uy, kkt_tol):
    """One mutual contact step on copies: (new positions, crash flags, sweeps, seconds)."""
    dmax = w.v_max * w.dt
    nbr, nbr_n = K._neighbour_lists(w.pos, idx, 2 * w.r + 2 * dmax + 1e-3)
    p = w.pos.copy()
    cw, ca = np.zeros(w.n, bool), np.zeros(w.n, bool)
    t0 = time.perf_counter()
    _, most = K.mutual_moves(idx, ux, uy, p, nbr, nbr_n, w._walls, w.r, dmax, K.SWEEPS, cw, ca, w._goal_dist,
                             w._warm.copy(), w._warm_w.copy(), 1, 1.0, kkt_tol)
    return p, cw | ca, most, time.perf_counter() - t0


def qp_moves(w, idx, ux, uy):
    """The contact rows, and each solver's moves before the cap and repair, and
    the exact projection's: (old D, new D, exact D), each (N, 2)."""
    dmax = w.v_max * w.dt
    nbr, nbr_n = K._neighbour_lists(w.pos, idx, 2 * w.r + 2 * dmax + 1e-3)
    cap = len(w._walls) * len(idx) + 1 + int(nbr_n.sum())
    ci, cj, wid = np.empty(cap, np.int64), np.empty(cap, np.int64), np.zeros(cap, np.int64)
    cnx, cny, cb, ch, ck = (np.empty(cap) for _ in range(5))
    nc = K._contact_rows(idx, w.pos, nbr, nbr_n, w._walls, w.r, 2 * w.r + 2 * dmax + 1e-4, w.r + dmax + 1e-4,
                         w._goal_dist, ci, cj, cnx, cny, cb, ch, ck, wid)
    ci, cj, wid, cnx, cny, cb, ck = ci[:nc], cj[:nc], wid[:nc], cnx[:nc], cny[:nc], cb[:nc], ck[:nc]
    lam0 = np.array([w._warm[ci[c], cj[c]] if cj[c] >= 0 else w._warm_w[ci[c], wid[c]] for c in range(nc)])
    out = []
    for tol in (0.0, K.KKT_TOL):
        lam = lam0.copy()
        Dx, Dy = np.zeros(w.n), np.zeros(w.n)
        Dx[idx], Dy[idx] = ux[idx], uy[idx]
        np.add.at(Dx, ci, lam * cnx)
        np.add.at(Dy, ci, lam * cny)
        pair = cj >= 0
        np.subtract.at(Dx, cj[pair], (lam * cnx)[pair])
        np.subtract.at(Dy, cj[pair], (lam * cny)[pair])
        K._hildreth(idx, nc, ci, cj, cnx, cny, cb, ck, lam, Dx, Dy, np.zeros(w.n), np.zeros(w.n), K.SWEEPS, 1.0,
                    tol)
        out.append(np.stack([Dx, Dy], 1))
    # exact: min |x|^2 s.t. G x >= h with x = D - u (least distance), by NNLS
    col = {int(i): q for q, i in enumerate(idx)}
    G = np.zeros((nc, 2 * len(idx)))
    hb = cb.copy()
    for c in range(nc):
        a = col[int(ci[c])]
        G[c, 2 * a], G[c, 2 * a + 1] = cnx[c], cny[c]
        hb[c] -= cnx[c] * ux[ci[c]] + cny[c] * uy[ci[c]]
        if cj[c] >= 0:
            b = col[int(cj[c])]
            G[c, 2 * b], G[c, 2 * b + 1] = -cnx[c], -cny[c]
            hb[c] += cnx[c] * ux[cj[c]] + cny[c] * uy[cj[c]]
    E = np.vstack([G.T, hb[None]])
    f = np.zeros(2 * len(idx) + 1)
    f[-1] = 1.0
    wv, _ = nnls(E, f, maxiter=50 * max(nc, 1))
    r = E @ wv - f
    x = -r[:-1] / r[-1] if nc else np.zeros(2 * len(idx))
    ex = np.zeros((w.n, 2))
    ex[idx, 0], ex[idx, 1] = ux[idx] + x[0::2], uy[idx] + x[1::2]
    return out[0], out[1], ex


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--policy", choices=("greedy", "random"), default="greedy")
    ap.add_argument("--every", type=int, default=10, help="decisions between exact-projection checks")
    ap.add_argument("--kkt-tol", type=float, default=K.KKT_TOL, help="the new solver's KKT tolerance, m")
    args = ap.parse_args()
    K.KKT_TOL = args.kkt_tol
    env = parallel_env("room", 90)
    env.reset(seed=0)
    pos0 = env.world.pos.copy()
    env.reset(seed=0, options={"positions": pos0})
    obs, w = env._last_obs, env.world
    rng = np.random.default_rng(0)
    K.warm_up()
    rows, exact_rows = [], []
    for s in range(args.steps):
        if not w.active.any():
            break
        a = greedy_from_obs(obs) if args.policy == "greedy" else rng.integers(0, 5, w.n)
        idx, ux, uy = w.wanted_moves(a)
        p_old, f_old, n_old, t_old = solve(w, idx, ux, uy, 0.0)
        p_new, f_new, n_new, t_new = solve(w, idx, ux, uy, K.KKT_TOL)
        rows.append((n_old, n_new, t_old if s else np.nan, t_new if s else np.nan,  # step 0 compiles
                     np.abs(p_new - p_old)[idx].max(), (f_old != f_new)[idx].mean()))
        if s % args.every == 0:
            d_old, d_new, ex = qp_moves(w, idx, ux, uy)
            e = lambda d: float(np.hypot(*(d - ex)[idx].T).max())  # noqa: E731
            # the exact moves under the model's speed cap (no disc moves more than v_max dt)
            sp = np.hypot(ex[:, 0], ex[:, 1])
            exc = ex * np.minimum(1.0, w.v_max * w.dt / np.maximum(sp, 1e-300))[:, None]
            exact_rows.append((e(d_old), e(d_new), float(np.hypot(*(p_old - w.pos - exc)[idx].T).max()),
                               float(np.hypot(*(p_new - w.pos - exc)[idx].T).max())))
        obs, *_ = env.step_array(a)
        if not np.allclose(w.pos[idx], p_new[idx]):
            raise RuntimeError(f"step {s}: the world's step and the new solver's copy disagree")
    R = np.array(rows)
    X = np.array(exact_rows)
    print(f"KKT tolerance {K.KKT_TOL:g} m; first decision's solve times left out (compile)")
    print(f"90-agent room, {args.policy} actions, seed-0 starts, {len(R)} decisions (world stepped with the new solver)")
    print(f"{'':28s} {'old (move test only)':>22s} {'new (+ KKT test)':>18s}")
    print(f"{'sweeps, mean / median':28s} {R[:, 0].mean():11.1f} / {np.median(R[:, 0]):<8.0f} "
          f"{R[:, 1].mean():9.1f} / {np.median(R[:, 1]):<6.0f}")
    print(f"{'share of steps at the cap':28s} {(R[:, 0] >= K.SWEEPS).mean():22.2f} {(R[:, 1] >= K.SWEEPS).mean():18.2f}")
    print(f"{'solve ms, mean':28s} {np.nanmean(R[:, 2]) * 1e3:22.3f} {np.nanmean(R[:, 3]) * 1e3:18.3f}")
    print(f"{'moves vs exact, max m':28s} {X[:, 0].max():22.1e} {X[:, 1].max():18.1e}  ({len(X)} checks)")
    print(f"{'moves vs exact, median m':28s} {np.median(X[:, 0]):22.1e} {np.median(X[:, 1]):18.1e}")
    print(f"{'final vs exact, max m':28s} {X[:, 2].max():22.1e} {X[:, 3].max():18.1e}  (after cap and repair)")
    print(f"{'final vs exact, median m':28s} {np.median(X[:, 2]):22.1e} {np.median(X[:, 3]):18.1e}")
    print(f"new vs old positions: max {R[:, 4].max():.1e} m, median {np.median(R[:, 4]):.1e} m; "
          f"crash flags differ for {100 * R[:, 5].mean():.2f} % of agent-steps")


if __name__ == "__main__":
    main()
