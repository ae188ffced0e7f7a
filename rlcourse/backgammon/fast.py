"""A compiled (numba) twin of :func:`rlcourse.backgammon.rules.afterstates_relative`.

Same rules, same answer in the same (lexicographic) order, about 50x faster; it is checked against
the readable reference and against GNU Backgammon in the tests. The search plays one die at a time
over a whole level of positions; with doubles a checker may only move from a point no higher than
the previous one (as gnubg does), which removes the permutations of the same play.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _grow(states, srcs, m):
    """Double the buffers when row ``m`` does not fit."""
    if m < states.shape[0]:
        return states, srcs
    bigger = np.empty((2 * states.shape[0], 26), dtype=np.int8)
    bsrc = np.empty(2 * states.shape[0], dtype=np.int64)
    for r in range(states.shape[0]):  # explicit loops: slice assignment compiles slowly
        bsrc[r] = srcs[r]
        for i in range(26):
            bigger[r, i] = states[r, i]
    return bigger, bsrc


@nb.njit(cache=True)
def _children(level, lastsrc, n, d, restrict, out, outsrc):
    """All positions after one more checker plays ``d`` pips from each of ``level[:n]``."""
    m = 0
    for k in range(n):
        s = level[k]
        if s[25] > 0:  # enter from the bar first
            dst = 25 - d
            if s[dst] >= -1:
                out, outsrc = _grow(out, outsrc, m)
                _step_into(s, 25, dst, out[m])
                outsrc[m] = 25
                m += 1
            continue
        hi = 24
        while hi > 0 and s[hi] <= 0:
            hi -= 1
        top = hi
        if restrict and lastsrc[k] < top:
            top = lastsrc[k]
        for src in range(top, 0, -1):
            if s[src] <= 0:
                continue
            dst = src - d
            if dst >= 1:
                if s[dst] < -1:
                    continue
            elif hi <= 6 and (dst == 0 or src == hi):  # bear off: exact, or from the highest point
                dst = 0
            else:
                continue
            out, outsrc = _grow(out, outsrc, m)
            _step_into(s, src, dst, out[m])
            outsrc[m] = src
            m += 1
    return out, outsrc, m


@nb.njit(cache=True)
def _step_into(s, src, dst, out):
    for i in range(26):
        out[i] = s[i]
    out[src] -= 1
    if dst > 0:
        if out[dst] == -1:
            out[dst] = 1
            out[0] -= 1
        else:
            out[dst] += 1


@nb.njit(cache=True)
def _play(s, dice, restrict):
    """Play ``dice`` in order from ``s``; the positions after the last die (empty if it cannot)."""
    level = np.empty((1, 26), dtype=np.int8)
    for i in range(26):
        level[0, i] = s[i]
    lastsrc = np.empty(1, dtype=np.int64)
    lastsrc[0] = 25
    n = 1
    for d in dice:
        out = np.empty((max(16, 8 * n), 26), dtype=np.int8)
        outsrc = np.empty(out.shape[0], dtype=np.int64)
        out, outsrc, m = _children(level, lastsrc, n, d, restrict, out, outsrc)
        if m == 0:
            return level[:0]
        level, lastsrc, n = out, outsrc, m
    return level[:n]


@nb.njit(cache=True)
def _less(keys, a, b):
    """Row a before row b in lexicographic order (compared through their 3 packed keys)."""
    for c in range(3):
        if keys[a, c] != keys[b, c]:
            return keys[a, c] < keys[b, c]
    return False


@nb.njit(cache=True)
def _unique_sorted(states):
    """Rows of ``states`` without duplicates, in lexicographic order (like Python's sorted tuples),
    by binary insertion: few rows, and no sort routine to compile."""
    n = states.shape[0]
    keys = np.zeros((n, 3), dtype=np.int64)  # 5 bits per count, order-preserving
    for r in range(n):
        for i in range(26):
            keys[r, i // 9] = keys[r, i // 9] * 32 + (states[r, i] + 15)
    order = np.empty(n, dtype=np.int64)  # sorted distinct row indices
    m = 0
    for r in range(n):
        lo, hi = 0, m
        while lo < hi:
            mid = (lo + hi) // 2
            if _less(keys, order[mid], r):
                lo = mid + 1
            else:
                hi = mid
        if lo < m and not _less(keys, r, order[lo]):
            continue  # equal to order[lo]: a duplicate
        for j in range(m, lo, -1):
            order[j] = order[j - 1]
        order[lo] = r
        m += 1
    out = np.empty((m, 26), dtype=np.int8)
    for j in range(m):
        out[j] = states[order[j]]
    return out


@nb.njit(cache=True)
def _dice(a, b, n):
    """The dice to play in order: (a, b) for n = 2, else n times a."""
    d = np.empty(n, dtype=np.int64)
    for i in range(n):
        d[i] = a
    if n == 2:
        d[1] = b
    return d


@nb.njit(cache=True)
def afterstates_relative_fast(s, d1, d2):
    """Distinct legal afterstates (rows of int8) of the mover in relative view ``s`` for (d1, d2)."""
    if d1 == d2:
        for n in range(4, 0, -1):
            level = _play(s, _dice(d1, d1, n), True)
            if level.shape[0] > 0:
                return _unique_sorted(level)
    else:
        a = _play(s, _dice(d1, d2, 2), False)
        b = _play(s, _dice(d2, d1, 2), False)
        na, nb_ = a.shape[0], b.shape[0]
        if na + nb_ > 0:
            both = np.empty((na + nb_, 26), dtype=np.int8)
            for r in range(na + nb_):
                for i in range(26):
                    both[r, i] = a[r, i] if r < na else b[r - na, i]
            return _unique_sorted(both)
        hi, lo = max(d1, d2), min(d1, d2)
        one = _play(s, _dice(hi, hi, 1), False)  # only one die playable: the higher if possible
        if one.shape[0] == 0:
            one = _play(s, _dice(lo, lo, 1), False)
        if one.shape[0] > 0:
            return _unique_sorted(one)
    out = np.empty((1, 26), dtype=np.int8)
    for i in range(26):
        out[0, i] = s[i]
    return out


def afterstates_fast(board: np.ndarray, dice: tuple[int, int], player: int) -> np.ndarray:
    """:func:`rlcourse.backgammon.rules.afterstates`, compiled: ``(n, 26)`` int8 absolute boards."""
    board = np.asarray(board, dtype=np.int8)
    d1, d2 = max(dice), min(dice)
    if player == 0:
        return afterstates_relative_fast(board, d1, d2)
    return -afterstates_relative_fast(-board[::-1].copy(), d1, d2)[:, ::-1]


@nb.njit(cache=True)
def encode_into(boards, player, out):
    """:func:`rlcourse.backgammon.encoding.encode_batch`, compiled, writing into ``out`` (n, 198)."""
    for r in range(boards.shape[0]):
        b = boards[r]
        o = out[r]
        for i in range(198):
            o[i] = 0.0
        on0 = 0
        on1 = 0
        for p in range(1, 25):
            n = b[p]
            base = 4 * (p - 1)
            if n < 0:
                base += 98
                n = -n
                on1 += n
            else:
                on0 += n
            if n >= 1:
                o[base] = 1.0
            if n >= 2:
                o[base + 1] = 1.0
            if n >= 3:
                o[base + 2] = 1.0
            if n > 3:
                o[base + 3] = (n - 3) / 2.0
        on0 += b[25]
        on1 -= b[0]
        o[96] = b[25] / 2.0
        o[194] = -b[0] / 2.0
        o[97] = (15 - on0) / 15.0
        o[195] = (15 - on1) / 15.0
        o[196] = 1.0 if player == 0 else 0.0
        o[197] = 1.0 if player == 1 else 0.0
    return out


@nb.njit(cache=True)
def td_lambda_step(theta, e, x, h, v, delta, alpha, gamma_lam, n_hidden):
    """In place: g = ∇θV(s) by backprop from (x, h, v); e ← γλ e + g; θ ← θ + α δ e.

    Flat layout of :class:`rlcourse.backgammon.vnet.VNet`: W1 (H×198), b1 (H), w2 (H), b2 (1)."""
    H = n_hidden
    n = H * 198
    gv = v * (1.0 - v)
    step = alpha * delta
    for j in range(H):
        dz = gv * theta[n + H + j] * h[j] * (1.0 - h[j])  # uses w2 before its update
        row = j * 198
        for i in range(198):
            k = row + i
            e[k] = gamma_lam * e[k] + dz * x[i]
            theta[k] += step * e[k]
        k = n + j
        e[k] = gamma_lam * e[k] + dz
        theta[k] += step * e[k]
    for j in range(H):
        k = n + H + j
        e[k] = gamma_lam * e[k] + gv * h[j]
        theta[k] += step * e[k]
    k = n + 2 * H
    e[k] = gamma_lam * e[k] + gv
    theta[k] += step * e[k]


@nb.njit(cache=True)
def forward_into(theta, X, n_hidden, h_out, v_out):
    """V-network forward pass for X (n, 198), compiled; skips the zero inputs (most of them).

    h = σ(W1 x + b1), V = σ(w2·h + b2), into ``h_out`` (n, H) and ``v_out`` (n,)."""
    H = n_hidden
    n = H * 198
    for r in range(X.shape[0]):
        x = X[r]
        z = theta[n : n + H].copy()
        for i in range(198):
            xi = x[i]
            if xi != 0.0:
                for j in range(H):
                    z[j] += xi * theta[j * 198 + i]
        out = theta[n + 2 * H]
        for j in range(H):
            hj = 1.0 / (1.0 + np.exp(-z[j]))
            h_out[r, j] = hj
            out += theta[n + H + j] * hj
        v_out[r] = 1.0 / (1.0 + np.exp(-out))
