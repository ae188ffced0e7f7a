"""Deep Q-learning (lecture part 4, ex4): replay, a frozen target network, double DQN, CartPole.

The student pieces (:class:`ReplayBuffer`, :func:`dqn_targets`, :func:`double_dqn_targets`,
:func:`dqn_loss`, :func:`linear_epsilon`) live in :mod:`rlcourse.dqn.core`; the training loop
that accepts them as plug-ins in :mod:`rlcourse.dqn.train`; the overestimation toy in
:mod:`rlcourse.dqn.toy`; the learning check of ex4 q6 in :mod:`rlcourse.dqn.check`; the runs lecture 04
loads from data/ in :mod:`rlcourse.dqn.lecture_runs`.
"""

from rlcourse.dqn.core import (
    QNetwork,
    ReplayBuffer,
    batch_to_torch,
    double_dqn_loss,
    double_dqn_targets,
    dqn_loss,
    dqn_targets,
    hard_update,
    linear_epsilon,
    polyak_update,
)
from rlcourse.dqn.train import (
    DQNConfig,
    TrainResult,
    ablation_configs,
    collect_fixed_states,
    evaluate_greedy,
    make_networks,
    run_seeds,
    torch_q_values,
    train_dqn,
)

__all__ = [
    "QNetwork",
    "ReplayBuffer",
    "batch_to_torch",
    "double_dqn_loss",
    "double_dqn_targets",
    "dqn_loss",
    "dqn_targets",
    "hard_update",
    "linear_epsilon",
    "polyak_update",
    "DQNConfig",
    "TrainResult",
    "collect_fixed_states",
    "evaluate_greedy",
    "make_networks",
    "torch_q_values",
    "train_dqn",
    "run_seeds",
    "ablation_configs",
]
