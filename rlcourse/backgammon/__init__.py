"""Backgammon for TD-Gammon (lecture part 3): rules verified against GNU Backgammon, Tesauro's
encoding, a TD(λ) self-play V-network, opponents and an evaluation harness.

Modules: ``board`` (representation, gnubg conversion), ``rules`` (readable reference rules),
``fast`` (compiled twins used in training), ``gnubg_ref`` (verification against gnubg),
``encoding``, ``vnet`` (network, TD(λ) step), ``train`` (self-play), ``agents``, ``evaluate``,
``env`` (``rlcourse/Backgammon-v0``).
"""

from .agents import GNUBG_LEVELS, GnubgAgent, NetAgent, PubevalAgent, RandomAgent, is_race, make_agent, pubeval_inputs
from .board import (
    CHECKERS,
    borne_off,
    checkers_on_board,
    flip,
    from_gnubg,
    initial_board,
    is_valid,
    pip_count,
    relative,
    render,
    to_gnubg,
)
from .encoding import N_INPUTS, encode, encode_batch
from .evaluate import EvalResult, evaluate, play_game, wilson_interval
from .fast import afterstates_fast
from .rules import (
    DICE_PROBS,
    DICE_ROLLS,
    afterstates,
    afterstates_relative,
    game_points,
    legal_afterstates,
    opening_roll,
    random_positions,
    roll,
    winner,
)
from .train import TrainingLog, train_self_play
from .vnet import VNet, choose_move, td_delta, td_lambda_update

__all__ = [
    "CHECKERS",
    "DICE_PROBS",
    "DICE_ROLLS",
    "EvalResult",
    "GNUBG_LEVELS",
    "GnubgAgent",
    "N_INPUTS",
    "NetAgent",
    "PubevalAgent",
    "RandomAgent",
    "TrainingLog",
    "VNet",
    "afterstates",
    "afterstates_fast",
    "afterstates_relative",
    "borne_off",
    "checkers_on_board",
    "choose_move",
    "encode",
    "encode_batch",
    "evaluate",
    "flip",
    "from_gnubg",
    "game_points",
    "initial_board",
    "is_race",
    "is_valid",
    "make_agent",
    "legal_afterstates",
    "opening_roll",
    "pip_count",
    "play_game",
    "pubeval_inputs",
    "random_positions",
    "relative",
    "render",
    "roll",
    "td_delta",
    "td_lambda_update",
    "to_gnubg",
    "train_self_play",
    "wilson_interval",
    "winner",
]
