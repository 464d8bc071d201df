"""The mutual contact solver's KKT stopping test (issue 15, fourth pass) against
the solver before it (stopped only when the moves stop changing) and against
the exact projection, solved by SciPy's NNLS in Lawson and Hanson's
least-distance form. scripts/crowd_solver_check.py measures the same over a
90-agent episode."""

import numpy as np
from scipy.optimize import nnls

from robomaze.crowd import CrowdWorld, room
from robomaze.crowd import kernels as K

# m: the new solver's moves are never more than this farther from the exact
# projection than the old solver's (the KKT tolerance is 5e-5 m; 1.2e-4 m is
# the worst seen on these states)
TOL = 2e-4


def _state(w, a):
    """The wanted moves and the candidate contact rows of the world's next step."""
    idx, ux, uy = w.wanted_moves(a)
    dmax = w.v_max * w.dt
    nbr, nbr_n = K._neighbour_lists(w.pos, idx, 2 * w.r + 2 * dmax + 1e-3)
    cap = len(w._walls) * len(idx) + 1 + int(nbr_n.sum())
    rows = [np.empty(cap, np.int64), np.empty(cap, np.int64)] + [np.empty(cap) for _ in range(5)] + \
        [np.zeros(cap, np.int64)]
    nc = K._contact_rows(idx, w.pos, nbr, nbr_n, w._walls, w.r, 2 * w.r + 2 * dmax + 1e-4, w.r + dmax + 1e-4,
                         w._goal_dist, *rows)
    return idx, ux, uy, [x[:nc] for x in rows]


def _solve(w, idx, ux, uy, rows, kkt_tol):
    ci, cj, cnx, cny, cb, ch, ck, wid = rows
    lam = np.array([w._warm[i, j] if j >= 0 else w._warm_w[i, k] for i, j, k in zip(ci, cj, wid)])
    D = np.zeros((w.n, 2))
    D[idx, 0], D[idx, 1] = ux[idx], uy[idx]
    np.add.at(D, ci, lam[:, None] * np.stack([cnx, cny], 1))
    pair = cj >= 0
    np.subtract.at(D, cj[pair], (lam[:, None] * np.stack([cnx, cny], 1))[pair])
    Dx, Dy = D[:, 0].copy(), D[:, 1].copy()
    used = K._hildreth(idx, len(ci), ci, cj, cnx, cny, cb, ck, lam, Dx, Dy, np.zeros(w.n), np.zeros(w.n), K.SWEEPS,
                       1.0, kkt_tol)
    return np.stack([Dx, Dy], 1), used


def _exact(w, idx, ux, uy, rows):
    """min sum |D - u|^2 over the contacts' half-planes: with x = D - u it is the
    least-distance problem min |x| s.t. G x >= h, which NNLS solves exactly."""
    ci, cj, cnx, cny, cb = rows[:5]
    col = {int(i): q for q, i in enumerate(idx)}
    G = np.zeros((len(ci), 2 * len(idx)))
    h = cb.copy()
    for c in range(len(ci)):
        a = col[int(ci[c])]
        G[c, 2 * a:2 * a + 2] = cnx[c], cny[c]
        h[c] -= cnx[c] * ux[ci[c]] + cny[c] * uy[ci[c]]
        if cj[c] >= 0:
            b = col[int(cj[c])]
            G[c, 2 * b:2 * b + 2] = -cnx[c], -cny[c]
            h[c] += cnx[c] * ux[cj[c]] + cny[c] * uy[cj[c]]
    E = np.vstack([G.T, h[None]])
    f = np.zeros(len(E))
    f[-1] = 1.0
    wv, _ = nnls(E, f, maxiter=50 * max(len(ci), 1))
    r = E @ wv - f
    x = -r[:-1] / r[-1]
    assert (G @ x - h).min() > -1e-9  # feasible: the reference is exact
    D = np.zeros((w.n, 2))
    D[idx, 0], D[idx, 1] = ux[idx] + x[0::2], uy[idx] + x[1::2]
    return D


def test_kkt_stop_agrees_with_the_old_solver_and_saves_sweeps():
    sweeps = {"old": 0, "new": 0}
    checked = 0
    for n, seed in ((40, 3), (60, 3)):
        w = CrowdWorld(room(), n)
        w.reset(np.random.default_rng(seed))
        for s in range(1, 61):
            a = w.greedy_actions()
            if s % 10 == 0:
                idx, ux, uy, rows = _state(w, a)
                exact = _exact(w, idx, ux, uy, rows)
                d_old, n_old = _solve(w, idx, ux, uy, rows, 0.0)
                d_new, n_new = _solve(w, idx, ux, uy, rows, K.KKT_TOL)
                e_old = np.hypot(*(d_old - exact)[idx].T).max()
                e_new = np.hypot(*(d_new - exact)[idx].T).max()
                assert e_new <= e_old + TOL, (n, seed, s, e_old, e_new)
                sweeps["old"] += n_old
                sweeps["new"] += n_new
                checked += 1
            w.step(a)
    assert checked == 12
    # the crowd jams at the door within these 60 decisions: the old test ran
    # most of these steps to the 200-sweep cap
    assert sweeps["old"] > 0.6 * K.SWEEPS * checked
    assert sweeps["new"] < 0.85 * sweeps["old"]


def test_kkt_stop_is_the_default_and_can_be_switched_off():
    assert 0 < K.KKT_TOL < K._MGAP  # margin left below the solver gap for the hard check
    # a stalled jam state: with the KKT test the solver stops where the old one runs on
    w = CrowdWorld(room(), 60)
    w.reset(np.random.default_rng(3))
    for _ in range(59):
        w.step(w.greedy_actions())
    a = w.greedy_actions()
    idx, ux, uy, rows = _state(w, a)
    _, n_old = _solve(w, idx, ux, uy, rows, 0.0)
    _, n_new = _solve(w, idx, ux, uy, rows, K.KKT_TOL)
    assert n_old == K.SWEEPS and n_new < n_old


def test_wanted_moves_are_the_steps_own_moves_for_an_agent_nothing_touches():
    # A lone walker in the open room: contact changes nothing, so the step moves it by
    # exactly what `wanted_moves` says its action asks for, and the world is left as it was.
    w = CrowdWorld(room(), 1)
    w.reset(np.random.default_rng(0), positions=np.array([[7.5, 7.5]]))
    for a in (0, 3, 4, 2, 1):
        before = (w.pos.copy(), w.speed.copy(), w.heading.copy())
        idx, ux, uy = w.wanted_moves(np.array([a]))
        for now, then in zip((w.pos, w.speed, w.heading), before):
            np.testing.assert_array_equal(now, then)
        w.step(np.array([a]))
        np.testing.assert_allclose(w.pos[0] - before[0][0], [ux[0], uy[0]], atol=1e-12)
        assert list(idx) == [0]
