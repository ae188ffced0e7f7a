"""Lecture part 1, modeling the input space (lecture 01_input_space, exercise ex1).

``features`` (tabular, tile and Gaussian RBF feature maps), ``linear`` (Q(s, a) = Σ_j w_aj φ_j(s), ε-greedy,
SARSA updates and traces), ``mountain_car`` (gymnasium's Mountain Car: the SARSA(λ) training loops, the batch
environment for learning curves, ex1's learning check), ``plots`` (the lecture's figures), ``bench``.
"""
