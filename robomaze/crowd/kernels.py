"""numba kernels of the kinematic crowd: one decision step and the deictic observation.

90 agents step every decision and the learners call the world hundreds of
thousands of times, so the per-agent loops (collision resolution, k-nearest
neighbours, nearest walls) are compiled; a NumPy version spent most of its
time in small-array overhead. ``cache=True`` keeps the compiled code under
``__pycache__``, so only the first process on a machine pays the compile
(`warm_up` compiles or loads everything; scripts/bench_crowd.py times both).

Mutual contact (``contact="mutual"``, the default since issue 15's third pass;
`mutual_moves`): every disc's move is resolved together, with equal and
opposite contact impulses.

Helbing, Farkas and Vicsek (Nature 407, 2000) give the physical contact of two
pedestrians as a body force k g(r_ij - d_ij) n_ij plus sliding friction
kappa g(r_ij - d_ij) dv_t t_ij, with k = 1.2e5 kg/s^2 and kappa = 2.4e5 kg/(m s)
(REFERENCES.md, "Pedestrians"), both applied to i and, with the opposite sign,
to j. Two consequences drive this model:

* At walking drives the bodies barely compress: a walker pushes with at most
  m v / tau = 80 x 1.8 / 0.5 = 288 N, which k resists at g = 2.4 mm, and the
  friction is proportional to that compression. The rigid limit k -> infinity
  (no overlap, and friction -> 0 with it) is therefore the HFV contact at these
  forces, not a simplification of it. (Sticco, Frank, Dorso 2020, arXiv:2003.02890:
  a stiffer body force *reduces* the blocking clusters at an exit, because the
  friction goes with the overlap.)
* The force is mutual. A disc that stands still is still a body of 80 kg that
  a push displaces; it is not an anchor. The sequential model before this pass
  moved one disc at a time against the others *as obstacles*, so a standing
  disc beside the door could pin the walker in front of it for good, and
  stopping (giving way) freed nobody.

The model: each decision every walker wants the displacement u_i (its speed
and heading times dt); with HFV's drive m (v0 e - v) / tau the same for every
body, the overdamped rigid limit moves the crowd by the displacements D that
are nearest to the wanted ones, sum_i |D_i - u_i|^2 smallest, among those that
keep every disc clear of every other disc and of every wall. The constraints
are the contacts' tangent half-planes at the start of the step,
n_ij . (D_i - D_j) >= 2r - d_ij and n_iw . D_i >= r - d_iw; a straight move
that ends inside such a half-plane never crosses the disc or wall behind it,
so no overlap arises during the step either (convexity), and the half-planes
are conservative (a walker sliding round a disc keeps a small gap rather than
cutting into it). Solved by Hildreth's dual coordinate ascent: each contact
carries an impulse lambda >= 0 applied +n to one body and -n to the other, so
every contact conserves momentum (equal and opposite, tested). Walls are fixed.
Frictionless, the same rule for every agent and every policy; nothing in it
plans, yields or steers: two walkers that press into each other stop, a
walker that presses a standing one moves it at half its normal speed, a
crowd pressing from behind moves the ones in front.

No disc moves more than ``dmax`` (v_max dt) in a step, pushed or not, which
bounds who can meet whom: pairs farther apart than 2r + 2 dmax and walls
farther than r + dmax cannot be reached and carry no constraint.

How exactly it is solved (issue 15, fourth pass; tests/test_crowd_solver.py,
scripts/crowd_solver_check.py, which compares with the exact projection
from SciPy's NNLS in Lawson and Hanson's least-distance form):

* Coordinate ascent stalls on a jammed contact network: on the benchmark's
  greedy 90-agent room (300 decisions from the seed-0 starts) the move test
  alone ran 95 % of steps to the 200-sweep cap, and its moves stayed
  0.06-0.4 mm from the exact projection in a standing jam (up to 2 cm while
  it forms) whether it ran 20, 200 or 2000 sweeps. The solver now also stops
  once the KKT residual is below ``KKT_TOL`` (half the solver gap: every
  contact holds to within it and every pressing one is shut to within it):
  on the same run 29 sweeps a step on average instead of 190, the moves never
  more than 0.2 mm farther from the exact projection than the old solver's.
* Tried and not kept: Dostal's MPRGP (conjugate gradients on the pressing
  contacts) converges to 1e-9 m where coordinate ascent stalls, but took
  100-600 iterations of twice a sweep's cost on the jam; an active-set
  polish from the solver's pressing set failed on the jam's redundant
  contacts; sweeping only a working set between full sweeps slowed the
  convergence more than it saved.
* A defect found and left (issue 15): what the sweeps leave violated is
  repaired by shrinking both moves of the contact, after six rounds to zero.
  In a jam that cascades back through the crowd: on the greedy room's run
  above, from about decision 25 on, walkers the exact projection leaves
  free (their whole wanted move, 0.24 m) are stopped (at decision 45 the
  median disc moved 1e-15 m where the exact projection moves it 0.13 m),
  with the old and the new stopping test alike. Projecting the
  leftover violations away first (up to 400 passes) removed it on the
  states checked, at 1.5-3.6 ms a step; greedy then still got 4 and 3 of 90
  out in 700 decisions (seeds 0 and 1), as before.

Sequential contact (``contact="sequential"``, the model before it; `step_kernel`,
`_move`): agents move one after another,
nearest to their goal first. Each sweeps its disc along its displacement
against the walls and every other disc *where it stands now* (already moved
this step or not yet), stops at the first contact (a gap of ``_GAP`` kept) and
carries on with the tangential part of the rest of its move, i.e. it slides
along the wall or round the other disc, for up to ``max_contacts`` contacts.
A rest that projecting on one contact after another has turned against the
walker's intended move is dropped: a frictionless disc driven one way never
slides back against the drive (before issue 15's second pass 6 % of a greedy
crowd's moves at the door went backwards that way, an artefact of the
contact-by-contact projection; in a wedge of two contacts the exact
projection is zero).
Each move is checked against an overlap-free configuration, so no two discs
ever overlap and no disc enters a wall; an exact final check keeps in place any
move that floating point would let through. Every contact is a crash. Moving
the front of the queue first lets the crowd behind follow into the space it
leaves within the same decision (as a forward-sweep cellular automaton does).

The two helpers below are physics options of the sequential contact, off by default (`robomaze.crowd.world.PHYSICS_DEFAULTS`).

Pushing (``push_depth`` > 0): a mover that meets a disc that has not moved yet and is farther from
its goal pushes it along the contact normal by what it still wants to gain
there; the pushed disc slides in turn and may push the next one, down to
``push_depth`` levels (each disc is pushed at most `_MAX_PUSHES` times and by
at most one move at full speed per step, which also bounds who can meet whom and the
neighbour lists). Frictionless rigid discs pressing on a door 1.33 diameters
wide otherwise form two-disc arches that never break (as grains jam a silo);
pushes break them the way a pressing crowd does.

Keep right (``keep_right``): a walker whose own move meets an oncoming disc (heading more than
90 degrees off) goes round it on its right with the whole rest of its move and
does not push it; once it has so dodged, it may also push a disc walking its
way that is in front of it (already moved or nearer its goal). Without this,
two groups meeting head-on in the corridor have nothing to slide on and lock
into each other for good.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_GAP = 1e-6  # m kept between surfaces at contact (float safety; exact check is >= contact)
_BIG = 1e30
_MAX_PUSHES = 2  # times one disc may be pushed in a step (keeps a jam's push chains linear in N)
_TANGENT = 1e-9  # |cos| below which a move counts as parallel to a contact surface


_MGAP = 1e-4  # m the solver keeps between surfaces: room for its tolerance, so contact stays >= 2r
_HARD = 1e-9  # m: what the final check demands beyond touching
_TOL = 1e-7  # m: converged when no disc's move changes by more than this in a sweep
SWEEPS = 200  # Hildreth sweeps a step may use (solver 0; it stops once converged; see the module docstring)
# m: also converged once no contact is violated, nor pressing and open, by more than this (0: off)
KKT_TOL = 0.5 * _MGAP
_SUBSTEPS = 1  # parts of a decision's move, each resolved where the discs stand after the last
_OMEGA = 1.0  # over-relaxation of each projection (Hildreth converges for 0 < omega < 2)


@njit(cache=True)
def _contact_rows(idx, pos, nbr, nbr_n, walls, r, reach, wreach, key, ci, cj, cnx, cny, cb, ch, ck, wid):
    """The candidate contacts of the movers ``idx`` where they stand (disc pairs
    closer than ``reach``, walls closer than ``wreach``) as the rows of
    `mutual_moves`'s half-planes: bodies (ci, cj; cj = -1 for wall wid), unit
    normal (cnx, cny), bound cb (with the solver gap), hard bound ch (the
    final check), sort key ck. Returns their number."""
    m = idx.shape[0]
    nw = walls.shape[0]
    nc = 0
    for q in range(m):
        i = idx[q]
        px, py = pos[i, 0], pos[i, 1]
        for t in range(nbr_n[i]):
            j = nbr[i, t]
            if j <= i:
                continue
            dx, dy = px - pos[j, 0], py - pos[j, 1]
            d = np.sqrt(dx * dx + dy * dy)
            if d >= reach or d <= 0.0:
                continue
            ci[nc], cj[nc] = i, j
            cnx[nc], cny[nc] = dx / d, dy / d
            cb[nc] = min(2.0 * r + _MGAP - d, 0.0)
            ch[nc] = min(2.0 * r + _HARD - d, 0.0)
            ck[nc] = min(key[i], key[j])
            nc += 1
        for w in range(nw):
            ax, ay = walls[w, 0, 0], walls[w, 0, 1]
            ex, ey = walls[w, 1, 0] - ax, walls[w, 1, 1] - ay
            den = max(ex * ex + ey * ey, 1e-18)
            f = min(max(((px - ax) * ex + (py - ay) * ey) / den, 0.0), 1.0)
            dx, dy = px - (ax + f * ex), py - (ay + f * ey)
            d = np.sqrt(dx * dx + dy * dy)
            if d >= wreach or d <= 0.0:
                continue
            ci[nc], cj[nc], wid[nc] = i, -1, w
            cnx[nc], cny[nc] = dx / d, dy / d
            cb[nc] = min(r + _MGAP - d, 0.0)
            ch[nc] = min(r + _HARD - d, 0.0)
            ck[nc] = key[i]
            nc += 1
    return nc


@njit(cache=True, inline="always")
def _kkt_residual(nc, ci, cj, cnx, cny, cb, lam, Dx, Dy):
    """How far the moves (Dx, Dy) and impulses ``lam`` are from the projection's
    optimality conditions, in metres: the largest violation of a contact's
    half-plane, or opening of a pressing (lam > 0) contact."""
    res = 0.0
    for c in range(nc):
        i, j = ci[c], cj[c]
        av = cnx[c] * Dx[i] + cny[c] * Dy[i]
        if j >= 0:
            av -= cnx[c] * Dx[j] + cny[c] * Dy[j]
        sl = av - cb[c]
        if -sl > res:
            res = -sl
        if lam[c] > 0.0 and sl > res:
            res = sl
    return res


@njit(cache=True)
def _hildreth(idx, nc, ci, cj, cnx, cny, cb, ck, lam, Dx, Dy, Px, Py, sweeps, omega, kkt_tol):
    """Hildreth's dual coordinate ascent from ``lam`` (with D = u + A^T lam in
    (Dx, Dy) on entry), at most ``sweeps`` sweeps; returns the sweeps used.

    Converged when either (a) no disc's move changed by more than ``_TOL`` in
    a sweep (the only test before issue 15's fourth pass), or (b) the KKT
    residual (`_kkt_residual`) is below ``kkt_tol``; (b) is tested before the
    first sweep and after every sweep whose own contacts all met it when
    visited. In a jam, (a) is almost never met: coordinate ascent stalls on
    a jammed contact network (on the benchmark's greedy 90-agent room 95 % of
    steps ran all 200 sweeps), its moves 0.06-0.4 mm from the exact
    projection (SciPy's NNLS on the least-distance form) whether it runs 20,
    200 or 2000 sweeps. The default ``kkt_tol`` is the solver gap ``_MGAP``:
    every contact then holds to within the room kept for the solver (so the
    hard no-overlap test holds without the repair) and every pressing one is
    shut to within it. What that changes against (a) alone is measured in
    tests/test_crowd.py and scripts/crowd_solver_check.py."""
    m = idx.shape[0]
    # Hildreth: project on one half-plane after another, keeping each
    # impulse >= 0. The projection is unique, so the order only sets how
    # fast it converges: contacts sorted by ``key`` (the goal distance: a
    # jam's blocking runs from the door back through the crowd), swept
    # forwards and backwards in turn
    order = np.argsort(ck[:nc], kind="mergesort")
    used = 0
    if kkt_tol > 0.0 and _kkt_residual(nc, ci, cj, cnx, cny, cb, lam, Dx, Dy) < kkt_tol:
        return 0
    for q in range(m):
        i = idx[q]
        Px[i], Py[i] = Dx[i], Dy[i]
    for s in range(sweeps):
        worst = 0.0
        seen = 0.0  # largest residual of a contact when its turn came in this sweep
        used = s + 1
        for t in range(nc):
            c = order[t] if s % 2 == 0 else order[nc - 1 - t]
            i, j = ci[c], cj[c]
            if j >= 0:
                av = cnx[c] * (Dx[i] - Dx[j]) + cny[c] * (Dy[i] - Dy[j])
                dl = omega * (cb[c] - av) * 0.5
            else:
                av = cnx[c] * Dx[i] + cny[c] * Dy[i]
                dl = omega * (cb[c] - av)
            sl = av - cb[c]
            if -sl > seen:
                seen = -sl
            if lam[c] > 0.0 and sl > seen:
                seen = sl
            if dl < -lam[c]:
                dl = -lam[c]
            if dl != 0.0:
                lam[c] += dl
                Dx[i] += dl * cnx[c]
                Dy[i] += dl * cny[c]
                if j >= 0:
                    Dx[j] -= dl * cnx[c]
                    Dy[j] -= dl * cny[c]
        # (a): the moves are unique; in a jam the impulses are not, and may
        # drift long after the moves have settled
        for q in range(m):
            i = idx[q]
            worst = max(worst, abs(Dx[i] - Px[i]) + abs(Dy[i] - Py[i]))
            Px[i], Py[i] = Dx[i], Dy[i]
        if worst < _TOL:
            break
        if kkt_tol > 0.0 and seen < kkt_tol and _kkt_residual(nc, ci, cj, cnx, cny, cb, lam, Dx, Dy) < kkt_tol:
            break
    return used


@njit(cache=True)
def mutual_moves(idx, ux, uy, pos, nbr, nbr_n, walls, r, dmax, sweeps, crash_w, crash_a, key, warm, warm_w,
                 substeps=_SUBSTEPS, omega=_OMEGA, kkt_tol=KKT_TOL):
    """Move the agents ``idx`` by the constrained displacements nearest to
    (ux, uy) (see the module docstring), in place on ``pos``, in ``substeps``
    equal parts (each re-linearised where the discs then stand, at most
    ``sweeps`` solver sweeps each); ``nbr``/``nbr_n`` list for each agent the
    others within 2r + 2 dmax (or farther). Sets ``crash_w``/``crash_a`` for
    agents with a pressing (lambda > 0) wall or disc contact. ``warm`` (N, N)
    and ``warm_w`` (N, walls) hold each contact's impulse of the last step,
    where the solver starts (a jam's contacts persist from one decision to the
    next, so it converges in a few sweeps instead of hundreds; the solution
    does not depend on where it starts) and where this step's are left.
    Returns (contacts with a positive impulse in the last part, most sweeps
    one part used)."""
    m = idx.shape[0]
    n = pos.shape[0]
    h = dmax / substeps  # the most any disc moves in one part
    reach = 2.0 * r + 2.0 * h + 1e-4
    wreach = r + h + 1e-4
    nw = walls.shape[0]
    cap = nw * m + 1
    for q in range(m):
        cap += nbr_n[idx[q]]
    ci = np.empty(cap, np.int64)
    cj = np.empty(cap, np.int64)
    cnx = np.empty(cap)
    cny = np.empty(cap)
    cb = np.empty(cap)
    ck = np.empty(cap)
    ch = np.empty(cap)
    lam = np.empty(cap)
    wid = np.zeros(cap, np.int64)
    Dx = np.zeros(n)
    Dy = np.zeros(n)
    Px = np.zeros(n)
    Py = np.zeros(n)
    pressing = 0
    most = 0
    for part in range(substeps):
        nc = _contact_rows(idx, pos, nbr, nbr_n, walls, r, reach, wreach, key, ci, cj, cnx, cny, cb, ch, ck, wid)
        for q in range(m):
            i = idx[q]
            Dx[i], Dy[i] = ux[i] / substeps, uy[i] / substeps
        for c in range(nc):
            i, j = ci[c], cj[c]
            lam[c] = warm[i, j] if j >= 0 else warm_w[i, wid[c]]
            if lam[c] != 0.0:
                Dx[i] += lam[c] * cnx[c]
                Dy[i] += lam[c] * cny[c]
                if j >= 0:
                    Dx[j] -= lam[c] * cnx[c]
                    Dy[j] -= lam[c] * cny[c]
        used = _hildreth(idx, nc, ci, cj, cnx, cny, cb, ck, lam, Dx, Dy, Px, Py, sweeps, omega, kkt_tol)
        most = max(most, used)
        # a pushed disc moves at most h per part (what bounds the reach above)
        for q in range(m):
            i = idx[q]
            s2 = Dx[i] * Dx[i] + Dy[i] * Dy[i]
            if s2 > h * h:
                f = h / np.sqrt(s2)
                Dx[i] *= f
                Dy[i] *= f
        # what the finite sweeps and the cap leave unmet: shrink the two moves
        # of a violated contact until it holds (0 always does), a few rounds,
        # then stop them for this part
        for rep in range(m + 8):
            bad = False
            for c in range(nc):
                i, j = ci[c], cj[c]
                if j >= 0:
                    av = cnx[c] * (Dx[i] - Dx[j]) + cny[c] * (Dy[i] - Dy[j])
                else:
                    av = cnx[c] * Dx[i] + cny[c] * Dy[i]
                if av < ch[c]:
                    bad = True
                    f = 0.0 if rep >= 6 or av >= 0.0 else min(max(ch[c] / av * (1.0 - 1e-9), 0.0), 1.0)
                    Dx[i] *= f
                    Dy[i] *= f
                    if j >= 0:
                        Dx[j] *= f
                        Dy[j] *= f
            if not bad:
                break
        for q in range(m):
            i = idx[q]
            pos[i, 0] += Dx[i]
            pos[i, 1] += Dy[i]
        pressing = 0
        for q in range(m):  # contacts out of reach now carry no impulse into the next step
            i = idx[q]
            warm[i, :] = 0.0
            warm[:, i] = 0.0
            warm_w[i, :] = 0.0
        for c in range(nc):
            i, j = ci[c], cj[c]
            if j >= 0:
                warm[i, j] = lam[c]
            else:
                warm_w[i, wid[c]] = lam[c]
            if lam[c] > _TOL:
                pressing += 1
                if cj[c] >= 0:
                    crash_a[ci[c]] = True
                    crash_a[cj[c]] = True
                else:
                    crash_w[ci[c]] = True
    return pressing, most


@njit(cache=True)
def contact_impulses(pos, ux, uy, walls, r, dmax, sweeps, substeps=1):
    """For tests and diagnostics, every disc active and every pair a candidate:
    (fx, fy, new positions), fx/fy the displacement the contacts add to each
    disc's own move (D - u); summed over the discs they cancel when no wall
    presses and neither the cap nor the repair acts (equal and opposite)."""
    n = pos.shape[0]
    idx = np.arange(n)
    nbr = np.empty((n, max(n - 1, 1)), np.int64)
    nbr_n = np.zeros(n, np.int64)
    for i in range(n):
        for j in range(n):
            if j != i:
                nbr[i, nbr_n[i]] = j
                nbr_n[i] += 1
    p = pos.copy()
    cw = np.zeros(n, np.bool_)
    ca = np.zeros(n, np.bool_)
    mutual_moves(idx, ux, uy, p, nbr, nbr_n, walls, r, dmax, sweeps, cw, ca, np.zeros(n), np.zeros((n, n)),
                 np.zeros((n, walls.shape[0])), substeps)
    fx = p[:, 0] - pos[:, 0] - ux
    fy = p[:, 1] - pos[:, 1] - uy
    return fx, fy, p


@njit(cache=True, inline="always")
def _disc_toi(px, py, ux, uy, cx, cy, rr):
    """Earliest t in [0, 1] at which the point p + t u comes within ``rr`` of c,
    or 2.0 if never. Moving away or along the tangent counts as never: after a
    slide the rest of a move is tangent up to rounding, and reading that as a
    new contact would stop the slide."""
    dx, dy = px - cx, py - cy
    b = dx * ux + dy * uy
    if b >= 0.0:
        return 2.0
    a = ux * ux + uy * uy
    d2 = dx * dx + dy * dy
    if b * b <= _TANGENT * _TANGENT * a * d2:
        return 2.0
    cc = d2 - rr * rr
    if cc <= 0.0:
        return 0.0
    disc = b * b - a * cc
    if disc < 0.0:
        return 2.0
    t = (-b - np.sqrt(disc)) / a
    return t if t <= 1.0 else 2.0


@njit(cache=True)
def _wall_toi(px, py, ux, uy, walls, rr):
    """Earliest contact of the point p + t u with a wall inflated by ``rr``:
    (t, normal x, normal y); t = 2.0 if none within the move."""
    best, nx, ny = 2.0, 0.0, 0.0
    for w in range(walls.shape[0]):
        ax, ay = walls[w, 0, 0], walls[w, 0, 1]
        bx, by = walls[w, 1, 0], walls[w, 1, 1]
        ex, ey = bx - ax, by - ay
        ln = np.sqrt(ex * ex + ey * ey)
        if ln > 0.0:
            # the flat side: signed distance to the wall's line
            lx, ly = -ey / ln, ex / ln
            s0 = (px - ax) * lx + (py - ay) * ly
            side = 1.0 if s0 >= 0.0 else -1.0
            approach = -side * (ux * lx + uy * ly)
            if approach > _TANGENT * np.sqrt(ux * ux + uy * uy):
                t = (abs(s0) - rr) / approach
                if t < 0.0:
                    t = 0.0
                if t < best:
                    qx, qy = px + t * ux, py + t * uy
                    f = ((qx - ax) * ex + (qy - ay) * ey) / (ln * ln)
                    if 0.0 <= f <= 1.0:
                        best, nx, ny = t, side * lx, side * ly
        # the two ends
        for k in range(2):
            cx, cy = walls[w, k, 0], walls[w, k, 1]
            t = _disc_toi(px, py, ux, uy, cx, cy, rr)
            if t < best:
                qx, qy = px + t * ux - cx, py + t * uy - cy
                d = np.sqrt(qx * qx + qy * qy)
                if d > 0.0:
                    best, nx, ny = t, qx / d, qy / d
    return best, nx, ny


@njit(cache=True)
def _wall_clear(px, py, walls, r):
    """True when the disc at p keeps at least ``r`` from every wall."""
    for w in range(walls.shape[0]):
        ax, ay = walls[w, 0, 0], walls[w, 0, 1]
        ex, ey = walls[w, 1, 0] - ax, walls[w, 1, 1] - ay
        den = ex * ex + ey * ey
        f = ((px - ax) * ex + (py - ay) * ey) / den if den > 0.0 else 0.0
        f = min(max(f, 0.0), 1.0)
        dx, dy = px - ax - f * ex, py - ay - f * ey
        if dx * dx + dy * dy < r * r:
            return False
    return True


@njit(cache=True)
def _clear_at(i, px, py, pos, cand, n_cand, walls, near_wall, r):
    """Exact no-overlap check of agent i placed at p against the walls (if any
    is near) and the discs ``cand[:n_cand]``."""
    if near_wall[i] and not _wall_clear(px, py, walls, r):
        return False
    lim = 4.0 * r * r
    for q in range(n_cand):
        j = cand[q]
        dx, dy = px - pos[j, 0], py - pos[j, 1]
        if dx * dx + dy * dy < lim:
            return False
    return True


@njit(cache=True)
def _local(i, ux, uy, pos, nbr, nbr_n, budget, ra, out):
    """Neighbours of i that a move by (ux, uy) could touch, into ``out``; count."""
    reach = ra + np.sqrt(ux * ux + uy * uy)
    c = 0
    for q in range(nbr_n[i]):
        j = nbr[i, q]
        lim = reach + budget[j]
        dx, dy = pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1]
        if dx * dx + dy * dy < lim * lim:
            out[c] = j
            c += 1
    return c


@njit(cache=True)
def _move(i0, ux0, uy0, push_depth, pos, heading, speed, nbr, nbr_n, walls, near_wall, r, max_iter, keep_right,
          goal_dist, done, budget, npush, crash_w, crash_a, fi, fit, fwho, fs, loc, loc_n):
    """Move agent ``i0`` by (ux0, uy0) against the walls and the discs where they
    stand, sliding at contacts. A disc in the way that has not moved yet and is
    farther from its goal is pushed along the contact normal by what the mover
    still wants to gain there (itself sliding, and pushing in turn up to
    ``push_depth`` levels; at most ``budget[j]`` metres in all and `_MAX_PUSHES`
    times per disc). With ``keep_right``, the agent's own move (not a push) that
    meets an oncoming disc (heading more than 90 degrees off) goes on round it
    on the walker's right with the whole rest of the move and never pushes it.
    Commits every new position to ``pos`` and flags crashes.

    The push chain is a recursion run on an explicit stack (numba's on-disk
    cache cannot hold recursive functions)."""
    rw, ra = r + _GAP, 2.0 * r + _GAP
    # frames (push_depth + 1 of them, allocated once per step by the caller):
    # fi agent, fit contacts handled so far, fwho disc being pushed while the
    # child frame runs, fs (px, py, ux, uy, rx, ry, nx, ny, ox, oy, intent x,
    # intent y); each frame
    # scans only loc, the discs that can meet its move (within reach of the
    # move now, allowing for what pushes may still shift them: their budget)
    top = 0
    dodged = False  # the own move has gone round an oncoming disc
    fi[0], fit[0], fwho[0] = i0, 0, -1
    fs[0, 0], fs[0, 1], fs[0, 2], fs[0, 3] = pos[i0, 0], pos[i0, 1], ux0, uy0
    fs[0, 10], fs[0, 11] = ux0, uy0
    loc_n[0] = _local(i0, ux0, uy0, pos, nbr, nbr_n, budget, ra, loc[0])
    while top >= 0:
        i = fi[top]
        px, py, ux, uy = fs[top, 0], fs[top, 1], fs[top, 2], fs[top, 3]
        it = fit[top]
        if fwho[top] >= 0:  # back from pushing fwho: did it give way?
            who = fwho[top]
            fwho[top] = -1
            rx, ry, nx, ny = fs[top, 4], fs[top, 5], fs[top, 6], fs[top, 7]
            sx, sy = pos[who, 0] - fs[top, 8], pos[who, 1] - fs[top, 9]
            shift = np.sqrt(sx * sx + sy * sy)
            if shift > 0.0:
                budget[who] -= shift
                crash_a[who] = True
                ux, uy = rx, ry  # try the rest again now that the way is (partly) clear
            else:
                into = rx * nx + ry * ny
                ux, uy = rx - into * nx, ry - into * ny
            it += 1
        own = top == 0
        child = False
        while it < max_iter:
            if ux == 0.0 and uy == 0.0:
                break
            if near_wall[i]:
                t, nx, ny = _wall_toi(px, py, ux, uy, walls, rw)
            else:
                t, nx, ny = 2.0, 0.0, 0.0
            who = -1
            for q in range(loc_n[top]):
                j = loc[top, q]
                tj = _disc_toi(px, py, ux, uy, pos[j, 0], pos[j, 1], ra)
                # equal times (a disc already touching two others meets both at
                # t = 0): the lower index first, so no candidate order matters
                if tj < t or (tj == t and who >= 0 and j < who):
                    t, who = tj, j
            if t > 1.0:
                px += ux
                py += uy
                ux = uy = 0.0
                break
            px += t * ux
            py += t * uy
            rx, ry = (1.0 - t) * ux, (1.0 - t) * uy
            if who >= 0:
                crash_a[i] = True
                dx, dy = px - pos[who, 0], py - pos[who, 1]
                d = np.sqrt(dx * dx + dy * dy)
                nx, ny = dx / d, dy / d
                into = rx * nx + ry * ny
                if own and keep_right and into < 0.0 and speed[who] > 0.0 and np.cos(heading[i] - heading[who]) < 0.0:
                    tx, ty = -ny, nx  # the tangent on the mover's right: t . (uy, -ux) > 0
                    if tx * uy - ty * ux < 0.0:
                        tx, ty = -tx, -ty
                    rest = np.sqrt(rx * rx + ry * ry)
                    ux, uy = rest * tx, rest * ty
                    fs[top, 10], fs[top, 11] = ux, uy  # the dodge is the intent from here on
                    dodged = True
                    it += 1
                    continue
                if into < 0.0 and top < push_depth and budget[who] > 0.0 and npush[who] < _MAX_PUSHES \
                        and ((not done[who] and goal_dist[who] > goal_dist[i])
                             or (own and dodged and np.cos(heading[i] - heading[who]) > 0.0)) \
                        and _clear_at(i, px, py, pos, loc[top], loc_n[top], walls, near_wall, r):
                    pos[i, 0], pos[i, 1] = px, py
                    amt = min(-into, budget[who])
                    npush[who] += 1
                    fs[top, 0], fs[top, 1], fs[top, 4], fs[top, 5] = px, py, rx, ry
                    fs[top, 6], fs[top, 7], fs[top, 8], fs[top, 9] = nx, ny, pos[who, 0], pos[who, 1]
                    fit[top], fwho[top] = it, who
                    top += 1
                    fi[top], fit[top], fwho[top] = who, 0, -1
                    fs[top, 0], fs[top, 1], fs[top, 2], fs[top, 3] = pos[who, 0], pos[who, 1], -amt * nx, -amt * ny
                    fs[top, 10], fs[top, 11] = -amt * nx, -amt * ny
                    loc_n[top] = _local(who, -amt * nx, -amt * ny, pos, nbr, nbr_n, budget, ra, loc[top])
                    child = True
                    break
            else:
                crash_w[i] = True
            into = rx * nx + ry * ny  # what is left, less its part into the obstacle
            if into < 0.0:
                rx -= into * nx
                ry -= into * ny
            # Projecting on one contact after another can turn the rest against
            # the intended move (sliding off a second disc back past the first):
            # a frictionless disc driven one way never moves back against the
            # drive, so a rest with no component along the intent is dropped
            # (in a wedge of two contacts that is the exact projection: zero).
            # Only a walker's own move has a drive; a pushed disc (the
            # push_depth option) is displaced and slides as it did before.
            if own and rx * fs[top, 10] + ry * fs[top, 11] <= 0.0:
                ux = uy = 0.0
                break
            ux, uy = rx, ry
            it += 1
        if child:
            continue
        if _clear_at(i, px, py, pos, loc[top], loc_n[top], walls, near_wall, r):
            pos[i, 0], pos[i, 1] = px, py
        else:  # float rounding let a move through: stay at the last checked place
            crash_w[i] = True
        top -= 1


@njit(cache=True)
def _goal_point(px, py, tg):
    ax, ay = tg[0, 0], tg[0, 1]
    ex, ey = tg[1, 0] - ax, tg[1, 1] - ay
    den = ex * ex + ey * ey
    f = ((px - ax) * ex + (py - ay) * ey) / den if den > 1e-18 else 0.0
    f = min(max(f, 0.0), 1.0)
    return ax + f * ex - px, ay + f * ey - py


@njit(cache=True)
def goal_distances(pos, target, out):
    for i in range(pos.shape[0]):
        gx, gy = _goal_point(pos[i, 0], pos[i, 1], target[i])
        out[i] = np.sqrt(gx * gx + gy * gy)


@njit(cache=True)
def _grid(pos, idx, size):
    """Counting sort of the listed agents into square cells ``size`` wide:
    (x0, y0, gx, gy, head, items, cell) with the agents of cell c in
    items[head[c]:head[c + 1]] and cell[i] the cell of agent i."""
    n, m = pos.shape[0], idx.shape[0]
    x0, y0 = _BIG, _BIG
    x1, y1 = -_BIG, -_BIG
    for q in range(m):
        i = idx[q]
        x0, y0 = min(x0, pos[i, 0]), min(y0, pos[i, 1])
        x1, y1 = max(x1, pos[i, 0]), max(y1, pos[i, 1])
    gx = int((x1 - x0) / size) + 1
    gy = int((y1 - y0) / size) + 1
    cell = np.empty(n, np.int64)
    head = np.zeros(gx * gy + 1, np.int64)
    for q in range(m):
        i = idx[q]
        c = int((pos[i, 0] - x0) / size) * gy + int((pos[i, 1] - y0) / size)
        cell[i] = c
        head[c + 1] += 1
    for c in range(gx * gy):
        head[c + 1] += head[c]
    fill = head[:-1].copy()
    items = np.empty(m, np.int64)
    for q in range(m):
        i = idx[q]
        items[fill[cell[i]]] = i
        fill[cell[i]] += 1
    return gx, gy, head, items, cell


@njit(cache=True)
def _neighbour_lists(pos, idx, reach):
    """For each listed agent, the other listed agents closer than ``reach``
    (cells ``reach`` wide: each pair is tested once, within a cell or against
    the four cells ahead of it)."""
    n, m = pos.shape[0], idx.shape[0]
    gx, gy, head, items, cell = _grid(pos, idx, reach)
    reach2 = reach * reach
    nbr_n = np.zeros(n, np.int64)
    nbr = np.empty((n, max(m - 1, 1)), np.int64)
    for cx in range(gx):
        for cy in range(gy):
            c = cx * gy + cy
            for t in range(head[c], head[c + 1]):
                i = items[t]
                for k in range(5):  # this cell (later items only), then E, NE, N, SE
                    if k == 0:
                        bx, by, t0 = cx, cy, t + 1
                    else:
                        bx, by = cx + (1, 1, 0, 1)[k - 1], cy + (0, 1, 1, -1)[k - 1]
                        if bx >= gx or by < 0 or by >= gy:
                            continue
                        t0 = head[bx * gy + by]
                    for u in range(t0, head[bx * gy + by + 1]):
                        j = items[u]
                        dx, dy = pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1]
                        if dx * dx + dy * dy < reach2:
                            nbr[i, nbr_n[i]] = j
                            nbr_n[i] += 1
                            nbr[j, nbr_n[j]] = i
                            nbr_n[j] += 1
    return nbr, nbr_n


@njit(cache=True)
def wanted_moves(idx, actions, speed, heading, dt, dv, dtheta, v_max, ux, uy):
    """The first part of a step: each active agent ``idx`` speeds up, slows down or turns by
    its action (0 faster, 1 slower, 2 and 3 turn by -/+ dtheta), in place in ``speed`` and
    ``heading``; ``ux``, ``uy`` get the displacement it asks for, before any contact."""
    two_pi = 2.0 * np.pi
    for q in range(idx.shape[0]):
        i = idx[q]
        a = actions[i]
        sp = speed[i]
        if a == 0:
            sp += dv
        elif a == 1:
            sp -= dv
        sp = min(max(sp, 0.0), v_max)
        h = heading[i]
        if a == 3:
            h += dtheta
        elif a == 2:
            h -= dtheta
        h = (h + np.pi) % two_pi - np.pi
        speed[i] = sp
        heading[i] = h
        ux[i] = sp * dt * np.cos(h)
        uy[i] = sp * dt * np.sin(h)


@njit(cache=True)
def step_kernel(pos, heading, speed, vel, active, actions, walls, target, axis, thr, sign, goal_dist,
                path_length, crashes_wall, crashes_agent, arrival_step, steps, par, max_iter, push_depth,
                keep_right, terms, flags, mutual=False, sweeps=200, warm=None, warm_w=None, kkt_tol=KKT_TOL):
    """One decision of every active agent, in place on the world's arrays.

    ``par``: dt, dv, dtheta, v_max, r, then the rewards goal, crash_wall,
    crash_agent, step, progress. Out: ``terms`` (6, N) reward terms in that
    order and their sum, ``flags`` (3, N) crash with a wall, crash with an agent, arrived.
    Speed and heading stay what the action made them (the walker's intent; a
    crash costs reward, not speed); ``vel`` becomes the velocity actually
    achieved. ``mutual``: resolve all moves together with equal and opposite
    contacts (`mutual_moves`, the default physics; ``sweeps`` caps
    its solver), else one after another as below. Returns the number of agents
    that were active, or -1 - i when active agent i's action is not in 0..4
    (then nothing has changed)."""
    dt, dv, dtheta, v_max, r = par[0], par[1], par[2], par[3], par[4]
    n = pos.shape[0]
    idx = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        if active[i]:
            if actions[i] < 0 or actions[i] > 4:
                return -1 - i
            idx[m] = i
            m += 1
    if m == 0:
        return 0
    idx = idx[:m]
    crash_w, crash_a, arrived = flags[0], flags[1], flags[2]
    ux = np.empty(n)
    uy = np.empty(n)
    wanted_moves(idx, actions, speed, heading, dt, dv, dtheta, v_max, ux, uy)
    start = pos.copy()
    if mutual:
        dmax = v_max * dt
        nbr, nbr_n = _neighbour_lists(pos, idx, 2.0 * r + 2.0 * dmax + 1e-3)
        if warm is None or warm_w is None:
            wm, wmw = np.zeros((n, n)), np.zeros((n, walls.shape[0]))
        else:
            wm, wmw = warm, warm_w
        mutual_moves(idx, ux, uy, pos, nbr, nbr_n, walls, r, dmax, sweeps, crash_w, crash_a, goal_dist, wm, wmw,
                     _SUBSTEPS, _OMEGA, kkt_tol)
    else:
        _sequential(idx, ux, uy, pos, heading, speed, walls, goal_dist, dt, v_max, r, max_iter, push_depth,
                    keep_right, crash_w, crash_a)
    return _finish(idx, pos, start, path_length, vel, target, axis, thr, sign, goal_dist, crashes_wall,
                   crashes_agent, arrival_step, active, speed, steps, dt, par, terms, crash_w, crash_a, arrived)


@njit(cache=True)
def _sequential(idx, ux, uy, pos, heading, speed, walls, goal_dist, dt, v_max, r, max_iter, push_depth,
                keep_right, crash_w, crash_a):
    """The sequential contact model of the module docstring (``contact="sequential"``)."""
    n, m = pos.shape[0], idx.shape[0]
    # each disc covers at most its own move plus pushes worth one move at full
    # speed (its budget), so only discs within this reach can touch, and only
    # walls within half of it
    move_max = 0.0
    for q in range(m):
        move_max = max(move_max, speed[idx[q]] * dt)
    # without pushing (the default) nobody is shifted by anyone else's move, so
    # no push budget widens the reach: fewer candidate pairs, the same contacts
    step_max = v_max * dt if push_depth > 0 else 0.0
    span = move_max + step_max
    nbr, nbr_n = _neighbour_lists(pos, idx, 2.0 * r + 2.0 * span + 1e-3)
    near_wall = np.zeros(n, np.bool_)
    for q in range(m):
        i = idx[q]
        near_wall[i] = not _wall_clear(pos[i, 0], pos[i, 1], walls, r + span + 1e-3)
    order = idx[np.argsort(goal_dist[idx], kind="mergesort")]
    done = np.zeros(n, np.bool_)
    budget = np.full(n, step_max)
    npush = np.zeros(n, np.int64)
    L = push_depth + 1
    fi, fit, fwho = np.empty(L, np.int64), np.empty(L, np.int64), np.empty(L, np.int64)
    fs = np.empty((L, 12))
    loc, loc_n = np.empty((L, nbr.shape[1]), np.int64), np.zeros(L, np.int64)
    for q in range(m):
        i = order[q]
        _move(i, ux[i], uy[i], push_depth, pos, heading, speed, nbr, nbr_n, walls, near_wall, r, max_iter,
              keep_right, goal_dist, done, budget, npush, crash_w, crash_a, fi, fit, fwho, fs, loc, loc_n)
        done[i] = True


@njit(cache=True)
def _finish(idx, pos, start, path_length, vel, target, axis, thr, sign, goal_dist, crashes_wall, crashes_agent,
            arrival_step, active, speed, steps, dt, par, terms, crash_w, crash_a, arrived):
    """Achieved velocities, arrivals, reward terms and counters after the moves."""
    m = idx.shape[0]
    for q in range(m):
        i = idx[q]
        dx, dy = pos[i, 0] - start[i, 0], pos[i, 1] - start[i, 1]
        path_length[i] += np.sqrt(dx * dx + dy * dy)
        vel[i, 0], vel[i, 1] = dx / dt, dy / dt
        gx, gy = _goal_point(pos[i, 0], pos[i, 1], target[i])
        gd = np.sqrt(gx * gx + gy * gy)
        arr = sign[i] * (pos[i, axis[i]] - thr[i]) >= 0.0
        arrived[i] = arr
        terms[0, i] = par[5] if arr else 0.0
        terms[1, i] = par[6] if crash_w[i] else 0.0
        terms[2, i] = par[7] if crash_a[i] else 0.0
        terms[3, i] = 0.0 if arr else par[8]
        terms[4, i] = par[9] * (goal_dist[i] - gd)
        terms[5, i] = terms[0, i] + terms[1, i] + terms[2, i] + terms[3, i] + terms[4, i]
        goal_dist[i] = gd
        crashes_wall[i] += crash_w[i]
        crashes_agent[i] += crash_a[i]
        if arr:
            active[i] = False
            arrival_step[i] = steps + 1
            speed[i] = 0.0
            vel[i, 0], vel[i, 1] = 0.0, 0.0
    return m


@njit(cache=True)
def observe_kernel(pos, heading, speed, vel, active, walls, target, r, v_max, sensing, extent, k, lo, hi, out):
    """Deictic rows (see `CrowdWorld.observe`) into ``out`` (N, 10 + 4k) float32,
    each feature clipped to [lo, hi] (pass +-inf for none); rows of inactive
    agents are zeros."""
    out[:] = 0.0
    nw = walls.shape[0]
    bound = sensing + 2.0 * r
    bound2 = bound * bound
    kd = np.empty(k)
    kj = np.empty(k, np.int64)
    idx = np.flatnonzero(active)
    if idx.shape[0] == 0:
        return
    ngx, ngy, head, items, cell = _grid(pos, idx, bound)
    for i in idx:
        px, py = pos[i, 0], pos[i, 1]
        c, s = np.cos(heading[i]), np.sin(heading[i])
        out[i, 0] = speed[i] / v_max
        out[i, 1] = c
        out[i, 2] = s
        gx, gy = _goal_point(px, py, target[i])
        gd = np.sqrt(gx * gx + gy * gy)
        if gd > 1e-12:
            gx, gy = gx / gd, gy / gd
        else:
            gx, gy = 1.0, 0.0
        out[i, 3] = c * gx + s * gy
        out[i, 4] = -s * gx + c * gy
        out[i, 5] = gd / extent
        # the two nearest walls (ties: lower index first)
        d0, d1 = _BIG, _BIG
        x0 = y0 = x1 = y1 = 0.0
        for w in range(nw):
            ax, ay = walls[w, 0, 0], walls[w, 0, 1]
            ex, ey = walls[w, 1, 0] - ax, walls[w, 1, 1] - ay
            den = max(ex * ex + ey * ey, 1e-18)
            f = min(max(((px - ax) * ex + (py - ay) * ey) / den, 0.0), 1.0)
            rx, ry = ax + f * ex - px, ay + f * ey - py
            d = np.sqrt(rx * rx + ry * ry)
            if d < d0:
                d1, x1, y1 = d0, x0, y0
                d0, x0, y0 = d, rx, ry
            elif d < d1:
                d1, x1, y1 = d, rx, ry
        for slot in range(min(2, nw)):
            d, rx, ry = (d0, x0, y0) if slot == 0 else (d1, x1, y1)
            prox = min(max(1.0 - (d - r) / sensing, 0.0), 1.0) / max(d, 1e-12)
            out[i, 6 + 2 * slot] = (c * rx + s * ry) * prox
            out[i, 7 + 2 * slot] = (-s * rx + c * ry) * prox
        # the k nearest neighbours within sensing range (ties: lower index first)
        found = 0
        cx, cy = cell[i] // ngy, cell[i] % ngy
        for bx in range(max(cx - 1, 0), min(cx + 2, ngx)):
            for by in range(max(cy - 1, 0), min(cy + 2, ngy)):
                g = bx * ngy + by
                for t in range(head[g], head[g + 1]):
                    j = items[t]
                    if j == i:
                        continue
                    dx, dy = pos[j, 0] - px, pos[j, 1] - py
                    d = dx * dx + dy * dy  # squared until chosen
                    if d >= bound2:
                        continue
                    if found < k:
                        slot = found
                        found += 1
                    elif d < kd[k - 1] or (d == kd[k - 1] and j < kj[k - 1]):
                        slot = k - 1
                    else:
                        continue
                    # insertion; equal distances keep the lower index first
                    while slot > 0 and (kd[slot - 1] > d or (kd[slot - 1] == d and kj[slot - 1] > j)):
                        kd[slot] = kd[slot - 1]
                        kj[slot] = kj[slot - 1]
                        slot -= 1
                    kd[slot] = d
                    kj[slot] = j
        vix, viy = speed[i] * c, speed[i] * s
        for q in range(found):
            j, d = kj[q], np.sqrt(kd[q])
            rx, ry = pos[j, 0] - px, pos[j, 1] - py
            vx, vy = (vel[j, 0] - vix) / v_max, (vel[j, 1] - viy) / v_max
            prox = min(max(1.0 - (d - 2.0 * r) / sensing, 0.0), 1.0)
            o = 10 + 4 * q
            out[i, o] = (c * rx + s * ry) * prox / d
            out[i, o + 1] = (-s * rx + c * ry) * prox / d
            out[i, o + 2] = (c * vx + s * vy) * prox
            out[i, o + 3] = (-s * vx + c * vy) * prox
        for f in range(out.shape[1]):
            out[i, f] = min(max(out[i, f], lo[f]), hi[f])


@njit(cache=True)
def greedy_kernel(obs, v_max, cruise, tol, out):
    """The walk-to-goal rule on observation rows (see `greedy_from_obs`)."""
    for i in range(obs.shape[0]):
        ang = np.arctan2(obs[i, 4], obs[i, 3])
        speed = obs[i, 0] * v_max
        a = 4
        if speed < cruise - 0.15:
            a = 0
        if speed > cruise + 0.15:
            a = 1
        if ang > tol:
            a = 3
        if ang < -tol:
            a = 2
        out[i] = a


def warm_up() -> float:
    """Compile (or load from the cache) every kernel on a tiny crowd; seconds spent."""
    import time

    t0 = time.perf_counter()
    walls = np.array([[[0.0, 0.0], [4.0, 0.0]], [[4.0, 0.0], [4.0, 4.0]]])
    pos = np.array([[1.0, 1.0], [2.0, 1.0]])
    tg = np.array([[[3.0, 1.0], [3.0, 2.0]]] * 2)
    z, zi = np.zeros(2), np.zeros(2, np.int64)
    on = np.ones(2, np.bool_)
    gd = np.empty(2)
    goal_distances(pos, tg, gd)
    par = np.array([0.2, 0.3, 0.4, 1.8, 0.3, 1.0, -0.2, -0.2, -0.005, 0.1])
    step_kernel(pos, z.copy(), z.copy(), np.zeros((2, 2)), on, zi, walls, tg, zi, np.full(2, 3.5), np.ones(2), gd,
                z.copy(), zi.copy(), zi.copy(), zi.copy(), 0, par, 4, 2, True, np.zeros((6, 2)), np.zeros((3, 2), np.bool_))
    for mutual in (False, True):
        step_kernel(pos, z.copy(), z.copy(), np.zeros((2, 2)), on, zi, walls, tg, zi, np.full(2, 3.5), np.ones(2),
                    gd, z.copy(), zi.copy(), zi.copy(), zi.copy(), 0, par, 4, 0, False, np.zeros((6, 2)),
                    np.zeros((3, 2), np.bool_), mutual)
    inf = np.full(18, np.inf)
    observe_kernel(pos, z, z, np.zeros((2, 2)), on, walls, tg, 0.3, 1.8, 3.0, 5.0, 2, -inf, inf,
                   np.zeros((2, 18), np.float32))
    greedy_kernel(np.zeros((2, 18), np.float32), 1.8, 1.34, 0.2, np.zeros(2, np.int64))
    greedy_kernel(np.zeros((2, 18)), 1.8, 1.34, 0.2, np.zeros(2, np.int64))
    return time.perf_counter() - t0
