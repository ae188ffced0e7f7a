"""Lecture part 6, inductive bias in RL, example 1 (lecture 06_inductive_bias_rl, exercise ex5's last questions).

``sixteen_states`` (the 16-state board, its 18 linear features, Q-learning on it, the five questions),
``plots`` (its figures). Example 2, the place-cell robot, is :mod:`rlcourse.navigation`.
"""
