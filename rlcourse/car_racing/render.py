"""CarRacing's 96 × 96 ``state_pixels`` frame drawn from the car's and the track's state, without pygame's surface.

gymnasium draws a 1000 × 800 surface (background, grass squares and road tiles with ``gfxdraw``, the car with
``draw.polygon``), flips it, paints the indicator bar and the score on it, then box-filters it to 96 × 96
(``pygame.transform.smoothscale``). Here each output pixel is the mean of k × k samples of that surface:
:mod:`rlcourse.car_racing.raster` paints only the sampled pixels, with pygame's fill rules, so a sample has exactly
pygame's colour (but for the 1-pixel anti-aliased outline ``gfxdraw.aapolygon`` adds to road and grass). The mean of
k² samples stands for the mean of the ≈ 10.4 × 8.3 pixels smoothscale averages: pixels on an edge differ by up to
about 1/k of the contrast; pixels away from edges are exact. smoothscale's fixed-point arithmetic darkens every
value by 0–2 levels (255 → 253); :func:`smoothscale_levels` measures that map once and applies it. The score digits
are the one part drawn with pygame (its font, once per distinct score) and box-filtered exactly.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pygame
from gymnasium.envs.box2d import car_dynamics as cd
from gymnasium.envs.box2d import car_racing as cr

from rlcourse.car_racing.raster import DRAW, GFX, block_mean, fill_polygons

W, H = cr.WINDOW_W, cr.WINDOW_H
MAX_VERTICES = 8
SCORE_CENTER = (60, H - H * 2.5 / 40.0)


@cache
def smoothscale_levels() -> np.ndarray:
    """The 256-entry map v → smoothscale's output on a uniform area of value v (1000 × 800 → 96 × 96).

    Measured on one surface of 3 × 3-pixel output blocks, one level each; the centre pixel of a block is uniform.
    """
    block_w, block_h = 3 * W / cr.STATE_W, 3 * H / cr.STATE_H
    xs, ys = np.arange(W), np.arange(H)
    level = (np.floor(ys / block_h)[None, :] * 32 + np.floor(xs / block_w)[:, None]).astype(np.int64) % 256
    surface = pygame.Surface((W, H))
    pygame.surfarray.blit_array(surface, np.repeat(level[:, :, None], 3, axis=2).astype(np.uint8))
    small = pygame.surfarray.array3d(pygame.transform.smoothscale(surface, (cr.STATE_W, cr.STATE_H)))[:, :, 0]
    centres = small[1::3, 1::3]  # (x block, y block)
    levels = (np.arange(32)[None, :] * 32 + np.arange(32)[:, None]) % 256
    lut = np.empty(256, np.uint8)
    lut[levels.ravel()] = centres.ravel()
    return lut


def _box_weights(n_out: int, scale: float, start: int, length: int) -> np.ndarray:
    """(n_out, length): the share of output pixel i (source span [i·scale, (i+1)·scale)) in source pixel start+x."""
    x = np.arange(start, start + length)[None, :]
    i = np.arange(n_out)[:, None]
    overlap = np.minimum(x + 1, (i + 1) * scale) - np.maximum(x, i * scale)
    return np.clip(overlap, 0, None) / scale


@cache
def score_patch(text: str) -> np.ndarray:
    """The score text box-filtered onto the 96 × 96 frame (float, black elsewhere), as gymnasium blits it."""
    pygame.font.init()  # a Font made before pygame.font.quit() (which other code may call) crashes: make one here
    surface = pygame.font.Font(pygame.font.get_default_font(), 42).render(text, True, (255, 255, 255), (0, 0, 0))
    rect = surface.get_rect(center=SCORE_CENTER)
    pixels = pygame.surfarray.array3d(surface).astype(np.float64)  # (width, height, 3)
    wx = _box_weights(cr.STATE_W, W / cr.STATE_W, rect.left, rect.width)
    wy = _box_weights(cr.STATE_H, H / cr.STATE_H, rect.top, rect.height)
    rows, cols = np.flatnonzero(wy.any(axis=1)), np.flatnonzero(wx.any(axis=1))
    # two small einsums on the covered window (no BLAS: its threads spin on a busy machine)
    columns = np.einsum("jx,xyc->jyc", wx[cols], pixels)
    patch = np.zeros((cr.STATE_H, cr.STATE_W, 3))
    patch[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1] = np.einsum("iy,jyc->ijc", wy[rows], columns)
    return patch


def _pad(polygons: list) -> tuple[np.ndarray, np.ndarray]:
    """Polygons (lists of (x, y)) → (P, MAX_VERTICES, 2) array, the last vertex repeated, and vertex counts."""
    counts = np.array([len(p) for p in polygons], np.int64)
    out = np.empty((len(polygons), MAX_VERTICES, 2))
    for i, p in enumerate(polygons):
        out[i, : len(p)] = p
        out[i, len(p) :] = p[-1]
    return out, counts


def _grass_squares() -> list:
    g = cr.GRASS_DIM
    return [
        [(g * x + g, g * y), (g * x, g * y), (g * x, g * y + g), (g * x + g, g * y + g)]
        for x in range(-20, 20, 2)
        for y in range(-20, 20, 2)
    ]


class StateRenderer:
    """Draws ``env``'s ``state_pixels`` frame (a gymnasium ``CarRacing``) with k × k samples per output pixel."""

    def __init__(self, supersample: int = 4):
        if supersample < 1:
            raise ValueError(f"supersample is the number of samples per pixel and axis, >= 1; got {supersample}")
        n_rows, n_cols = cr.STATE_H * supersample, cr.STATE_W * supersample
        final_rows = np.floor((np.arange(n_rows) + 0.5) * H / n_rows).astype(np.int64)
        self.rows_flipped = final_rows  # rows of the flipped surface: the indicator bar
        self.rows = H - 1 - final_rows  # rows before the flip: track and car
        cols = np.floor((np.arange(n_cols) + 0.5) * W / n_cols)
        self.col_start = np.searchsorted(cols, np.arange(W + 1), side="left").astype(np.int64)
        self.k = supersample
        self._track_of = None

    # -- the world: background, grass, road (gfxdraw), rebuilt when the env draws a new track ------------------
    def _set_track(self, env) -> None:
        b = cr.PLAYFIELD
        field = [[(b, b), (b, -b), (-b, -b), (-b, b)]]
        roads = [poly for poly, _ in env.road_poly]
        self._world, self._world_counts = _pad(field + _grass_squares() + roads)
        self._n_static = 1 + len(_grass_squares())
        self._road_colors = [color for _, color in env.road_poly]  # tile colours change when a tile is touched
        self._track_of = env.road_poly

    def _world_polygons(self, env, zoom: float, angle: float, pos) -> tuple:
        if self._track_of is not env.road_poly:
            self._set_track(env)
        c, s = math.cos(angle), math.sin(angle)
        v = self._world
        # gymnasium's order of operations: rotate, scale, then add the rotated scroll (W/2, H/4 + R(-pos·zoom))
        tx = W / 2 + (-pos[0] * zoom * c + pos[1] * zoom * s)
        ty = H / 4 + (-pos[0] * zoom * s - pos[1] * zoom * c)
        x = (v[..., 0] * c - v[..., 1] * s) * zoom + tx
        y = (v[..., 0] * s + v[..., 1] * c) * zoom + ty
        m = cr.MAX_SHAPE_DIM
        visible = ((x >= -m) & (x <= W + m) & (y >= -m) & (y <= H + m)).any(axis=1)
        visible[0] = True  # the background is drawn unclipped
        index = np.flatnonzero(visible)
        static = np.array([env.bg_color] + [env.grass_color] * (self._n_static - 1))
        colors = np.array([static[i] if i < self._n_static else self._road_colors[i - self._n_static] for i in index])
        return x[index], y[index], self._world_counts[index], colors

    # -- the car (draw.polygon): hull, wheels and the wheels' white rotation marks -----------------------------
    @staticmethod
    def _car_polygons(car) -> tuple[list, list]:
        polygons, colors = [], []
        for obj in car.drawlist:
            c, s = math.cos(obj.angle), math.sin(obj.angle)
            r = np.array([[c, -s], [s, c]])  # Box2D's body transform: p + R(angle) v
            p = np.array(obj.position)
            color = [int(ch * 255) for ch in obj.color]
            for f in obj.fixtures:
                polygons.append(np.asarray(f.shape.vertices) @ r.T + p)
                colors.append(color)
            if "phase" not in obj.__dict__:
                continue
            s1, s2 = math.sin(obj.phase), math.sin(obj.phase + 1.2)
            if s1 > 0 and s2 > 0:
                continue
            c1 = float(np.sign(math.cos(obj.phase))) if s1 > 0 else math.cos(obj.phase)
            c2 = float(np.sign(math.cos(obj.phase + 1.2))) if s2 > 0 else math.cos(obj.phase + 1.2)
            w, rad = cd.WHEEL_W * cd.SIZE, cd.WHEEL_R * cd.SIZE
            white = np.array([(-w, rad * c1), (w, rad * c1), (w, rad * c2), (-w, rad * c2)])
            polygons.append(white @ r.T + p)
            colors.append(list(cd.WHEEL_WHITE))
        return polygons, colors

    # -- the indicator bar, drawn on the flipped surface (draw.polygon) ---------------------------------------
    @staticmethod
    def _indicator_polygons(car) -> tuple[list, list]:
        s, h = W / 40.0, H / 40.0
        polygons, colors = [[(W, H), (W, H - 5 * h), (0, H - 5 * h), (0, H)]], [(0, 0, 0)]

        def vertical(place, val):
            return [
                (place * s, H - (h + h * val)),
                ((place + 1) * s, H - (h + h * val)),
                ((place + 1) * s, H - h),
                (place * s, H - h),
            ]

        def horizontal(place, val):
            return [
                (place * s, H - 4 * h),
                ((place + val) * s, H - 4 * h),
                ((place + val) * s, H - 2 * h),
                (place * s, H - 2 * h),
            ]

        speed = math.hypot(*car.hull.linearVelocity)
        bars = [(speed, vertical(5, 0.02 * speed), (255, 255, 255))]
        bars += [
            (w.omega, vertical(7 + i, 0.01 * w.omega), (0, 0, 255) if i < 2 else (51, 0, 255))
            for i, w in enumerate(car.wheels)
        ]
        bars.append((car.wheels[0].joint.angle, horizontal(20, -10.0 * car.wheels[0].joint.angle), (0, 255, 0)))
        bars.append((car.hull.angularVelocity, horizontal(30, -0.8 * car.hull.angularVelocity), (255, 0, 0)))
        for value, polygon, color in bars:
            if abs(value) > 1e-4:  # gymnasium draws an indicator above this size only
                polygons.append(polygon)
                colors.append(color)
        return polygons, colors

    def frame(self, env) -> np.ndarray:
        """The (96, 96, 3) uint8 observation gymnasium's ``env._render("state_pixels")`` would return now."""
        car = env.car
        angle = -car.hull.angle
        zoom = 0.1 * cr.SCALE * max(1 - env.t, 0) + cr.ZOOM * cr.SCALE * min(env.t, 1)
        wx, wy, w_counts, w_colors = self._world_polygons(env, zoom, angle, car.hull.position)
        car_polys, car_colors = self._car_polygons(car)
        c, s = math.cos(angle), math.sin(angle)
        pos = car.hull.position
        tx = W / 2 + (-pos[0] * zoom * c + pos[1] * zoom * s)
        ty = H / 4 + (-pos[0] * zoom * s - pos[1] * zoom * c)
        car_v, car_counts = _pad(car_polys)
        cx = (car_v[..., 0] * c - car_v[..., 1] * s) * zoom + tx
        cy = (car_v[..., 0] * s + car_v[..., 1] * c) * zoom + ty
        bar_polys, bar_colors = self._indicator_polygons(car)
        bar_v, bar_counts = _pad(bar_polys)
        xs = np.trunc(np.concatenate([wx, cx, bar_v[..., 0]])).astype(np.int64)  # pygame truncates to pixels
        ys = np.trunc(np.concatenate([wy, cy, bar_v[..., 1]])).astype(np.int64)
        counts = np.concatenate([w_counts, car_counts, bar_counts])
        colors = np.concatenate([w_colors, car_colors, bar_colors]).astype(np.int64)  # pygame truncates
        n_world, n_car = len(w_counts), len(car_counts)
        rules = np.full(len(counts), DRAW, np.int64)
        rules[:n_world] = GFX
        flipped = np.zeros(len(counts), np.bool_)
        flipped[n_world + n_car :] = True
        canvas = np.zeros((len(self.rows), cr.STATE_W * self.k), np.uint16)  # 0: black, off the field
        fill_polygons(canvas, xs, ys, counts, rules, flipped, self.rows, self.rows_flipped, self.col_start)
        palette = np.concatenate([np.zeros((1, 3), np.int64), colors])
        out = block_mean(canvas, palette, self.k).astype(np.float64)
        out += score_patch(f"{env.reward:04.0f}")  # white digits on the black bar: the bar is 0 there
        return smoothscale_levels()[np.clip(np.rint(out), 0, 255).astype(np.uint8)]
