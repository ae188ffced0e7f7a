"""Backgammon board and rules: hand-made positions and the verification against GNU Backgammon."""

import numpy as np
import pytest

from rlcourse.backgammon import board as B
from rlcourse.backgammon import rules as R
from rlcourse.backgammon.board import make_board


def single_checker_states(states: np.ndarray) -> set[int]:
    """Where player 0's only checker ended up (0 = borne off)."""
    return {int(np.flatnonzero(s > 0)[0]) if (s > 0).any() else 0 for s in states}


def test_initial_board_counts_and_pips():
    b = B.initial_board()
    assert B.checkers_on_board(b) == (15, 15) and B.borne_off(b) == (0, 0)
    assert B.pip_count(b) == (167, 167)
    assert B.is_valid(b) and R.winner(b) is None


def test_relative_is_an_involution_and_mirrors_the_start():
    b = B.initial_board()
    assert np.array_equal(B.relative(b, 1), b)  # the start is symmetric
    rng = np.random.default_rng(0)
    for state, _ in R.random_positions(200, rng):
        s = np.array(state, dtype=np.int8)
        assert np.array_equal(B.relative(B.relative(s, 1), 1), s)
        assert B.flip(state) == tuple(int(x) for x in B.relative(s, 1))


def test_opening_move_counts():
    # distinct opening moves, as counted by GNU Backgammon
    b = B.initial_board()
    for dice, n in {(3, 1): 16, (6, 5): 7, (1, 1): 42, (6, 6): 11}.items():
        assert len(R.afterstates(b, dice, 0)) == n
        assert len(R.afterstates(b, dice, 1)) == n


def test_afterstates_keep_checker_counts():
    rng = np.random.default_rng(1)
    for state, player in R.random_positions(300, rng):
        for dice in [(6, 5), (2, 2), (4, 1)]:
            after = R.afterstates(np.array(state), dice, player)
            assert len({a.tobytes() for a in after}) == len(after)  # no duplicates
            for a in after:
                on0, on1 = B.checkers_on_board(a)
                assert on0 <= 15 and on1 <= 15 and B.is_valid(a)


def test_bar_must_enter_first_or_pass():
    closed = {p: 2 for p in range(19, 25)} | {13: 3}  # player 1 holds 19-24
    b = make_board({6: 14}, closed, bar0=1)
    after = R.afterstates(b, (6, 5), 0)
    assert len(after) == 1 and np.array_equal(after[0], b)  # cannot enter: pass
    open_one = {p: 2 for p in range(19, 24)} | {13: 5}  # point 24 open: enter with a 1
    b = make_board({6: 14}, open_one, bar0=1)
    after = R.afterstates(b, (1, 1), 0)
    assert all(a[25] == 0 for a in after) and all(a[24] == 1 or a[24] == 0 for a in after)


def test_higher_die_when_only_one_can_be_played():
    blocker = {2: 2, 20: 13}  # point 2 blocked: 13-6-5 impossible either way
    b = make_board({13: 1}, blocker)
    assert single_checker_states(R.afterstates(b, (6, 5), 0)) == {7}  # the 6, not the 5
    b = make_board({13: 1}, {8: 2, 2: 2, 20: 11})  # the 5 is blocked at once: only 13-7
    assert single_checker_states(R.afterstates(b, (6, 5), 0)) == {7}
    b = make_board({13: 1}, {7: 2, 2: 2, 20: 11})  # the 6 is blocked: the lower die is played
    assert single_checker_states(R.afterstates(b, (6, 5), 0)) == {8}


def test_bear_off_exact_or_from_the_highest_point():
    home = {20: 15}
    b = make_board({5: 1, 3: 1}, home)
    # 6 bears off the 5 (highest), then 4 the 3 (now highest); or 5/1 first and the 6 bears off the 3
    assert {tuple(np.flatnonzero(a > 0)) for a in R.afterstates(b, (6, 4), 0)} == {(), (1,)}
    b = make_board({5: 1, 7: 1}, home)  # a checker outside: no bearing off before 7/1
    after = R.afterstates(b, (6, 6), 0)
    assert {tuple(np.flatnonzero(a > 0)) for a in after} == {()}  # 7/1, then 5/off 1/off with 6s
    b = make_board({5: 1, 7: 1}, home)
    assert {tuple(np.flatnonzero(a > 0)) for a in R.afterstates(b, (6, 2), 0)} == {
        (1, 3),
        (5,),
    }  # 7/1 5/3, or 7/5 5/off
    b = make_board({6: 1, 2: 1}, home)  # 3 is not exact for the 2 and the 6 is higher
    after = R.afterstates(b, (3, 1), 0)
    assert len(after) == 2 and all(B.borne_off(a)[0] == 13 for a in after)
    assert {tuple(a[1:7]) for a in after} == {(1, 0, 1, 0, 0, 0), (0, 2, 0, 0, 0, 0)}


def test_doubles_played_as_far_as_possible():
    b = make_board({24: 1}, {12: 2, 20: 13})  # 24-20 open? player 1 sits on 20: blocked
    assert len(R.afterstates(b, (4, 4), 0)) == 1
    b = make_board({24: 1}, {16: 2, 20: 13})  # 24-22-20 blocked, 24-22 then 22-20 blocked...
    after = R.afterstates(b, (2, 2), 0)
    assert single_checker_states(after) == {22}


def test_game_points_single_gammon_backgammon():
    assert R.game_points(make_board({}, {20: 14})) == (0, 1)
    assert R.game_points(make_board({}, {20: 15})) == (0, 2)
    assert R.game_points(make_board({}, {20: 14, 3: 1})) == (0, 3)
    assert R.game_points(make_board({}, {20: 14}, bar1=1)) == (0, 3)
    assert R.game_points(make_board({5: 15}, {})) == (1, 2)
    assert R.game_points(make_board({5: 14, 20: 1}, {})) == (1, 3)
    assert R.game_points(B.initial_board()) == (None, 0)


def test_opening_roll_is_never_a_double_and_seeded():
    rng = np.random.default_rng(3)
    rolls = [R.opening_roll(rng) for _ in range(200)]
    assert all(d[0] != d[1] and p == (0 if d[0] > d[1] else 1) for p, d in rolls)
    assert rolls == [R.opening_roll(r) for r in [np.random.default_rng(3)] for _ in range(200)]


# ---------------------------------------------------------------- against GNU Backgammon
gnubg = pytest.importorskip("gnubg")
from rlcourse.backgammon import gnubg_ref as G  # noqa: E402


def test_conversion_to_gnubg_round_trips():
    assert gnubg.position_id(B.to_gnubg(B.initial_board(), 0)) == "4HPwATDgc/ABMA"
    rng = np.random.default_rng(5)
    for state, player in R.random_positions(300, rng):
        s = np.array(state, dtype=np.int8)
        g = B.to_gnubg(s, player)
        assert np.array_equal(B.from_gnubg(g, player), s)
        assert np.array_equal(B.from_gnubg(gnubg.position_from_id(gnubg.position_id(g)), player), s)


def test_afterstates_equal_gnubg_moves_on_21000_pairs():
    v = G.verify(1000, seed=2026)
    assert v.pairs == 21000
    assert v.mismatches == 0, v.examples
    assert v.bar_pairs > 1000 and v.bearoff_pairs > 500  # both kinds were really tested
    assert v.by_score > 0 and v.exact > 100 * v.by_score


def test_the_comparison_catches_a_broken_rule():
    """Forgetting the higher-die rule (playing any single die) must show up as a mismatch."""

    def sloppy(state, dice, player):
        rel = state if player == 0 else B.flip(state)
        full = R.afterstates_relative(rel, max(dice), min(dice))
        if dice[0] != dice[1] and sum(abs(a - b) for a, b in zip(full[0], rel)) <= 2 * max(dice):
            full = tuple(set(full) | set(R._play({rel}, (min(dice),))))
        return [a if player == 0 else B.flip(a) for a in full]

    b = make_board({13: 1}, {2: 2, 20: 13})
    state = tuple(int(x) for x in b)
    assert G.compare(state, (6, 5), 0).ok
    assert not G.compare(state, (6, 5), 0, ours=sloppy(state, (6, 5), 0)).ok


def test_compiled_engine_equals_the_reference_and_gnubg():
    from rlcourse.backgammon.fast import afterstates_fast

    rng = np.random.default_rng(11)
    for k, (state, player) in enumerate(R.random_positions(250, rng)):
        for dice in R.DICE_ROLLS:
            fast = [tuple(int(x) for x in row) for row in afterstates_fast(np.array(state), dice, player)]
            assert fast == list(R.legal_afterstates(state, dice, player)), (state, player, dice)
            if k % 4 == 0:
                assert G.compare(state, dice, player, ours=fast).ok


def test_the_comparison_catches_a_wrong_bear_off_afterstate():
    """Moves whose gnubg tuple is cut at a bear-off are still checked: perturb one of them."""
    rng = np.random.default_rng(21)
    tested = caught = 0
    for state, player in R.random_positions(3000, rng):
        rel = state if player == 0 else B.flip(state)
        if any(x > 0 for x in rel[7:26]):
            continue  # not bearing off
        for dice in [(6, 6), (5, 4), (2, 1)]:
            moves = G.gnubg_moves(state, dice, player)
            c = G.compare(state, dice, player, moves=moves)
            assert c.ok
            if c.by_score == 0:
                continue
            ours = list(R.legal_afterstates(state, dice, player))
            exact = {G.apply_gnubg_move(rel, m["move"])[0] for m in moves}
            for i, a in enumerate(ours):
                ra = a if player == 0 else B.flip(a)
                if ra in exact or not any(x > 0 for x in ra[1:7]):
                    continue
                # a wrong afterstate: one own checker one point lower (or off) than it should be
                p = min(q for q in range(1, 7) if ra[q] > 0)
                wrong = list(ra)
                wrong[p] -= 1
                if p > 1:
                    wrong[p - 1] += 1 if wrong[p - 1] >= 0 else 0
                wrong = tuple(wrong)
                if wrong in set(ours) or B.checkers_on_board(np.array(wrong))[0] == 0:
                    continue
                bad = ours[:i] + [wrong if player == 0 else B.flip(wrong)] + ours[i + 1 :]
                caught += not G.compare(state, dice, player, ours=bad, moves=moves).ok
                tested += 1
                break
        if tested >= 40:
            break
    # not all (32 of 42 here): where gnubg's equity is saturated (a sure win or gammon) a checker more
    # or less off can score the same, and the prefix/pip conditions are only necessary ones. These cut
    # moves are ~0.7 % of gnubg's moves; all others are rebuilt exactly.
    assert tested >= 40 and caught >= 0.7 * tested, (caught, tested)
