"""Grid search: A* (numba, 4-connected, unit costs), a pyastar2d wrapper, BFS fields and space-time A*.

Cells are flat indices ``r * W + c`` into a ``(H, W)`` grid. ``blocked`` is a flat
``uint8`` array (1 = not passable). Neighbours are always tried in the order
up, down, left, right, and heap ties are broken towards the deeper node, so a
search is deterministic.

Which A* is faster is measured by scripts/bench_gridnav.py (``--astar``); see
envs/gridnav/README.md. Both return shortest paths (equal lengths, tested);
their tie-breaking differs.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MOVES = np.array([[0, 0], [-1, 0], [1, 0], [0, -1], [0, 1]], np.int64)  # idle, up, down, left, right

_NODE_BITS = 21
_G_BITS = 21
_NODE_MASK = (1 << _NODE_BITS) - 1
_G_MAX = (1 << _G_BITS) - 1


@njit(cache=True)
def _push(heap, n, key):
    i = n
    heap[i] = key
    while i > 0:
        p = (i - 1) >> 1
        if heap[p] <= heap[i]:
            break
        heap[p], heap[i] = heap[i], heap[p]
        i = p
    return n + 1


@njit(cache=True)
def _pop(heap, n):
    top = heap[0]
    n -= 1
    heap[0] = heap[n]
    i = 0
    while True:
        l_ = 2 * i + 1
        if l_ >= n:
            break
        c = l_
        if l_ + 1 < n and heap[l_ + 1] < heap[l_]:
            c = l_ + 1
        if heap[i] <= heap[c]:
            break
        heap[i], heap[c] = heap[c], heap[i]
        i = c
    return top, n


@njit(cache=True)
def astar_flat(blocked, H, W, s, g, out):
    """Shortest 4-connected path from ``s`` to ``g``: writes its cells (s first) to ``out``
    and returns their number, or -1 when ``g`` cannot be reached. ``s`` itself may be blocked."""
    N = H * W
    if s == g:
        out[0] = s
        return 1
    if blocked[g]:
        return -1
    gs = np.full(N, -1, np.int64)
    parent = np.full(N, -1, np.int64)
    closed = np.zeros(N, np.uint8)
    heap = np.empty(4 * N + 4, np.int64)
    gr, gc = g // W, g % W
    gs[s] = 0
    h0 = abs(s // W - gr) + abs(s % W - gc)
    n = _push(heap, 0, (h0 << (_NODE_BITS + _G_BITS)) | (_G_MAX << _NODE_BITS) | s)
    found = False
    while n > 0:
        key, n = _pop(heap, n)
        u = key & _NODE_MASK
        if closed[u]:
            continue
        closed[u] = 1
        if u == g:
            found = True
            break
        ur, uc = u // W, u % W
        gu = gs[u]
        for m in range(1, 5):
            vr = ur + MOVES[m, 0]
            vc = uc + MOVES[m, 1]
            if vr < 0 or vr >= H or vc < 0 or vc >= W:
                continue
            v = vr * W + vc
            if blocked[v] or closed[v]:
                continue
            gv = gu + 1
            if gs[v] == -1 or gv < gs[v]:
                gs[v] = gv
                parent[v] = u
                f = gv + abs(vr - gr) + abs(vc - gc)
                n = _push(heap, n, (f << (_NODE_BITS + _G_BITS)) | ((_G_MAX - gv) << _NODE_BITS) | v)
    if not found:
        return -1
    length = gs[g] + 1
    if length > out.shape[0]:
        return -2
    u = g
    for i in range(length - 1, -1, -1):
        out[i] = u
        u = parent[u]
    return length


def astar(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]] | None:
    """A* on a ``(H, W)`` bool/uint8 grid; the path as ``(row, col)`` cells, start first, or None."""
    grid = np.ascontiguousarray(blocked, dtype=np.uint8)
    H, W = grid.shape
    out = np.empty(H * W, np.int64)
    n = astar_flat(grid.ravel(), H, W, start[0] * W + start[1], goal[0] * W + goal[1], out)
    if n < 0:
        return None
    return [(int(v // W), int(v % W)) for v in out[:n]]


def astar_pyastar2d(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]):
    """The same query through ``pyastar2d`` (C++), for the speed comparison; None when unreachable."""
    import pyastar2d

    weights = np.where(np.asarray(blocked, bool), np.inf, 1.0).astype(np.float32)
    weights[start] = 1.0
    path = pyastar2d.astar_path(weights, tuple(start), tuple(goal), allow_diagonal=False)
    return None if path is None else [(int(r), int(c)) for r, c in path]


@njit(cache=True)
def bfs_flat(blocked, H, W, s, dist):
    """Unit-cost distances from ``s`` to every cell (-1 unreachable) into ``dist``."""
    dist[:] = -1
    q = np.empty(H * W, np.int64)
    q[0] = s
    dist[s] = 0
    head, tail = 0, 1
    while head < tail:
        u = q[head]
        head += 1
        ur, uc = u // W, u % W
        for m in range(1, 5):
            vr = ur + MOVES[m, 0]
            vc = uc + MOVES[m, 1]
            if vr < 0 or vr >= H or vc < 0 or vc >= W:
                continue
            v = vr * W + vc
            if blocked[v] or dist[v] >= 0:
                continue
            dist[v] = dist[u] + 1
            q[tail] = v
            tail += 1


def bfs_distances(blocked: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    grid = np.ascontiguousarray(blocked, dtype=np.uint8)
    H, W = grid.shape
    d = np.empty(H * W, np.int64)
    bfs_flat(grid.ravel(), H, W, source[0] * W + source[1], d)
    return d.reshape(H, W)


# -- space-time A* ----------------------------------------------------------------------------
@njit(cache=True)
def st_astar_flat(blocked, H, W, s, g, vres, eres, T, hdist, out, goal_leaves):
    """Space-time A* (unit steps, wait allowed) from ``s`` at t = 0 to ``g``, avoiding
    reserved vertices ``vres[t, cell]`` (> 0) and edges ``eres[t, cell, m]`` (the move m
    out of ``cell`` between t and t + 1 is forbidden, for swaps). ``hdist`` is the true
    distance field to ``g`` (BFS), the heuristic. With ``goal_leaves`` the robot vanishes on
    arrival (robomaze's multi-robot rule), so arriving needs no later reservations to be free;
    otherwise the goal must stay free from arrival to T. Returns the number of steps written
    to ``out`` (cells at t = 0..len-1) or -1 when nothing reaches ``g`` within ``T`` steps."""
    N = H * W
    if hdist[s] < 0:
        return -1
    S = (T + 1) * N
    gs = np.full(S, -1, np.int64)
    parent = np.full(S, -1, np.int64)
    closed = np.zeros(S, np.uint8)
    heap = np.empty(5 * S + 5, np.int64)
    if vres[0, s] > 0:
        return -1
    gs[s] = 0
    n = _push(heap, 0, (hdist[s] << 42) | s)
    while n > 0:
        key, n = _pop(heap, n)
        st = key & ((1 << 42) - 1)
        if closed[st]:
            continue
        closed[st] = 1
        t = st // N
        u = st % N
        if u == g:
            ok = True
            if not goal_leaves:
                for tt in range(t + 1, T + 1):
                    if vres[tt, u] > 0:
                        ok = False
                        break
            if ok:
                length = t + 1
                if length > out.shape[0]:
                    return -2
                x = st
                for i in range(length - 1, -1, -1):
                    out[i] = x % N
                    x = parent[x]
                return length
        if t >= T:
            continue
        ur, uc = u // W, u % W
        for m in range(5):
            vr = ur + MOVES[m, 0]
            vc = uc + MOVES[m, 1]
            if vr < 0 or vr >= H or vc < 0 or vc >= W:
                continue
            v = vr * W + vc
            if blocked[v] or hdist[v] < 0:
                continue
            if vres[t + 1, v] > 0 or (m > 0 and eres[t, u, m] > 0):
                continue
            nst = (t + 1) * N + v
            if closed[nst]:
                continue
            gv = t + 1
            if gs[nst] == -1 or gv < gs[nst]:
                gs[nst] = gv
                parent[nst] = st
                f = gv + hdist[v]
                n = _push(heap, n, (f << 42) | nst)
    return -1


OPPOSITE = np.array([0, 2, 1, 4, 3], np.int64)  # the move that undoes each move


def move_index(a: int, b: int, W: int) -> int:
    """The action (0..4) taking flat cell ``a`` to ``b``."""
    d = b - a
    return {0: 0, -W: 1, W: 2, -1: 3, 1: 4}[d]


@njit(cache=True)
def astar_many(blocked, H, W, starts, goals):
    """A* for many (start, goal) pairs on one map, reusing the search arrays (a generation
    stamp instead of clearing). Returns (cells, offsets): path k is
    ``cells[offsets[k]:offsets[k + 1]]``, empty when unreachable."""
    N = H * W
    M = starts.shape[0]
    gs = np.zeros(N, np.int64)
    parent = np.zeros(N, np.int64)
    stamp = np.zeros(N, np.int64)  # == gen: gs/parent valid; == -gen: closed
    heap = np.empty(4 * N + 4, np.int64)
    cap = max(16, M * (H + W))
    cells = np.empty(cap, np.int64)
    offsets = np.zeros(M + 1, np.int64)
    used = 0
    for k in range(M):
        s = starts[k]
        g = goals[k]
        gen = k + 1
        length = -1
        if s == g:
            length = 1
            parent[g] = -1
        elif not blocked[g]:
            gr, gc = g // W, g % W
            gs[s] = 0
            parent[s] = -1
            stamp[s] = gen
            h0 = abs(s // W - gr) + abs(s % W - gc)
            n = _push(heap, 0, (h0 << (_NODE_BITS + _G_BITS)) | (_G_MAX << _NODE_BITS) | s)
            while n > 0:
                key, n = _pop(heap, n)
                u = key & _NODE_MASK
                if stamp[u] == -gen:
                    continue
                stamp[u] = -gen
                if u == g:
                    length = gs[g] + 1
                    break
                ur, uc = u // W, u % W
                gu = gs[u]
                for m in range(1, 5):
                    vr = ur + MOVES[m, 0]
                    vc = uc + MOVES[m, 1]
                    if vr < 0 or vr >= H or vc < 0 or vc >= W:
                        continue
                    v = vr * W + vc
                    if blocked[v] or stamp[v] == -gen:
                        continue
                    gv = gu + 1
                    if stamp[v] != gen or gv < gs[v]:
                        stamp[v] = gen
                        gs[v] = gv
                        parent[v] = u
                        f = gv + abs(vr - gr) + abs(vc - gc)
                        n = _push(heap, n, (f << (_NODE_BITS + _G_BITS)) | ((_G_MAX - gv) << _NODE_BITS) | v)
        if length > 0:
            if used + length > cap:
                cap = max(2 * cap, used + length)
                bigger = np.empty(cap, np.int64)
                bigger[:used] = cells[:used]
                cells = bigger
            u = g
            for i in range(length - 1, -1, -1):
                cells[used + i] = u
                u = parent[u]
            used += length
        offsets[k + 1] = used
    return cells[:used].copy(), offsets
