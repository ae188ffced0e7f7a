"""Tesauro's raw 198-unit encoding of a backgammon position (TD-Gammon 0.0, Tesauro 1995).

For each of the 24 points and each colour, four units from the count n of that colour's checkers::

    [n >= 1, n >= 2, n >= 3, (n - 3)/2 if n > 3 else 0]

(a blot, a made point, a spare, and the rest linearly), then for each colour the bar (n/2) and the
borne-off checkers (n/15), then two units for whose turn it is: 24·4·2 + 2·2 + 2 = 198.

Layout: units 0-95 player 0 (point p at 4(p-1)..4(p-1)+3, points numbered as in
:mod:`rlcourse.backgammon.board`), 96 bar 0, 97 off 0, 98-193 player 1 (same points), 194 bar 1,
195 off 1, 196 = [player 0 to move], 197 = [player 1 to move].
"""

from __future__ import annotations

import numpy as np

N_INPUTS = 198

# _UNITS[n] = the four point units for n checkers (n = 0..15).
_UNITS = np.zeros((16, 4), dtype=np.float32)
for _n in range(16):
    _UNITS[_n] = [_n >= 1, _n >= 2, _n >= 3, (_n - 3) / 2 if _n > 3 else 0.0]


def encode_batch(boards: np.ndarray, player: int) -> np.ndarray:
    """Encode ``(n, 26)`` boards with ``player`` to move -> ``(n, 198)`` float32."""
    b = np.asarray(boards, dtype=np.int64).reshape(-1, 26)
    pts = b[:, 1:25]
    out = np.empty((b.shape[0], N_INPUTS), dtype=np.float32)
    out[:, 0:96] = _UNITS[np.maximum(pts, 0)].reshape(-1, 96)
    out[:, 98:194] = _UNITS[np.maximum(-pts, 0)].reshape(-1, 96)
    out[:, 96] = b[:, 25] / 2.0
    out[:, 194] = -b[:, 0] / 2.0
    on0 = np.where(b > 0, b, 0).sum(axis=1)
    on1 = np.where(b < 0, -b, 0).sum(axis=1)
    out[:, 97] = (15 - on0) / 15.0
    out[:, 195] = (15 - on1) / 15.0
    out[:, 196] = player == 0
    out[:, 197] = player == 1
    return out


def encode(board: np.ndarray, player: int) -> np.ndarray:
    """Encode one board with ``player`` to move -> ``(198,)`` float32."""
    return encode_batch(np.asarray(board)[None], player)[0]
