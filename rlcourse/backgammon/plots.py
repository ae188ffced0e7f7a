"""Figures of lecture part 3 (TD-Gammon). Every function returns a matplotlib Figure."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon, Rectangle

from rlcourse.backgammon.board import borne_off
from rlcourse.backgammon.encoding import encode

_COLOURS = ("#f5f5f0", "#202020")  # X (player 0) light, O (player 1) dark
_EDGE = ("#404040", "#000000")


def _point_x(p: int) -> tuple[float, bool]:
    """Centre x of point p (1..24) and whether it is on the top row (13-24)."""
    if p >= 13:
        i = p - 13
        return i + (1.0 if i >= 6 else 0.0) + 0.5, True
    i = 12 - p
    return i + (1.0 if i >= 6 else 0.0) + 0.5, False


def draw_board(ax, board: np.ndarray, numbers: bool = True, highlight: Sequence[int] = ()) -> None:
    """Draw ``board`` on ``ax``: 24 triangles, checkers stacked from the edge (count shown above 5),
    the bar in the middle, borne-off checkers on the right. X = player 0 (light) moves 24 → 1."""
    b = np.asarray(board, dtype=int)
    ax.add_patch(Rectangle((0, 0), 13, 11, facecolor="#c8a165", edgecolor="k", lw=1.5))
    ax.add_patch(Rectangle((6, 0), 1, 11, facecolor="#7a5230", edgecolor="k"))
    for p in range(1, 25):
        x, top = _point_x(p)
        tip = 6.2 if top else 4.8
        base = 11 if top else 0
        colour = "#8b1e1e" if p % 2 else "#e8d8b0"
        ax.add_patch(
            Polygon(
                [(x - 0.5, base), (x + 0.5, base), (x, tip)],
                facecolor=colour,
                edgecolor="#5a3a1a",
                lw=0.5,
                zorder=1,
                alpha=0.5 if p in highlight else 1,
            )
        )
        if numbers:
            ax.text(x, 11.35 if top else -0.35, str(p), ha="center", va="center", fontsize=7)
        n = abs(b[p])
        who = 0 if b[p] > 0 else 1
        for k in range(min(n, 5)):
            y = (10.5 - k) if top else (0.5 + k)
            ax.add_patch(Circle((x, y), 0.45, facecolor=_COLOURS[who], edgecolor=_EDGE[who], zorder=2))
        if n > 5:
            y = 6.5 if top else 4.5
            ax.text(x, y, str(n), ha="center", va="center", color="red", fontsize=8, weight="bold", zorder=3)
    for who, (count, y) in enumerate([(b[25], 3.5), (-b[0], 7.5)]):  # X's bar below, O's above
        if count:
            ax.add_patch(Circle((6.5, y), 0.45, facecolor=_COLOURS[who], edgecolor=_EDGE[who], zorder=2))
            ax.text(6.5, y, str(count), ha="center", va="center", fontsize=8, color=_COLOURS[1 - who], zorder=3)
    off0, off1 = borne_off(b)
    ax.text(13.3, 1.0, f"X off {off0}", fontsize=8, va="center")
    ax.text(13.3, 10.0, f"O off {off1}", fontsize=8, va="center")
    ax.set_xlim(-0.2, 15.2)
    ax.set_ylim(-0.8, 11.8)
    ax.set_aspect("equal")
    ax.axis("off")


def plot_board(board: np.ndarray, title: str = "") -> Figure:
    """A backgammon position, drawn."""
    fig = Figure(figsize=(6, 4.4), layout="constrained")
    ax = fig.subplots()
    draw_board(ax, board)
    ax.set_title(title)
    return fig


def plot_encoding(board: np.ndarray, player: int, title: str = "") -> Figure:
    """The board beside its 198-unit Tesauro encoding: per point and colour the units
    [n≥1, n≥2, n≥3, (n−3)/2], then bar n/2, off n/15 and the two turn units."""
    x = encode(board, player)
    fig = Figure(figsize=(11, 4.6), layout="constrained")
    left, right = fig.subfigures(1, 2, width_ratios=[1.0, 1.25])
    draw_board(left.subplots(), board)
    left.suptitle(title or f"position, {'XO'[player]} to move", fontsize=10)
    axes = right.subplots(3, 1, height_ratios=[4, 4, 1.3])
    vmax = max(1.0, float(x.max()))
    for ax, start, name in ((axes[0], 0, "X (player 0)"), (axes[1], 98, "O (player 1)")):
        units = x[start : start + 96].reshape(24, 4).T
        image = ax.imshow(units, cmap="viridis", vmin=0, vmax=vmax, aspect="auto")
        ax.set_yticks(range(4), ["n≥1", "n≥2", "n≥3", "(n−3)/2"], fontsize=7)
        ax.set_xticks(range(24), [str(p) for p in range(1, 25)], fontsize=6)
        ax.set_title(f"{name}: units {start}–{start + 95} (points 1–24)", fontsize=9)
        for p in range(24):
            for u in range(4):
                if units[u, p] > 0:
                    ax.text(
                        p,
                        u,
                        f"{units[u, p]:g}",
                        ha="center",
                        va="center",
                        fontsize=5,
                        color="k" if units[u, p] > 0.6 * vmax else "w",
                    )
    extra = np.array([x[96], x[97], x[194], x[195], x[196], x[197]])[None]
    axes[2].imshow(extra, cmap="viridis", vmin=0, vmax=vmax, aspect="auto")
    labels = ["X bar\nn/2", "X off\nn/15", "O bar\nn/2", "O off\nn/15", "X to\nmove", "O to\nmove"]
    axes[2].set_xticks(range(6), labels, fontsize=7)
    axes[2].set_yticks([])
    for i, v in enumerate(extra[0]):
        axes[2].text(i, 0, f"{v:.2g}", ha="center", va="center", fontsize=7, color="k" if v > 0.6 * vmax else "w")
    axes[2].set_title("units 96, 97, 194, 195, 196, 197", fontsize=9)
    right.colorbar(image, ax=axes[:2], shrink=0.8, label="unit value")
    return fig


def plot_trace_weights(lams: Sequence[float] = (0.0, 0.7, 0.9, 1.0), plies: int = 40) -> Figure:
    """How far back the final δ reaches: with γ = 1, the trace gives the gradient of the position k
    plies before the end the weight λᵏ (TD(0): only the last position; TD(1): all equally)."""
    fig = Figure(figsize=(6, 3), layout="constrained")
    ax = fig.subplots()
    k = np.arange(plies)
    for lam in lams:
        ax.plot(k, float(lam) ** k, marker=".", label=f"λ = {lam:g}")
    ax.set(
        xlabel="plies before the end of the game, k",
        ylabel="weight λᵏ in e",
        title="credit of the final outcome to earlier positions",
    )
    ax.legend(fontsize=8)
    return fig


def plot_learning_curve(
    games: Sequence[int],
    win_random: Sequence[float],
    win_pubeval: Sequence[float],
    ci_random: Sequence[Sequence[float]] | None = None,
    ci_pubeval: Sequence[Sequence[float]] | None = None,
    published: float | None = 0.629,
    title: str = "",
    linear_below: float | None = 1000,
) -> Figure:
    """Win rate of the greedy net against random and against pubeval over self-play games, with 95 %
    intervals as bands; the published 80-hidden-unit TD(0) figure as a dotted line. ``linear_below``:
    a symlog game axis, linear up to that many games (None: a linear axis)."""
    fig = Figure(figsize=(7, 3.8), layout="constrained")
    ax = fig.subplots()
    g = np.asarray(games)
    for rates, ci, label in ((win_random, ci_random, "vs random"), (win_pubeval, ci_pubeval, "vs pubeval")):
        (line,) = ax.plot(g, 100 * np.asarray(rates), marker="o", ms=3, label=label)
        if ci is not None:
            ci = 100 * np.asarray(ci)
            ax.fill_between(g, ci[:, 0], ci[:, 1], color=line.get_color(), alpha=0.2, lw=0)
    ax.axhline(50, color="grey", lw=0.8)
    if published is not None:
        ax.axhline(100 * published, color="k", ls=":", lw=1, label=f"published {100 * published:.1f} % vs pubeval")
    if linear_below:
        ax.set_xscale("symlog", linthresh=linear_below)
    ax.set_xlim(0, 1.1 * g.max())
    ax.set(xlabel="self-play games", ylabel="win rate (%)", ylim=(0, 102), title=title)
    ax.legend(fontsize=8, loc="lower right")
    return fig


def plot_afterstate_values(
    texts: Sequence[str], values: Sequence[float], chosen: int, player: int, top: int = 12, title: str = ""
) -> Figure:
    """The net's V(s') of one roll's afterstates, best first for the mover (max for X, min for O),
    the move played highlighted."""
    v = np.asarray(values, dtype=float)
    order = np.argsort(-v if player == 0 else v)[:top]
    fig = Figure(figsize=(6, 0.3 * len(order) + 1.0), layout="constrained")
    ax = fig.subplots()
    colours = ["C3" if i == chosen else "C0" for i in order]
    ax.barh(range(len(order)), v[order], color=colours)
    ax.set_yticks(range(len(order)), [texts[i] for i in order], fontsize=7)
    ax.invert_yaxis()
    ax.set(xlabel="V(s') = P(X wins)", xlim=(0, 1), title=title)
    return fig


def plot_game_values(records: Sequence[dict], title: str = "") -> Figure:
    """V(s') after every ply of a commented game (:func:`rlcourse.backgammon.play.commented_game`)."""
    fig = Figure(figsize=(7, 3), layout="constrained")
    ax = fig.subplots()
    plies = [r["ply"] for r in records]
    ax.plot(plies, [r["value"] for r in records], color="k", lw=1)
    for who, marker in (("net", "o"), ("opponent", "s")):
        pts = [(r["ply"], r["value"]) for r in records if r["who"] == who]
        if pts:
            ax.plot(*zip(*pts), marker, ms=3, ls="none", label=f"after the {who}'s move")
    ax.axhline(0.5, color="grey", lw=0.8)
    ax.set(xlabel="ply", ylabel="V(s') = P(X wins)", ylim=(0, 1), title=title)
    ax.legend(fontsize=8)
    return fig
