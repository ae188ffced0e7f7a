"""Playing backgammon in a terminal against a V-network: the board in text, moves in notation, a game loop.

Notation: each checker move ``from/to`` with points numbered **as drawn on the board** (player 0's
numbering, 24 → 1 for X; O moves 1 → 24), ``bar`` and ``off``; ``*`` marks a hit, a checker that
moves on is written as one hop (``24/13``), repeated hops get a count (``8/5(2)``). Afterstates do
not record how they were reached, so :func:`legal_moves` searches the checker moves that produce
each afterstate of :func:`rlcourse.backgammon.fast.afterstates_fast`, in the same order (the same
indices the agents use).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .agents import NetAgent
from .board import BAR, borne_off, flip, initial_board, pip_count
from .fast import afterstates_fast
from .rules import game_points, opening_roll, roll
from .vnet import VNet

DEFAULT_NET = Path(__file__).resolve().parents[2] / "data" / "td_gammon_40.npz"
SYMBOL = ("X", "O")
Hop = tuple[int, int, bool]  # (from, to, hit) in the mover's relative numbering; to 0 = off, from 25 = bar


def _hops_one_die(s: tuple, d: int) -> list[tuple[Hop, tuple]]:
    """Every (hop, position) for the mover playing one checker ``d`` pips in relative view ``s``."""
    if s[BAR] > 0:
        sources = [BAR]
    else:
        sources = [p for p in range(24, 0, -1) if s[p] > 0]
    hi = max((p for p in range(1, 25) if s[p] > 0), default=0)
    out = []
    for src in sources:
        dst = src - d
        if src != BAR and dst < 1:
            if s[BAR] > 0 or hi > 6 or not (dst == 0 or src == hi):
                continue
            dst = 0
        elif s[dst] < -1:
            continue
        b = list(s)
        b[src] -= 1
        hit = dst > 0 and b[dst] == -1
        if hit:
            b[dst], b[0] = 1, b[0] - 1
        elif dst > 0:
            b[dst] += 1
        out.append(((src, dst, hit), tuple(b)))
    return out


def _paths(s: tuple, dice: tuple[int, ...]) -> dict[tuple, list[Hop]]:
    """Afterstate -> one sequence of hops reaching it, playing ``dice`` in order (as far as possible)."""
    level: dict[tuple, list[Hop]] = {s: []}
    for d in dice:
        nxt: dict[tuple, list[Hop]] = {}
        for pos, hops in level.items():
            for hop, after in _hops_one_die(pos, d):
                nxt.setdefault(after, hops + [hop])
        if not nxt:
            break
        level = nxt
    return level


def _absolute(point: int, player: int) -> int:
    """A relative point number of ``player`` as drawn on the board (player 0's numbering)."""
    return point if player == 0 else 25 - point


def format_hops(hops: list[Hop], player: int) -> str:
    """Notation of a move: chained hops of one checker merged (``24/18/13`` → ``24/13`` unless it hit on
    the way, ``24/18*/13``), also when another checker moved on from the landing point (``24/23 23/17`` →
    ``24/17``, as gnubg writes it), equal hops counted (``8/5(2)``), highest point first."""
    if not hops:
        return "no move"
    chains: list[list[Hop]] = [[hop] for hop in hops]
    joined = True
    while joined:  # a checker that moves on from where one landed continues its way
        joined = False
        for first in chains:
            after = next((c for c in chains if c is not first and c[0][0] == first[-1][1] != 0), None)
            if after is not None:
                first.extend(after)
                chains.remove(after)
                joined = True
                break

    def name(point: int, src: bool) -> str:
        if src and point == BAR:
            return "bar"
        return "off" if point == 0 else str(_absolute(point, player))

    texts = []
    for chain in sorted(chains, key=lambda c: -c[0][0]):
        parts = [name(chain[0][0], True)]
        for i, (_, dst, hit) in enumerate(chain):
            if hit or i == len(chain) - 1:
                parts.append(name(dst, False) + ("*" if hit else ""))
        texts.append("/".join(parts))
    counts = Counter(texts)
    seen, out = set(), []
    for t in texts:
        if t not in seen:
            seen.add(t)
            out.append(t if counts[t] == 1 else f"{t}({counts[t]})")
    return " ".join(out)


def legal_moves(board: np.ndarray, dice: tuple[int, int], player: int) -> list[tuple[np.ndarray, str]]:
    """The legal afterstates of (board, dice, player) with their notation, in ``afterstates_fast`` order."""
    A = afterstates_fast(board, dice, player)
    rel = tuple(int(x) for x in (board if player == 0 else flip(tuple(int(x) for x in board))))
    d1, d2 = max(dice), min(dice)
    orders = [(d1,) * 4] if d1 == d2 else [(d1, d2), (d2, d1)]
    found: dict[tuple, list[Hop]] = {}
    for order in orders:
        for after, hops in _paths(rel, order).items():
            if after not in found or len(hops) > len(found[after]):
                found[after] = hops
    moves = []
    for a in A:
        key = tuple(int(x) for x in (a if player == 0 else flip(tuple(int(x) for x in a))))
        hops = found.get(key)
        if hops is None:  # cannot happen if the rules agree; say so rather than guess
            raise RuntimeError(f"no checker moves found for afterstate {key}")
        moves.append((a, format_hops(hops, player)))
    return moves


def draw_board(board: np.ndarray, max_stack: int = 5) -> str:
    """The board in text: points 13-24 on top (checkers stacked downwards), 12-1 below, the bar in the
    middle column, borne-off counts and pip counts beside it; X = player 0 (moves 24 → 1), O = player 1."""
    b = np.asarray(board, dtype=int)

    def column(p: int) -> list[str]:
        n, sym = abs(b[p]), SYMBOL[0] if b[p] > 0 else SYMBOL[1]
        cells = [f" {sym}" if i < n else " ." for i in range(max_stack)]
        if n > max_stack:
            cells[-1] = f"{n:2d}"
        return cells

    def half(points: list[int], bar: str, top: bool) -> list[str]:
        cols = [column(p) for p in points]
        rows = []
        for i in range(max_stack):
            r = i if top else max_stack - 1 - i
            left = "".join(c[r] + " " for c in cols[:6])
            right = "".join(c[r] + " " for c in cols[6:])
            rows.append(f"|{left}|{bar if i == (max_stack - 1 if top else 0) else '   '}|{right}|")
        return rows

    off0, off1 = borne_off(b)
    pips0, pips1 = pip_count(b)
    bar_o = f"O{-b[0]:<2d}" if b[0] else "   "
    bar_x = f"X{b[25]:<2d}" if b[25] else "   "
    top_nums = " " + "".join(f"{p:3d}" for p in range(13, 19)) + "    " + "".join(f"{p:3d}" for p in range(19, 25))
    bot_nums = " " + "".join(f"{p:3d}" for p in range(12, 6, -1)) + "    " + "".join(f"{p:3d}" for p in range(6, 0, -1))
    rule = "+" + "-" * 18 + "+---+" + "-" * 18 + "+"
    lines = [top_nums, rule] + half(list(range(13, 25)), bar_o, True)
    lines += ["|" + " " * 18 + "|BAR|" + " " * 18 + "|"]
    lines += half(list(range(12, 0, -1)), bar_x, False) + [rule, bot_nums]
    lines[2] += f"   O off {off1:2d}  pips {pips1}"
    lines[-3] += f"   X off {off0:2d}  pips {pips0}"
    return "\n".join(lines)


def ask_choice(n: int, input_fn: Callable[[str], str] = input, print_fn: Callable[..., None] = print) -> int | None:
    """Ask for a move number 1..n until the answer is one; ``q`` (or end of input) returns None."""
    while True:
        try:
            answer = input_fn(f"your move (1-{n}, q quits): ").strip().lower()
        except EOFError:
            return None
        if answer in ("q", "quit", "exit"):
            return None
        if not answer.isdigit():
            print_fn(f"  '{answer}' is not a number: type one of 1-{n}, or q")
            continue
        k = int(answer)
        if not 1 <= k <= n:
            print_fn(f"  {k} is out of range: type one of 1-{n}, or q")
            continue
        return k - 1


def play_terminal(
    net: VNet,
    seed: int = 0,
    human: int = 0,
    input_fn: Callable[[str], str] = input,
    print_fn: Callable[..., None] = print,
) -> int | None:
    """One game in the terminal, the human as ``human`` (0 = X) against the net's greedy 1-ply play.

    After every move the net's estimate of the human's winning chance is shown: V(s') for X, 1 − V(s')
    for O (V = P(player 0 wins)). Returns the human's points (+1/2/3 won, −1/2/3 lost), None if quit."""
    rng = np.random.default_rng(seed)
    agent = NetAgent(net)
    board = initial_board()
    player, dice = opening_roll(rng)
    you = SYMBOL[human]
    print_fn(f"You play {you} ({'24 → 1' if human == 0 else '1 → 24'}); the net plays {SYMBOL[1 - human]}.")
    print_fn(f"Opening roll: {SYMBOL[player]} moves first with {max(dice)}-{min(dice)}.")
    while True:
        print_fn("\n" + draw_board(board))
        moves = legal_moves(board, dice, player)
        who = "you" if player == human else "net"
        print_fn(f"{SYMBOL[player]} ({who}) rolls {max(dice)}-{min(dice)}")
        if player == human:
            if len(moves) == 1:
                k = 0
                print_fn(f"  only one legal move: {moves[0][1]}")
            else:
                for i, (_, text) in enumerate(moves, 1):
                    print_fn(f"  {i:3d}) {text}")
                k = ask_choice(len(moves), input_fn, print_fn)
                if k is None:
                    print_fn("Game abandoned.")
                    return None
        else:
            k = agent(board, dice, player, np.stack([a for a, _ in moves]))
        board = moves[k][0]
        v = float(agent.values(board[None], player)[0])
        p_you = v if human == 0 else 1.0 - v
        print_fn(f"  {SYMBOL[player]} plays {moves[k][1]}   (net: your winning chance {100 * p_you:.0f} %)")
        winner, points = game_points(board)
        if winner is not None:
            print_fn("\n" + draw_board(board))
            kind = {1: "a single game", 2: "a gammon", 3: "a backgammon"}[points]
            print_fn(f"{'You win' if winner == human else 'The net wins'} {kind} ({points} point{'s' * (points > 1)}).")
            return points if winner == human else -points
        player, dice = 1 - player, roll(rng)


def commented_game(net: VNet, opponent, seed: int, net_player: int = 0, top: int = 3) -> list[dict]:
    """One game of the net's greedy play against ``opponent`` (an agent), every move scored by the net.

    Each record: ply, player, dice, the move played, the net's V(s') of it (P(player 0 wins)), the
    number of legal moves, the ``top`` best moves by the net's values for the mover (with their V),
    and — at the last ply — the winner and points."""
    from .agents import make_agent

    rng = np.random.default_rng(seed)
    agents = {net_player: NetAgent(net), 1 - net_player: make_agent(opponent, seed)}
    if hasattr(agents[1 - net_player], "reset"):
        agents[1 - net_player].reset(seed)
    scorer = agents[net_player]
    board = initial_board()
    player, dice = opening_roll(rng)
    records = []
    for ply in range(10000):
        moves = legal_moves(board, dice, player)
        A = np.stack([a for a, _ in moves])
        values = scorer.values(A, player)
        k = agents[player](board, dice, player, A)
        order = np.argsort(-values if player == 0 else values)[:top]
        rec = {
            "ply": ply + 1,
            "player": player,
            "who": "net" if player == net_player else "opponent",
            "dice": (max(dice), min(dice)),
            "move": moves[k][1],
            "value": float(values[k]),
            "n_moves": len(moves),
            "best": [(moves[i][1], float(values[i])) for i in order],
            "board": board,
        }
        board = A[k]
        winner, points = game_points(board)
        records.append(rec)
        if winner is not None:
            rec.update(winner=winner, points=points, board_after=board)
            return records
        player, dice = 1 - player, roll(rng)
    raise RuntimeError("game did not end")


def format_commented_game(records: list[dict], every: int = 1) -> str:
    """The commented game as text: one line per ``every``-th ply, the net's preferred alternative
    beside the move played when they differ (an opponent's move the net would not have made)."""
    lines = []
    for r in records[::every] + ([records[-1]] if (len(records) - 1) % every else []):
        sym = SYMBOL[r["player"]]
        line = (
            f"{r['ply']:3d} {sym} {r['who']:8s} {r['dice'][0]}-{r['dice'][1]}  {r['move']:<22s}"
            f" V={r['value']:.3f}  ({r['n_moves']} moves)"
        )
        best_text, best_v = r["best"][0]
        if best_text != r["move"]:
            line += f"  net prefers {best_text} (V={best_v:.3f})"
        lines.append(line)
    last = records[-1]
    kind = {1: "a single game", 2: "a gammon", 3: "a backgammon"}[last["points"]]
    lines.append(f"{SYMBOL[last['winner']]} wins {kind} after {last['ply']} plies")
    return "\n".join(lines)
