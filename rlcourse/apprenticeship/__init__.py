"""Beyond the lecture, part 8a: experts (lecture 08_expert_and_arm; the apprenticeship-learning thesis).

``terrain`` (the thesis's terrain gridworld as ``rlcourse/TerrainGrid-v0``), ``tabular`` (Q-learning vs SARSA,
Table 2.1), ``irl`` (value iteration, feature expectations, Abbeel & Ng's projection and max-margin apprenticeship
learning and its policy selection), ``maxent`` (Ziebart's maximum-entropy IRL), ``plots``, ``bench``.
"""
