"""Polygon scan conversion with pygame's own fill rules, sampled on a grid (numba).

gymnasium draws CarRacing with two pygame fills whose pixel sets we reproduce exactly:

* ``GFX`` — ``pygame.gfxdraw.filled_polygon`` (SDL_gfx): for each pixel row y the crossings of the edges
  with y1 ≤ y < y2 (and y1 < y ≤ y2 on the last row) in 16.16 fixed point, x = ⌊65536 (y − y1) / (y2 − y1)⌋
  (x2 − x1) + 65536 x1, sorted; each pair fills pixels [round(x_a + 1), round(x_b − 1)] (in 1/65536 px).
* ``DRAW`` — ``pygame.draw.polygon`` with 4 or more vertices (3 take another path, unused here): crossings
  x1 + ⌊(y − y1)(x2 − x1)/(y2 − y1)⌋ (float32 division), sorted; pairs fill [x_a, x_b]; a horizontal edge strictly
  inside the y range fills its row.

Vertices are integer pixels (pygame truncates floats toward zero). A sample at source pixel (row, col) takes a
polygon's colour when that pixel is in the polygon's pixel set: the canvas is what pygame draws, read at the
samples' pixels, painted in list order.
"""

from __future__ import annotations

import numba
import numpy as np

GFX, DRAW = 0, 1


@numba.njit(cache=True)
def _crossings(xs, ys, n, y, maxy, rule, out):
    """The x crossings of pixel row ``y`` with the polygon's edges under ``rule``, sorted; returns their count."""
    count = 0
    for i in range(n):
        j = i - 1 if i > 0 else n - 1
        y1, y2, x1, x2 = ys[j], ys[i], xs[j], xs[i]
        if y1 > y2:
            y1, y2, x1, x2 = y2, y1, x2, x1
        elif y1 == y2:
            continue
        if rule == GFX:
            if (y1 <= y < y2) or (y == maxy and y1 < y <= y2):
                out[count] = ((65536 * (y - y1)) // (y2 - y1)) * (x2 - x1) + 65536 * x1
                count += 1
        elif (y1 <= y < y2) or (y == maxy and y2 == maxy):
            out[count] = int(np.floor(np.float32((y - y1) * (x2 - x1)) / np.float32(y2 - y1))) + x1
            count += 1
    for a in range(1, count):  # insertion sort: at most a few crossings
        v, b = out[a], a - 1
        while b >= 0 and out[b] > v:
            out[b + 1] = out[b]
            b -= 1
        out[b + 1] = v
    if rule == GFX:  # SDL_gfx rounds the 16.16 crossings inward to whole pixels
        for c in range(count):
            v = out[c] + 1 if c % 2 == 0 else out[c] - 1
            out[c] = (v >> 16) + ((v & 32768) >> 15)
    return count


@numba.njit(cache=True)
def _fill_span(canvas, row, x_a, x_b, col_start, value):
    """Paint the samples of ``row`` whose source column lies in [x_a, x_b]."""
    width = col_start.shape[0] - 1
    lo = col_start[min(max(x_a, 0), width)]
    hi = col_start[min(max(x_b + 1, 0), width)]
    canvas[row, lo:hi] = value


@numba.njit(cache=True)
def fill_polygons(canvas, xs, ys, counts, rules, flipped, rows, rows_flipped, col_start):
    """Paint polygon p = 0, 1, … in order as the value p + 1 onto ``canvas`` (sample rows × sample columns, uint16;
    0 is black, the colour of polygon p is ``palette[p + 1]`` in :func:`block_mean`).

    ``xs, ys``: integer source-pixel vertices (P × max vertices), ``counts``: vertices per polygon.
    ``rows[i]``: the source pixel row that sample row i reads (``rows_flipped`` for polygons drawn on the flipped
    surface, ``flipped[p]``); ``col_start[x]``: the first sample column whose source
    column is ≥ x.
    """
    crossings = np.empty(xs.shape[1], np.int64)
    for p in range(xs.shape[0]):
        n = counts[p]
        miny, maxy = ys[p, :n].min(), ys[p, :n].max()
        source_rows = rows_flipped if flipped[p] else rows
        for i in range(source_rows.shape[0]):
            y = source_rows[i]
            if y < miny or y > maxy:
                continue
            if rules[p] == DRAW and miny == maxy:  # pygame: a one-row polygon is the line minx..maxx
                _fill_span(canvas, i, xs[p, :n].min(), xs[p, :n].max(), col_start, p + 1)
                continue
            count = _crossings(xs[p], ys[p], n, y, maxy, rules[p], crossings)
            for c in range(0, count - 1, 2):
                _fill_span(canvas, i, crossings[c], crossings[c + 1], col_start, p + 1)
            if rules[p] == DRAW and miny < y < maxy:
                for v in range(n):
                    w = v - 1 if v > 0 else n - 1
                    if ys[p, v] == y and ys[p, w] == y:
                        a, b = min(xs[p, v], xs[p, w]), max(xs[p, v], xs[p, w])
                        _fill_span(canvas, i, a, b, col_start, p + 1)


@numba.njit(cache=True)
def block_mean(canvas, palette, k):
    """Round-half-up mean colour of each k × k block of samples (``palette[value]``): a downscale's box filter."""
    h, w = canvas.shape[0] // k, canvas.shape[1] // k
    out = np.empty((h, w, 3), np.uint8)
    total = np.empty((w, 3), np.int64)
    n = k * k
    for i in range(h):
        total[:] = 0
        for a in range(k):
            row = canvas[i * k + a]
            for j in range(w):
                for b in range(k):
                    v = row[j * k + b]
                    total[j, 0] += palette[v, 0]
                    total[j, 1] += palette[v, 1]
                    total[j, 2] += palette[v, 2]
        for j in range(w):
            for c in range(3):
                out[i, j, c] = (2 * total[j, c] + n) // (2 * n)
    return out
